"""Stage 4, the Gymnasium environments and their rewards: `env` (MXS-v0), `env6` (MXS6-v0),
the published manoeuvres (`rewards`) and the 6-DoF roll (`rewards_lateral`) on the manoeuvre API
(`jsbsim_mxs.manoeuvres`), flying a policy through an env (`episodes`) and the soak test
(`soak`). It may import `aero`, `flight`, `plots` (`env.render` draws a frame with
`jsbsim_mxs.plots.plots.render_frame`) and the top-level helpers.
"""
