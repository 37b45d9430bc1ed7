"""Stage 7, figures: flight traces and side views (`plots`), the 3-D view (`plots3d`), the
robustness ladder (`robustness_plots`) and the lateral fit (`lateral_plots`). It may import the
earlier stages and the top-level helpers; matplotlib is imported by the modules, not here.
"""
