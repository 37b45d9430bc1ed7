"""Shared fixtures: the bundled fits and a JSBSim simulator, one of each per test module."""

from __future__ import annotations

import os

import pytest

# Training's reproducible kernels (jsbsim_mxs.training.kernels), chosen before any test module
# makes torch compute: in-process trainings refuse to start on others.
os.environ.update({"ATEN_CPU_CAPABILITY": "default", "MKL_CBWR": "COMPATIBLE"})

from jsbsim_mxs.aero.fits import Fits, load_fits
from jsbsim_mxs.flight.sim import Simulator


@pytest.fixture(scope="module")
def fits() -> Fits:
    return load_fits()


@pytest.fixture(scope="module")
def sim() -> Simulator:
    return Simulator()
