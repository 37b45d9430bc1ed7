"""The numpy reference model against the golden values computed from MODEL.md."""

from __future__ import annotations

import csv
import math
from pathlib import Path

import numpy as np
import pytest

from jsbsim_mxs.aero.model import ReferenceModel, published_start

DATA = Path(__file__).parent / "data"
INPUTS = ("u_mps", "w_mps", "q_radps", "elevator_rad", "throttle")
CURVES = ("cl_wing", "cd_wing", "cl_tail", "cd_tail", "cm_static")
EFFECTS = (
    "alpha_rad", "airspeed_mps", "qbar_pa", "cl_wing", "cd_wing", "alpha_tail_rad", "cm_static",
    "alpha_q_rad", "m_damping_nm", "dcm_elevator", "thrust_n", "fx_body_n", "fz_body_n",
    "my_cg_nm",
)
# MODEL.md's elevator cubic, monomials (x = eta, y = tau, z = V_e) in the documented order;
# written out again here so the clamped mode is checked against the spec, not against model.py.
MONOMIALS = (
    lambda x, y, z: x**3, lambda x, y, z: x**2 * y, lambda x, y, z: x**2 * z,
    lambda x, y, z: x * y**2, lambda x, y, z: x * y * z, lambda x, y, z: x * z**2,
    lambda x, y, z: y**2 * x, lambda x, y, z: y**3, lambda x, y, z: y**2 * z,
    lambda x, y, z: y * z**2, lambda x, y, z: z**3, lambda x, y, z: x**2,
    lambda x, y, z: x * y, lambda x, y, z: y**2, lambda x, y, z: x * z,
    lambda x, y, z: y * z, lambda x, y, z: z**2, lambda x, y, z: x,
    lambda x, y, z: y, lambda x, y, z: z, lambda x, y, z: 1.0,
)
CUBIC = (
    -1.09419902e+00, -2.11376232e-01, 2.68838823e-02, -2.19078045e+02, -1.85268630e-01,
    4.81678617e-03, 2.19458992e+02, -4.51607587e-01, 2.38686253e-03, -1.87506464e-04,
    1.22846953e-03, -4.61863302e-01, 3.63517580e+00, 5.27810084e-01, -1.51973289e-01,
    4.08504874e-03, -5.98825396e-02, 2.59581816e+00, -1.73627947e-01, 9.31570574e-01,
    -4.57208842e+00,
)


def _read(name: str) -> dict[str, np.ndarray]:
    with open(DATA / name, newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert rows, f"{name} is empty"
    return {k: np.array([float(r[k]) for r in rows]) for k in rows[0]}


def _close(got: np.ndarray, ref: np.ndarray, what: str) -> None:
    # The golden files print every value (inputs included) to 10 significant digits. A value
    # that is the small difference of large terms (e.g. the pitch-rate moment at q = 0, ~1e-17,
    # or a curve near its zero crossing) therefore cannot be reproduced to 1e-9 of itself from
    # the rounded inputs; it can only be checked to 1e-9 of the column's own scale. Hence the
    # atol relative to the column's largest magnitude alongside the 1e-9 rtol.
    got = np.asarray(got, dtype=float)
    assert got.shape == ref.shape, what
    np.testing.assert_allclose(got, ref, rtol=1e-9, atol=1e-9 * np.max(np.abs(ref)),
                               err_msg=what)


@pytest.fixture(scope="module")
def model(fits):
    return ReferenceModel(fits)


@pytest.fixture(scope="module")
def curves():
    return _read("golden_curves.csv")


@pytest.fixture(scope="module")
def effects():
    return _read("golden_effects.csv")


def test_golden_files_cover_the_full_range(curves, effects):
    # Guards the golden data itself: every 0.5 deg over the whole circle, 400 states.
    assert curves["alpha_deg"][0] == -180.0 and curves["alpha_deg"][-1] == 180.0
    np.testing.assert_allclose(np.diff(curves["alpha_deg"]), 0.5)
    assert len(effects["u_mps"]) == 400
    assert np.ptp(effects["alpha_rad"]) > math.radians(300)


@pytest.mark.parametrize("column", CURVES)
def test_curves_match_golden(model, curves, column):
    alpha = np.radians(curves["alpha_deg"])
    # The tail curves are tabulated in golden_curves.csv as functions of their own angle.
    got = getattr(model, column)(alpha)
    _close(got, curves[column], column)


@pytest.mark.parametrize("column", EFFECTS)
def test_effects_match_golden(model, effects, column):
    assert model.fits.elevator_airspeed_mode == "published"
    got = model.effects(*(effects[k] for k in INPUTS))
    _close(got[column], effects[column], column)


def test_every_golden_effects_column_is_checked(effects):
    assert set(effects) == set(INPUTS) | set(EFFECTS)


def _spec_cubic(eta: float, tau: float, v_e: float) -> float:
    return sum(c * m(eta, tau, v_e) for c, m in zip(CUBIC, MONOMIALS, strict=True))


def test_bundled_cubic_is_the_published_one(fits):
    np.testing.assert_array_equal(fits.elevator.cubic, CUBIC)


@pytest.mark.parametrize(("eta", "tau"), [(-0.07, 0.25), (0.3, 1.0), (-0.5, 0.0), (0.1, 0.6)])
def test_clamped_mode_differs_at_15_and_equals_at_22(fits, eta, tau):
    published = ReferenceModel(fits)
    clamped = ReferenceModel(fits.with_mode("clamped"))
    assert clamped.fits.elevator_airspeed_mode == "clamped"
    assert published.fits.elevator_airspeed_mode == "published"

    def moment(model: ReferenceModel, v: float) -> tuple[float, float]:
        a = math.radians(3.0)
        e = model.effects(v * math.cos(a), v * math.sin(a), 0.4, eta, tau)
        return float(e["dcm_elevator"]), float(e["my_cg_nm"])

    # Published: V_e is pinned at 22 m/s whatever the airspeed.
    for v in (8.0, 15.0, 22.0, 30.0):
        assert moment(published, v)[0] == pytest.approx(_spec_cubic(eta, tau, 22.0), rel=1e-12)
    # Clamped: V_e = clamp(V, 10, 22).
    for v, v_e in ((8.0, 10.0), (15.0, 15.0), (22.0, 22.0), (30.0, 22.0)):
        assert moment(clamped, v)[0] == pytest.approx(_spec_cubic(eta, tau, v_e), rel=1e-12)

    dcm_p, m_p = moment(published, 15.0)
    dcm_c, m_c = moment(clamped, 15.0)
    assert abs(dcm_p - dcm_c) > 1e-3
    assert abs(m_p - m_c) > 1e-3
    assert moment(clamped, 22.0) == moment(published, 22.0)


def test_published_start(fits):
    alpha = math.radians(2.0575192094723063)
    s = published_start(fits)
    assert s.shape == (6,)  # x, z, u, w, theta, q
    np.testing.assert_allclose(
        s, [0.0, 0.0, 15.0 * math.cos(alpha), 15.0 * math.sin(alpha), alpha, 0.0],
        rtol=0, atol=1e-15)
