"""Example sweep files: one per published run A-G, searching for a recipe that learns in most
seeds (data package: TOML files only). Run one with `jsbsim-mxs sweep jsbsim_mxs/sweeps/E.toml`."""
