"""Stage 9, taking a trained policy to a flight computer: `export` writes a run's network as
ONNX, numpy and C for the torch-free runtime `jsbsim_mxs.policy`. It may import every earlier
stage and the top-level helpers.
"""
