"""JSBSim's MIL-spec turbulence as the MXS2 meets it, sampled for comparison with MIL-F-8785C.

Flies the MXS2 from its true 15 m/s trim, with the trim controls held, in turbulence of each
model and severity at a 30 m height, over several seeds. Left alone the aircraft departs within
seconds in turbulence, so with the Dryden model every second it is put back at its start
(JSBSim's run_ic, which keeps the turbulence filters' states; the turbulence is paused over
it): the turbulence is then sampled at the height and airspeed named. JSBSim's Tustin filter
does not survive that jump in airspeed (its output grows several-fold), so the Tustin flights
are flown free and sampled wherever they go (the vertical intensity does not depend on height
below 1000 ft; the along-wind one is compared with MIL-F-8785C at each sample's height).
Each flight's first `warmup` seconds are discarded (the filters start from rest), the rest
pooled. `tools/measure_turbulence.py` prints it; `tests/test_wind.py` checks it on less data.
"""

from __future__ import annotations

import math

import numpy as np

from ..aero.wind import MODELS, SEVERITIES, milspec_low_altitude, parse_wind
from .sim import FT, Simulator, Start
from .trim import find_trim


def sample(sim: Simulator, trim, model: str, severity: str, seed: int, seconds: float,
           warmup: float, height: float = 30.0,
           pin: bool = True) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Turbulence north and down (m/s) and height above ground (m), after the warm-up."""
    sim.reload()
    wind = parse_wind({"turbulence": {"model": model, "severity": severity, "height": height}})
    v = trim.airspeed
    sim.reset(Start(v * math.cos(trim.alpha), v * math.sin(trim.alpha), trim.alpha,
                    elevator=trim.elevator, throttle=trim.throttle), wind, seed)
    f = sim.fdm
    steps = round(seconds / sim.dt)
    skip = round(warmup / sim.dt)
    severity_index = f["atmosphere/turbulence/milspec/severity"]
    north, down, h = (np.empty(steps - skip) for _ in range(3))
    for i in range(steps):
        if pin and i and i % 100 == 0:
            f["atmosphere/turbulence/milspec/severity"] = 0
            f.run_ic()
            f["atmosphere/turbulence/milspec/severity"] = severity_index
            sim.set_controls(trim.elevator, trim.throttle)
        sim.step()
        if i >= skip:
            north[i - skip] = f["atmosphere/turb-north-fps"] * FT
            down[i - skip] = f["atmosphere/turb-down-fps"] * FT
            h[i - skip] = f["position/h-sl-ft"] * FT
    return north, down, h


def measure(seeds: int, seconds: float, warmup: float, models=MODELS,
            severities=tuple(SEVERITIES)) -> list[dict]:
    """Per model and severity: measured sigma_u and sigma_w against MIL-F-8785C's."""
    sim = Simulator()
    trim = find_trim(sim, 15.0)
    rows = []
    for model in models:
        for severity in severities:
            parts = [sample(sim, trim, model, severity, s, seconds, warmup,
                            pin=model == "dryden") for s in range(1, seeds + 1)]
            north = np.concatenate([p[0] for p in parts])
            down = np.concatenate([p[1] for p in parts])
            h = np.concatenate([p[2] for p in parts])
            ref = milspec_low_altitude(severity, float(np.median(h)))
            # sigma_u at each sample's own height (JSBSim clips heights at 10 ft).
            sigma_u_ref = float(np.sqrt(np.mean(
                [milspec_low_altitude(severity, x)["sigma_u"] ** 2 for x in h[::50]])))
            pooled = seeds * (seconds - warmup)
            # Pooled over flights: each flight is centred on the ensemble mean (zero), not its own.
            rows.append({"model": model, "severity": severity, "flights": seeds,
                         "height_median_m": round(float(np.median(h)), 2),
                         "height_range_m": [round(float(h.min()), 2), round(float(h.max()), 2)],
                         "sigma_u_measured": float(np.sqrt(np.mean(north**2))),
                         "sigma_u_milspec": sigma_u_ref,
                         "pinned": model == "dryden",
                         "sigma_w_measured": float(np.sqrt(np.mean(down**2))),
                         "sigma_w_milspec": ref["sigma_w"],
                         # independent samples ~ pooled time / (2 x correlation time L/V)
                         "effective_samples_u": pooled * 15.0 / (2 * ref["L_u"]),
                         "effective_samples_w": pooled * 15.0 / (2 * ref["L_w"])})
    return rows
