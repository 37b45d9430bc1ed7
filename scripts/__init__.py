"""Data only: the JSBSim scenario scripts, shipped inside the wheel as `jsbsim_mxs.scripts`."""
