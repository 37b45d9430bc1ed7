"""Where the JSBSim root and the bundled aircraft are, in a checkout and when installed."""

from __future__ import annotations

from pathlib import Path

AIRCRAFT = "mxs2"
#: The longitudinal build of a 6-DoF aircraft sits beside it as `<aircraft><suffix>.xml`.
LONGITUDINAL_BUILD = "_longitudinal"


def jsbsim_root() -> Path:
    """The JSBSim root directory holding `aircraft/mxs2/mxs2.xml`.

    In a source checkout (editable install or PYTHONPATH) this is the repository root, so the
    stock `jsbsim` command and the package load the same file. An installed copy ships
    `aircraft/` and `scripts/` as package data inside the package (pyproject.toml), so the
    package folder itself is then the root.
    """
    package = Path(__file__).resolve().parent
    checkout = package.parent
    if (checkout / "aircraft" / AIRCRAFT / f"{AIRCRAFT}.xml").is_file() or (
        checkout / "pyproject.toml"
    ).is_file():
        return checkout
    return package


def aircraft_dir(name: str = AIRCRAFT) -> Path:
    return jsbsim_root() / "aircraft" / name
