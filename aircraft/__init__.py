"""Data only: the JSBSim aircraft folders, shipped inside the wheel as `jsbsim_mxs.aircraft`."""
