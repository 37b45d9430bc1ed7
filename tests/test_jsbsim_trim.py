"""JSBSim's own trim works on the aircraft and agrees with `jsbsim-mxs trim`.

The aircraft has a zero-thrust engine (jsbsim_mxs.aero.xml.ENGINE) so that FGTrim has a throttle
to move; the thrust stays the external force reading that throttle.
"""

from __future__ import annotations

import csv
import math
import shutil
import subprocess
import sys
from pathlib import Path

import jsbsim
import pytest

from jsbsim_mxs.flight.sim import Simulator
from jsbsim_mxs.flight.trim import find_trim
from jsbsim_mxs.paths import jsbsim_root

REPO = Path(__file__).resolve().parent.parent
FT = 0.3048
# FGTrim stops at |udot|, |wdot| < 1e-3 ft/s2 and |qdot| < 1e-4 rad/s2; ours at 1e-9. Those
# residuals move the answer by about 1e-5 in each: the tolerances leave a factor 10-100.
ALPHA_TOL_DEG = 1e-3
ELEVATOR_TOL_DEG = 1e-3
THROTTLE_TOL = 1e-4


@pytest.fixture(scope="module")
def ours() -> tuple[float, float, float]:
    t = find_trim(Simulator(), 15.0)
    return math.degrees(t.alpha), math.degrees(t.elevator), t.throttle


def test_fdm_do_trim_full(ours: tuple[float, float, float]) -> None:
    fdm = jsbsim.FGFDMExec(str(jsbsim_root()))
    fdm.set_debug_level(0)
    assert fdm.load_model("mxs2")
    assert fdm.get_propulsion().get_num_engines() == 1
    fdm["ic/vt-fps"] = 15.0 / FT
    fdm["ic/gamma-deg"] = 0.0
    fdm["ic/h-sl-ft"] = 100.0 / FT
    assert fdm.run_ic()
    fdm.do_trim(1)  # raises if JSBSim finds no trim
    alpha, elevator, throttle = ours
    assert fdm["aero/alpha-deg"] == pytest.approx(alpha, abs=ALPHA_TOL_DEG)
    assert math.degrees(fdm["fcs/mxs/elevator-rad"]) == pytest.approx(elevator,
                                                                       abs=ELEVATOR_TOL_DEG)
    assert fdm["fcs/throttle-cmd-norm"] == pytest.approx(throttle, abs=THROTTLE_TOL)
    assert fdm["propulsion/engine/thrust-lbs"] == 0.0  # the engine itself pushes nothing
    # The thrust is the fitted table's (the external force), as before the engine: the table
    # interpolates the fit in throttle steps, within 0.1 % of it here (2.4230 N vs 2.4216 N).
    from jsbsim_mxs.aero.fits import load_fits
    from jsbsim_mxs.aero.model import ReferenceModel
    from jsbsim_mxs.aero.xml import N_TO_LBF

    thrust = fdm["propulsion/mxs/thrust-lbf"] / N_TO_LBF
    fit = float(ReferenceModel(load_fits()).thrust(throttle, fdm["aero/mxs/airspeed-mps"]))
    assert thrust == pytest.approx(fit, rel=1e-3)


def test_stock_jsbsim_trim_script(ours: tuple[float, float, float], tmp_path: Path) -> None:
    exe = shutil.which("jsbsim") or str(Path(sys.executable).parent / "jsbsim")
    script = REPO / "scripts" / "mxs2_trim.xml"
    proc = subprocess.run([exe, f"--root={REPO}", f"--script={script}",
                           "--simulation-rate=400", f"--outputpath={tmp_path}"], cwd=tmp_path,
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr[-2000:]
    assert "Trim successful" in proc.stdout
    rows = [{k.removeprefix("/fdm/jsbsim/"): v for k, v in row.items()}  # JSBSim's own names
            for row in csv.DictReader((tmp_path / "mxs2_trim.csv").open())]
    first, last = rows[1], rows[-1]  # rows[0] is t = 0, before the trim event has run
    alpha, elevator, throttle = ours
    assert float(first["aero/alpha-deg"]) == pytest.approx(alpha, abs=ALPHA_TOL_DEG)
    assert math.degrees(float(first["fcs/mxs/elevator-rad"])) == pytest.approx(
        elevator, abs=ELEVATOR_TOL_DEG)
    assert float(first["fcs/throttle-cmd-norm"]) == pytest.approx(throttle, abs=THROTTLE_TOL)
    # Trimmed: 5 s later the airspeed and height have barely moved.
    assert float(last["Time"]) == pytest.approx(5.0)
    assert abs(float(last["velocities/vt-fps"]) - 15.0 / FT) < 0.01
    assert abs(float(last["position/h-sl-ft"]) - float(first["position/h-sl-ft"])) < 0.01
