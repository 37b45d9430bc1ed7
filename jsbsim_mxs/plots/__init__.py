"""Stage 3, figures: flight traces and side views (`plots`), the 3-D view (`plots3d`), the
robustness ladder (`robustness_plots`) and the lateral fit (`lateral_plots`). It may import `aero`,
`flight` and the top-level helpers, so the env's `render` and the evaluation can draw with it;
matplotlib is imported by the functions that draw (heavy), not here.
"""
