"""Stage 3, the Gymnasium environments and their rewards: `env` (MXS-v0), `env6` (MXS6-v0),
the published manoeuvres (`rewards`) and the 6-DoF roll (`rewards_lateral`) on the manoeuvre API
(`jsbsim_mxs.manoeuvres`), and flying a policy through an env (`episodes`). It may import `aero`,
`flight` and the top-level helpers. One exception, left as it was: `env.render` draws a frame
with `jsbsim_mxs.plots.plots.render_frame`, imported when rendering.
"""
