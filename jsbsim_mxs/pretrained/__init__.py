"""Shipped controllers, one folder each (policy.json, policy.npz, config.toml, provenance.json).

`jsbsim-mxs pretrained` lists and flies them; `jsbsim_mxs.policy.load_pretrained(name)` loads
one; `python tools/ship_pretrained.py RUN NAME` adds one (jsbsim_mxs.deploy.pretrained).
"""
