"""Loading the fits file, and every way a broken one must be refused."""

from __future__ import annotations

import hashlib
import re
from pathlib import Path

import pytest

from jsbsim_mxs.aero.fits import FitsError, default_fits_path, load_fits

BUNDLED = Path(__file__).resolve().parent.parent / "aircraft" / "mxs2" / "mxs2_fits.toml"


def _edit(text: str, pattern: str, replacement: str) -> str:
    new, n = re.subn(pattern, replacement, text, count=1, flags=re.MULTILINE)
    assert n == 1, f"pattern {pattern!r} not found in the bundled fits file"
    return new


def _write(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "broken_fits.toml"
    path.write_text(text, encoding="utf-8")
    return path


def _drop_last_cubic(text: str) -> str:
    # The cubic's 21st (last) coefficient, -4.57208842e+00, sits alone on the list's last line.
    return _edit(text, r"^\s*-4\.57208842e\+00,\s*\n(?=\])", "")


# name -> (edit of the bundled text, dotted key the message must name)
BROKEN = {
    "missing key": (lambda t: _edit(t, r"^cla = .*\n", ""), "wing_lift.cla"),
    "unknown key": (lambda t: _edit(t, r"^\[wing_lift\]\n", "[wing_lift]\nclb = 1.0\n"),
                    "wing_lift.clb"),
    "mistyped": (lambda t: _edit(t, r"^cl0 = .*$", 'cl0 = "abc"'), "wing_lift.cl0"),
    "non-finite": (lambda t: _edit(t, r"^cl0 = .*$", "cl0 = nan"), "wing_lift.cl0"),
    "infinite": (lambda t: _edit(t, r"^cla = .*$", "cla = -inf"), "wing_lift.cla"),
    "boolean": (lambda t: _edit(t, r"^cd0 = .*$", "cd0 = true"), "wing_drag.cd0"),
    "wrong list length": (_drop_last_cubic, "elevator.cubic"),
    "bad mode": (lambda t: _edit(t, r'^elevator_airspeed_mode = .*$',
                                 'elevator_airspeed_mode = "corrected"'),
                 "elevator_airspeed_mode"),
}


@pytest.fixture(scope="module")
def text() -> str:
    return BUNDLED.read_text(encoding="utf-8")


def test_default_path_is_the_bundled_file():
    assert default_fits_path().resolve() == BUNDLED


def test_load_bundled():
    fits = load_fits()
    assert fits.path.resolve() == BUNDLED
    assert fits.sha256 == hashlib.sha256(BUNDLED.read_bytes()).hexdigest()
    assert fits.name == "mxs2"
    assert fits.mass.mass_kg == 1.221
    assert fits.mass.iyy_kgm2 == 0.09
    assert len(fits.elevator.cubic) == 21
    assert all(isinstance(c, float) for c in fits.elevator.cubic)
    assert len(fits.thrust.poly) == 6
    assert len(fits.trim) == 5
    assert [t.airspeed_mps for t in fits.trim] == [15.0, 17.5, 20.0, 22.5, 25.0]
    assert fits.elevator_airspeed_mode == "published"
    t15 = fits.published_trim(15.0)
    assert t15.alpha_deg == 2.0575192094723063
    assert t15.elevator_deg == -3.8954256604237965
    assert t15.throttle == 0.24329511510533755
    assert fits.geometry.tail_setting_deg == -0.75


def test_load_explicit_path_equals_default():
    assert load_fits(BUNDLED).sha256 == load_fits().sha256


def test_bundled_copy_loads(tmp_path, text):
    # The edits below start from this text: unedited, it must load.
    fits = load_fits(_write(tmp_path, text))
    assert fits.mass.mass_kg == 1.221


@pytest.mark.parametrize("case", list(BROKEN))
def test_broken_fits_raise_naming_file_and_key(tmp_path, text, case):
    edit, key = BROKEN[case]
    path = _write(tmp_path, edit(text))
    with pytest.raises(FitsError) as info:
        load_fits(path)
    message = str(info.value)
    assert str(path) in message
    assert key in message


def test_cubic_with_20_numbers_really_has_20(text):
    import tomllib

    assert len(tomllib.loads(_drop_last_cubic(text))["elevator"]["cubic"]) == 20


def test_missing_file(tmp_path):
    path = tmp_path / "no_such_fits.toml"
    with pytest.raises(FitsError) as info:
        load_fits(path)
    assert str(path) in str(info.value)


def test_fits_error_is_a_value_error():
    assert issubclass(FitsError, ValueError)


def test_with_mode_rejects_unknown_mode():
    with pytest.raises(FitsError):
        load_fits().with_mode("corrected")


def test_generate_writes_nothing_for_a_bad_fits_file(tmp_path, text):
    from jsbsim_mxs import cli

    bad = _write(tmp_path, BROKEN["missing key"][0](text))
    out = tmp_path / "out"
    try:
        code = cli.main(["generate", "--fits", str(bad), "--root", str(out)])
    except SystemExit as exc:
        code = exc.code
    assert code == 2
    written = [p for p in out.rglob("*") if p.is_file()] if out.exists() else []
    assert written == []
