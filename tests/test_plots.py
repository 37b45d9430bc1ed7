"""Trajectory CSV round trips and error messages; figures and env frames are drawn and not blank."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from jsbsim_mxs.flight import trajectory
from jsbsim_mxs.plots import plots


def pull_up(n: int = 300, dt: float = 0.01) -> dict[str, np.ndarray]:
    """A level run (segment 0) then a pull-up arc with pitch 0 → 90° (segment 1), z down."""
    t = dt * np.arange(1, n + 1)
    s = np.clip((t - 1.0) / (t[-1] - 1.0), 0.0, 1.0)
    theta = 0.5 * np.pi * (3 * s**2 - 2 * s**3)
    speed = 15.0 - 10.0 * s
    x = np.cumsum(speed * np.cos(theta) * dt)
    z = -np.cumsum(speed * np.sin(theta) * dt)  # climbing: z goes negative
    alpha = np.radians(5.0) * np.sin(np.pi * s)
    zero = np.zeros(n)
    segment = (t > 1.0).astype(int)
    return {
        "time": t, "x": x, "y": zero, "z": z,
        "u": speed * np.cos(alpha), "v": zero, "w": speed * np.sin(alpha),
        "qx": zero, "qy": np.sin(theta / 2), "qz": zero, "qw": np.cos(theta / 2),
        "p": zero, "q": np.gradient(theta, dt), "r": zero, "alpha": alpha, "airspeed": speed,
        "elevator": np.radians(10.0) * s, "throttle": 0.3 + 0.6 * s,
        "pitch": theta, "reward": np.where(np.arange(n) == n - 1, 42.5, 0.0),
        "manoeuvre": np.where(segment == 0, "descent", "hover"), "segment": segment,
    }  # fmt: skip


def test_round_trip_is_exact_and_byte_stable(tmp_path: Path) -> None:
    data = pull_up()
    data["x"] = data["x"] + 1e-13 * np.pi  # digits that a short format would lose
    for i, name in enumerate(("phi", "theta", "psi", "beta", "aileron", "rudder")):  # 6-DoF
        data[name] = np.sin(np.linspace(0.0, 3.0, len(data["x"])) + i) / 3.0
    a, b = tmp_path / "sub" / "a.csv", tmp_path / "b.csv"
    trajectory.write_csv(a, data)
    trajectory.write_csv(b, data)
    assert a.read_bytes() == b.read_bytes()
    back = trajectory.read_csv(a)
    assert list(back) == [*trajectory.COLUMNS, *trajectory.EXTRA_COLUMNS]
    for name, values in data.items():
        assert np.array_equal(back[name], values), name
    assert back["segment"].dtype.kind == "i"
    assert back["manoeuvre"].dtype.kind == "U"
    assert back["time"].dtype == np.float64
    # Written again from what was read: still the same bytes.
    trajectory.write_csv(b, back)
    assert a.read_bytes() == b.read_bytes()
    assert not list(tmp_path.glob(".*.tmp")) and not list((tmp_path / "sub").glob(".*.tmp"))


def test_required_columns_only_and_lists(tmp_path: Path) -> None:
    data = {name: [0.0, 0.5] for name in trajectory.COLUMNS}
    trajectory.write_csv(tmp_path / "t.csv", data)
    back = trajectory.read_csv(tmp_path / "t.csv")
    assert list(back) == list(trajectory.COLUMNS)
    assert np.array_equal(back["time"], [0.0, 0.5])


def test_write_rejects_unknown_and_missing_columns(tmp_path: Path) -> None:
    data = pull_up(10)
    with pytest.raises(ValueError, match="bogus"):
        trajectory.write_csv(tmp_path / "t.csv", {**data, "bogus": data["x"]})
    del data["qw"]
    with pytest.raises(ValueError, match="'qw'"):
        trajectory.write_csv(tmp_path / "t.csv", data)
    assert not list(tmp_path.iterdir())


def test_failed_write_leaves_no_file(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    data = pull_up(10)
    bad = {**data, "z": data["z"].copy()}
    bad["z"][4] = np.nan
    with pytest.raises(ValueError, match=r"row 5, column 'z'"):
        trajectory.write_csv(tmp_path / "nan.csv", bad)
    assert not list(tmp_path.iterdir())

    # A failure in the middle of writing: the old file survives and no temporary is left.
    target = tmp_path / "t.csv"
    trajectory.write_csv(target, data)
    before = target.read_bytes()

    class BoomError(RuntimeError):
        pass

    def explode(*args: object, **kwargs: object) -> None:
        raise BoomError

    monkeypatch.setattr(trajectory.csv, "writer", explode)
    with pytest.raises(BoomError):
        trajectory.write_csv(target, {**data, "x": data["x"] + 1})
    with pytest.raises(BoomError):
        trajectory.write_csv(tmp_path / "new.csv", data)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["t.csv"]
    assert target.read_bytes() == before


def _write_text(path: Path, rows: list[list[str]]) -> Path:
    path.write_text("\n".join(",".join(r) for r in rows) + "\n", encoding="utf-8")
    return path


def _plain_rows(n: int = 4) -> list[list[str]]:
    header = list(trajectory.COLUMNS)
    return [header] + [[str(0.1 * i)] * len(header) for i in range(n)]


def test_read_errors_name_file_row_and_column(tmp_path: Path) -> None:
    rows = _plain_rows()
    rows[3][trajectory.COLUMNS.index("z")] = "abc"
    path = _write_text(tmp_path / "abc.csv", rows)
    with pytest.raises(trajectory.TrajectoryError) as err:
        trajectory.read_csv(path)
    message = str(err.value)
    assert "abc.csv" in message and "row 3" in message and "'z'" in message
    assert "\n" not in message

    rows = _plain_rows()
    rows[2][trajectory.COLUMNS.index("alpha")] = "nan"
    with pytest.raises(trajectory.TrajectoryError, match=r"row 2, column 'alpha'.*non-finite"):
        trajectory.read_csv(_write_text(tmp_path / "nan.csv", rows))

    rows = [r[:-1] for r in _plain_rows()]  # drops 'throttle'
    with pytest.raises(trajectory.TrajectoryError, match=r"missing.*'throttle'"):
        trajectory.read_csv(_write_text(tmp_path / "missing.csv", rows))

    (tmp_path / "empty.csv").write_text("", encoding="utf-8")
    with pytest.raises(trajectory.TrajectoryError, match=r"empty\.csv.*empty"):
        trajectory.read_csv(tmp_path / "empty.csv")

    with pytest.raises(trajectory.TrajectoryError, match=r"nowhere\.csv"):
        trajectory.read_csv(tmp_path / "nowhere.csv")
    assert issubclass(trajectory.TrajectoryError, ValueError)


def test_pitch_from_quaternion_recovers_theta() -> None:
    theta = np.radians(np.arange(-179.0, 179.0 + 1e-9, 0.5))
    qy, qw = np.sin(theta / 2), np.cos(theta / 2)
    assert np.allclose(trajectory.pitch_from_quaternion(qy, qw), theta, atol=1e-12)
    # The same rotation with the quaternion's sign flipped.
    assert np.allclose(trajectory.pitch_from_quaternion(-qy, -qw), theta, atol=1e-12)
    # Continuous through ±90°: no jumps bigger than the sample spacing.
    near = np.radians(np.linspace(60.0, 120.0, 601))
    for sign in (1.0, -1.0):
        got = trajectory.pitch_from_quaternion(np.sin(sign * near / 2), np.cos(sign * near / 2))
        assert np.max(np.abs(np.diff(got))) < 2 * np.radians(0.1)
    assert math.isclose(float(trajectory.pitch_from_quaternion(1.0, 0.0)), math.pi)
    assert math.isclose(float(trajectory.pitch_from_quaternion(-1.0, 0.0)), math.pi)


def _assert_png_drawn(path: Path) -> None:
    from matplotlib import image

    assert path.is_file() and path.stat().st_size > 1000
    pixels = image.imread(path)
    assert pixels.ndim == 3 and pixels.shape[0] > 100 and pixels.shape[1] > 100
    assert np.ptp(pixels[..., :3]) > 0.5  # not a blank page


def test_side_view_and_traces_are_drawn(tmp_path: Path) -> None:
    data = pull_up()
    out = plots.plot_side_view(
        data, tmp_path / "figs" / "side.png", waypoints=[(5.0, -2.0), (12.0, -8.0)],
        obstacles=[(14.0, -4.0, 18.0, 2.0)], title="pull-up",
    )  # fmt: skip
    assert out == tmp_path / "figs" / "side.png"
    _assert_png_drawn(out)
    _assert_png_drawn(plots.plot_traces(data, tmp_path / "traces.png", title="pull-up"))

    # Only the required columns: pitch from the quaternion, one segment, no reward panel.
    plain = {name: data[name] for name in trajectory.COLUMNS}
    _assert_png_drawn(plots.plot_side_view(plain, tmp_path / "plain_side.png"))
    _assert_png_drawn(plots.plot_traces(plain, tmp_path / "plain_traces.png"))


def test_traces_show_the_euler_pitch_of_a_six_dof_flight() -> None:
    data = pull_up()
    planar = plots.trace_panels(data)[4]
    assert planar[1] == "θ (deg)"
    np.testing.assert_allclose(planar[0], np.degrees(trajectory.pitch_of(data)))
    # A 6-DoF flight heading east at -7 deg of Euler pitch: its planar pitch reads about -90.
    n = len(data["time"])
    six = {**data, "theta": np.full(n, np.radians(-7.0)), "psi": np.full(n, np.pi / 2),
           "pitch": np.full(n, np.arctan2(np.sin(np.radians(-7.0)), 0.0))}
    values, label = plots.trace_panels(six)[4]
    assert label == "θ, Euler (deg)"
    np.testing.assert_allclose(values, -7.0)
    assert np.all(np.degrees(six["pitch"]) < -89.0)


def test_plots_name_missing_columns(tmp_path: Path) -> None:
    data = {k: v for k, v in pull_up(20).items() if k != "z"}
    with pytest.raises(ValueError, match="'z'"):
        plots.plot_side_view(data, tmp_path / "side.png")
    data = {k: v for k, v in pull_up(20).items() if k != "elevator"}
    with pytest.raises(ValueError, match="'elevator'"):
        plots.plot_traces(data, tmp_path / "traces.png")
    assert not list(tmp_path.iterdir())


def test_render_frame_shape_and_attitude() -> None:
    history = np.column_stack((np.linspace(-15.0, 0.0, 50), np.linspace(3.0, 0.0, 50)))
    level = plots.render_frame(0.0, 0.0, 0.0, history=history)
    assert level.shape == (160, 240, 3) and level.dtype == np.uint8
    nose_up = plots.render_frame(0.0, 0.0, np.radians(90.0), history=history)
    assert not np.array_equal(level, nose_up)
    # The cached canvas is reused: the same state draws the same image.
    assert np.array_equal(level, plots.render_frame(0.0, 0.0, 0.0, history=history))
    for width, height in ((29, 17), (320, 200)):
        frame = plots.render_frame(3.0, -2.0, 0.3, width=width, height=height)
        assert frame.shape == (height, width, 3) and frame.dtype == np.uint8
