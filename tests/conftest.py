"""Shared fixtures: the bundled fits and a JSBSim simulator, one of each per test module."""

from __future__ import annotations

import pytest

from jsbsim_mxs.aero.fits import Fits, load_fits
from jsbsim_mxs.flight.sim import Simulator


@pytest.fixture(scope="module")
def fits() -> Fits:
    return load_fits()


@pytest.fixture(scope="module")
def sim() -> Simulator:
    return Simulator()
