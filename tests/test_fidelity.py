"""The JSBSim aircraft against the reference model: forces at random states, and trajectories."""

from __future__ import annotations

import math

import numpy as np
import pytest

from jsbsim_mxs.aero.model import ReferenceModel
from jsbsim_mxs.flight import fidelity
from jsbsim_mxs.flight.sim import Start

N_STATES = 1000
FORCE_BOUND = 0.01      # of the reference's largest |value| over the sample
POSITION_BOUND_M = 0.05
PITCH_BOUND_DEG = 0.5


@pytest.fixture(scope="module")
def controls(fits):
    return fidelity.control_sequences(fits)


@pytest.fixture(scope="module")
def references(fits, controls):
    """Reference trajectories (a few seconds each), computed once for the module, side by side
    (each as it is flown alone: test_reference_trajectories_flown_together_are_each_alone)."""
    return fidelity.reference_trajectories(fits, controls, substeps=20)


@pytest.fixture(scope="module")
def force_samples(sim):
    rng = np.random.default_rng(20240601)
    # alpha uniform in (-180, 180] deg: negate a draw from [-180, 180).
    alpha = -rng.uniform(-math.pi, math.pi, N_STATES)
    speed = rng.uniform(3.0, 30.0, N_STATES)
    q = rng.uniform(-6.0, 6.0, N_STATES)
    eta = rng.uniform(-math.radians(30.0), math.radians(30.0), N_STATES)
    tau = rng.uniform(0.0, 1.0, N_STATES)
    held = np.empty((N_STATES, 3))
    got = np.empty((N_STATES, 3))
    for i in range(N_STATES):
        s = sim.reset(Start(speed[i] * math.cos(alpha[i]), speed[i] * math.sin(alpha[i]),
                            theta=0.0, q=q[i], elevator=eta[i], throttle=tau[i]))
        held[i] = s[3], s[5], s[11]  # the u, w, q JSBSim actually holds
        got[i] = sim.forces()
    return alpha, held, eta, tau, got


def test_force_sample_spans_the_envelope(force_samples):
    alpha, held, _, _, _ = force_samples
    assert np.degrees(alpha.min()) < -170 and np.degrees(alpha.max()) > 170
    v = np.hypot(held[:, 0], held[:, 1])
    assert v.min() < 4 and v.max() > 29
    np.testing.assert_allclose(np.arctan2(held[:, 1], held[:, 0]), alpha, atol=1e-9)


@pytest.mark.parametrize(("index", "key"), [(0, "fx_body_n"), (1, "fz_body_n"),
                                            (2, "my_cg_nm")])
def test_forces_match_reference(fits, force_samples, index, key):
    _, held, eta, tau, got = force_samples
    ref = ReferenceModel(fits).effects(held[:, 0], held[:, 1], held[:, 2], eta, tau)[key]
    scale = float(np.max(np.abs(ref)))
    err = np.abs(got[:, index] - ref)
    worst = int(np.argmax(err))
    print(f"\n{key}: max |error| {err.max():.4g} = {err.max() / scale:.3g} of max |ref| "
          f"{scale:.4g} (median {np.median(err) / scale:.3g}) at u, w, q = {held[worst]}")
    assert np.all(np.isfinite(got[:, index]))
    assert scale > 0
    assert err.max() <= FORCE_BOUND * scale


@pytest.mark.parametrize("name", ["doublet", "pullup", "pushover"])
def test_trajectory_matches_reference(fits, sim, controls, references, name):
    assert set(controls) == {"doublet", "pullup", "pushover"}
    ref = references[name]
    got = fidelity.jsbsim_trajectory(sim, fits, controls[name])
    assert got.shape == ref.shape == (fidelity.STEPS, 6)
    assert np.all(np.isfinite(got))
    agreement = fidelity.compare(ref, got)
    travelled = float(np.hypot(ref[-1, 0], ref[-1, 1]))
    print(f"\n{name}: {agreement} over {fidelity.STEPS * 0.01:g} s "
          f"(travelled {travelled:.1f} m, final pitch {math.degrees(ref[-1, 4]):.1f}°)")
    assert travelled > 5.0  # the comparison covers real flight, not a standstill
    assert agreement.position_m <= POSITION_BOUND_M
    assert agreement.pitch_deg <= PITCH_BOUND_DEG


def test_compare_detects_a_difference(references):
    # The trajectory check can fail: a 10 cm shift and a 1 degree pitch offset are reported.
    ref = references["doublet"]
    moved = ref.copy()
    moved[:, 0] += 0.1
    moved[:, 4] += math.radians(1.0)
    agreement = fidelity.compare(ref, moved)
    assert agreement.position_m == pytest.approx(0.1, rel=1e-9)
    assert agreement.pitch_deg == pytest.approx(1.0, rel=1e-9)


def test_reference_trajectories_flown_together_are_each_alone(fits) -> None:
    controls = fidelity.control_sequences(fits, steps=40)
    together = fidelity.reference_trajectories(fits, controls, substeps=2)
    for name, c in controls.items():  # bit-identical on this machine; numpy's SIMD loops may
        # round the last bit apart elsewhere, hence 1e-12
        np.testing.assert_allclose(together[name],
                                   fidelity.reference_trajectory(fits, c, substeps=2),
                                   rtol=1e-12, atol=1e-12)
