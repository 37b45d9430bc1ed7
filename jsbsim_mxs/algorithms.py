"""An alias kept for old models: `jsbsim_mxs.training.algorithms` under its name from before the
package was grouped by stage.

SB3 model zips trained then with `train.lr_schedule = "linear"` pickle the class
`jsbsim_mxs.algorithms.LinearSchedule` by name; unpickling imports this module, which gives them
the same class. Nothing in the package imports it.
"""

from .training.algorithms import *  # noqa: F403 - the old module's names, the same objects
from .training.algorithms import LinearSchedule  # noqa: F401 - the name old pickles ask for
