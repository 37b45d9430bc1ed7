"""The generated JSBSim aircraft: table accuracy, byte stability, and what the XML says."""

from __future__ import annotations

import hashlib
import itertools
import math
from pathlib import Path

import numpy as np
import pytest
from lxml import etree

from jsbsim_mxs.aero.fits import load_fits
from jsbsim_mxs.aero.model import ReferenceModel
from jsbsim_mxs.aero.xml import breakpoints, build_tables, generated_files

REPO = Path(__file__).resolve().parent.parent
AIRCRAFT_XML = REPO / "aircraft" / "mxs2" / "mxs2.xml"
FITS_TOML = REPO / "aircraft" / "mxs2" / "mxs2_fits.toml"
ISSUE_BOUND = 0.005  # the issue: interpolation within 0.5% of each curve's full range
N_RANDOM = 20_000
N_DENSE = 400_001
LBF = 4.4482216152605
SEEDS = {"cl_wing": 1, "cd_wing": 2, "cm_static": 3, "tail_normal": 4}


@pytest.fixture(scope="module")
def model(fits):
    return ReferenceModel(fits)


@pytest.fixture(scope="module")
def tables(model):
    return build_tables(model)


@pytest.fixture(scope="module")
def generated(fits):
    return generated_files(fits, REPO)


@pytest.fixture(scope="module")
def doc():
    return etree.parse(str(AIRCRAFT_XML))


def _xml_table(doc, function: str) -> np.ndarray:
    """The 1-D tableData of a named function in the committed XML, as (n, 2)."""
    nodes = doc.xpath(f"//function[@name='{function}']/table/tableData")
    assert len(nodes) == 1, function
    return np.array(nodes[0].text.split(), dtype=float).reshape(-1, 2)


def _curves(model, tables):
    """name -> (reference function, breakpoints rad, values, range deg, XML function name)."""
    return {
        "cl_wing": (model.cl_wing, tables.alpha, tables.cl_wing, 180.0, "aero/mxs/cl-wing"),
        "cd_wing": (model.cd_wing, tables.alpha_cd, tables.cd_wing, 180.0, "aero/mxs/cd-wing"),
        "cm_static": (model.cm_static, tables.alpha_cm, tables.cm_static, 180.0,
                      "aero/mxs/cm-static"),
        "tail_normal": (model.tail_normal, tables.tail, tables.tail_normal,
                        math.degrees(tables.tail[-1]), "aero/mxs/tail-normal-static"),
    }


def _interpolation_fraction(f, xs: np.ndarray, ys: np.ndarray, span_deg: float,
                            seed: int) -> float:
    """Largest |table - f| over random and mid-breakpoint alphas, as a fraction of f's range."""
    lo, hi = -math.radians(span_deg), math.radians(span_deg)
    assert np.all(np.diff(xs) > 0), "breakpoints must increase"
    rng = np.random.default_rng(seed)
    probes = np.concatenate([rng.uniform(lo, hi, N_RANDOM), 0.5 * (xs[1:] + xs[:-1])])
    full_range = float(np.ptp(f(np.linspace(lo, hi, N_DENSE))))
    assert full_range > 0
    err = np.max(np.abs(np.interp(probes, xs, ys) - f(probes)))
    return float(err / full_range)


@pytest.mark.parametrize("curve", ["cl_wing", "cd_wing", "cm_static", "tail_normal"])
def test_table_interpolation_bound(model, tables, doc, curve):
    f, xs, ys, span, name = _curves(model, tables)[curve]
    # The table covers its full range: the whole circle of alpha (the tail a bit beyond it).
    assert xs[0] == pytest.approx(-math.radians(span), abs=1e-12)
    assert xs[-1] == pytest.approx(math.radians(span), abs=1e-12)
    assert span >= 180.0
    np.testing.assert_allclose(ys, f(xs), rtol=0, atol=1e-12)
    fraction = _interpolation_fraction(f, xs, ys, span, seed=SEEDS[curve])
    # The same check on the committed XML, which is what JSBSim actually interpolates.
    xml_pts = _xml_table(doc, name)
    if curve == "tail_normal":  # the pitch-rate term looks the same curve up at alpha_q
        np.testing.assert_array_equal(_xml_table(doc, "aero/mxs/tail-normal-q"), xml_pts)
    xml_fraction = _interpolation_fraction(f, xml_pts[:, 0], xml_pts[:, 1], span, seed=12345)
    print(f"\n{curve}: {len(xs)} breakpoints, max interpolation error {fraction:.3g} of range "
          f"(committed XML {xml_fraction:.3g}); bound {ISSUE_BOUND}")
    assert fraction <= ISSUE_BOUND
    assert xml_fraction <= ISSUE_BOUND


def test_generation_is_byte_stable(fits, generated):
    again = generated_files(load_fits(), REPO)
    assert list(again) == list(generated)
    for path, content in generated.items():
        assert again[path] == content, f"{path} differs between two generations"


def test_generated_files_equal_committed(generated):
    assert REPO / "aircraft" / "mxs2" / "mxs2.xml" in generated
    for path, content in generated.items():
        assert path.is_file(), f"{path} is not committed"
        assert path.read_bytes() == content, f"{path} is stale: regenerate it"


def test_generated_files_do_not_embed_the_checkout_path(generated):
    for path, content in generated.items():
        assert str(REPO).encode() not in content, path


def _location_x(doc, parent: str, name: str) -> tuple[float, str]:
    (loc,) = doc.xpath(f"/fdm_config/{parent}/location[@name='{name}']")
    return float(loc.findtext("x")), loc.get("unit")


def test_xml_geometry_and_mass(doc):
    root = doc.getroot()
    assert root.tag == "fdm_config" and root.get("name") == "mxs2"
    x, unit = _location_x(doc, "metrics", "AERORP")
    assert unit == "M" and x == pytest.approx(-0.03, abs=1e-12)  # structural x points aft
    cg_x, cg_unit = _location_x(doc, "mass_balance", "CG")
    assert cg_unit == "M" and cg_x == 0.0
    (wt,) = doc.xpath("/fdm_config/mass_balance/emptywt")
    assert wt.get("unit") == "KG" and float(wt.text) == pytest.approx(1.221, abs=1e-12)
    (iyy,) = doc.xpath("/fdm_config/mass_balance/iyy")
    assert iyy.get("unit") == "KG*M2" and float(iyy.text) == pytest.approx(0.09, abs=1e-12)


def test_xml_header_comment(doc):
    comments = [c.text for c in doc.getroot().iterchildren(etree.Comment)]
    assert comments, "no header comment"
    header = comments[0]
    assert hashlib.sha256(FITS_TOML.read_bytes()).hexdigest() in header
    low = " ".join(header.lower().split())
    assert "positive" in low
    assert "trailing edge up" in low
    assert "nose-up" in low


def test_xml_planet_does_not_rotate(doc):
    (rate,) = doc.xpath("/fdm_config/planet/rotation_rate")
    assert float(rate.text) == 0.0


def test_xml_thrust_table(doc, model):
    (force,) = doc.xpath("//external_reactions/force[@name='thrust']")
    (table,) = force.xpath(".//table")
    variables = [(v.get("lookup"), v.text) for v in table.findall("independentVar")]
    assert variables == [("row", "fcs/mxs/throttle-norm"),
                         ("column", "aero/mxs/airspeed-mps")]
    lines = [ln.split() for ln in table.findtext("tableData").strip().splitlines()]
    speeds = np.array(lines[0], dtype=float)
    rows = np.array(lines[1:], dtype=float)
    throttles, values = rows[:, 0], rows[:, 1:]
    assert values.shape == (len(throttles), len(speeds))
    assert throttles[0] == 0.0 and throttles[-1] == 1.0
    assert np.all(np.diff(throttles) > 0)
    assert speeds[0] == 0.0 and speeds[-1] >= 30.0
    assert np.all(np.diff(speeds) > 0)
    # The tabulated values are the thrust fit in N, and the product converts them to lbf.
    np.testing.assert_allclose(values, model.thrust(throttles[:, None], speeds[None, :]),
                               rtol=1e-9, atol=1e-9)
    (factor,) = force.xpath("./function/product/value")
    assert float(factor.text) == pytest.approx(1.0 / LBF, rel=1e-9)
    direction = [float(force.findtext(f"direction/{a}")) for a in "xyz"]
    assert direction == [1.0, 0.0, 0.0]


def test_breakpoints_are_those_of_halving_one_interval_at_a_time() -> None:
    # breakpoints judges all the intervals of one halving in one call; the points must be the
    # depth-first halving's, the plain form of the same rule, computed as it once was.
    def f(x: np.ndarray) -> np.ndarray:
        return np.tanh(8.0 * x) + 0.3 * np.sin(5.0 * x)

    lo, hi = -40.0, 40.0
    tol = 1e-3 * float(np.ptp(f(np.radians(np.linspace(lo, hi, 200_001)))))
    probe = np.linspace(0.0, 1.0, 65)[1:-1]

    def error(a: float, b: float) -> float:
        ends = f(np.radians([a, b]))
        line = ends[0] + (ends[1] - ends[0]) * probe
        return float(np.max(np.abs(f(np.radians(a + (b - a) * probe)) - line)))

    edges = [*np.arange(lo, hi, 4.0)[1:], hi]
    points, stack = [lo], [(lo, edges[0]), *itertools.pairwise(edges)][::-1]
    while stack:
        a, b = stack.pop()
        if b - a > 1.0 / 256 and error(a, b) > tol:
            stack += [(0.5 * (a + b), b), (a, 0.5 * (a + b))]
        else:
            points.append(b)
    got = breakpoints(f, lo, hi, 1e-3)
    assert len(got) > 40 and np.array_equal(got, np.array(points))
