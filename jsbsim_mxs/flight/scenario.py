"""The stock JSBSim scenarios (`scripts/*.xml`), flown as the `jsbsim` console program flies them
(at the simulation's own rate), each writing its CSV into a folder the caller names.

The console program writes a script's `<output>` file into the JSBSim root (the repository,
for a checkout), or into `--outputpath` if that folder exists (it silently writes nothing if
not); `run_scenario` makes the folder first, so a scenario's CSV never lands in the root.
"""

from __future__ import annotations

from pathlib import Path

import jsbsim

from ..paths import jsbsim_root


class ScenarioError(ValueError):
    """An unknown scenario or an output folder that cannot be used; the message names it."""


def scenario_names() -> list[str]:
    """The scenarios the JSBSim root holds, by file stem (e.g. mxs2_level)."""
    return sorted(p.stem for p in (jsbsim_root() / "scripts").glob("*.xml"))


def run_scenario(name: str, out: Path) -> Path:
    """Fly scenario `name` with its CSV written into folder `out` (made if missing); the CSV."""
    names = scenario_names()
    if name not in names:
        raise ScenarioError(f"unknown scenario {name!r}; valid: {', '.join(names)}")
    if out.exists() and not out.is_dir():
        raise ScenarioError(f"--out {out}: is not a folder")
    out.mkdir(parents=True, exist_ok=True)
    root = jsbsim_root()
    jsbsim.FGJSBBase().debug_lvl = 0  # no banner: stdout is the CSV's path
    fdm = jsbsim.FGFDMExec(str(root))
    fdm.set_debug_level(0)
    fdm.set_output_path(str(out.resolve()))
    # The script's own dt is JSBSim's 2.5 ms frame (the console needs --simulation-rate=400 to
    # keep it; the library keeps it as given).
    if not fdm.load_script(str(root / "scripts" / f"{name}.xml")):
        raise ScenarioError(f"{name}: JSBSim could not load the script")
    fdm.run_ic()
    while fdm.run():
        pass
    csv = out / f"{name}.csv"
    if not csv.is_file():
        raise ScenarioError(f"{name}: JSBSim wrote no {csv}")
    return csv
