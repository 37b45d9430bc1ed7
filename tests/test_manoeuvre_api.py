"""The public manoeuvre API: a manoeuvre defined here, outside the package, used like a built-in.

It is registered, named by import path and by file path, validated in the env and in config
files, trained for a few thousand steps through the CLI and evaluated in a fresh process. The
worked example examples/perch.py is checked against docs/MANOEUVRE-API.md.
"""

from __future__ import annotations

import inspect
import json
import math
import os
import re
import subprocess
import sys
import types
from dataclasses import dataclass, field
from pathlib import Path
from typing import ClassVar

import pytest

import jsbsim_mxs
from jsbsim_mxs import (
    Manoeuvre,
    ManoeuvreError,
    Outcome,
    StepState,
    make_manoeuvre,
    manoeuvre_class,
    manoeuvre_params,
    param,
    register_manoeuvre,
    registered_manoeuvres,
)
from jsbsim_mxs.envs.rewards import MANOEUVRES, Climb, Descent, Hover, Turnaround
from jsbsim_mxs.manoeuvres import _REGISTRY, RESERVED_NAMES, build_manoeuvres, manoeuvre_spec
from jsbsim_mxs.training.config import _SCHEMA, ConfigError, load_config, load_preset

HERE = Path(__file__).resolve()
REPO = HERE.parent.parent
PERCH = REPO / "examples" / "perch.py"


@register_manoeuvre
@dataclass
class HoldLevel(Manoeuvre):
    """Fly on to x_end holding the start height; success within ``tolerance``."""

    name: ClassVar[str] = "hold_level"
    x_end: float = param(25.0, gt=0, doc="m ahead where it ends")
    tolerance: float = param(2.0, gt=0, doc="m of height error that still succeeds")
    w_step: float = 0.0
    _deepest: float = field(default=0.0, init=False, repr=False)

    def reset(self) -> None:
        self._deepest = 0.0

    def step(self, s: StepState) -> Outcome:
        self._deepest = max(self._deepest, abs(s.z))
        if s.x > self.x_end:
            r = 10.0 - self._deepest
            return Outcome(r, True, "x_end", {"end": r, "deepest": self._deepest},
                           self._deepest <= self.tolerance)
        return Outcome(self.w_step, False, None, {"end": 0.0, "deepest": self._deepest})

    def marks(self) -> dict[str, list[tuple[float, ...]]]:
        return {"waypoints": [(self.x_end, 0.0)]}


def st(**kw: float) -> StepState:
    base = dict(x=5.0, z=0.0, u=15.0, w=0.5, theta=0.03, q=0.0, speed=15.0, n=1)
    return StepState(**{**base, **kw})


# ---------------------------------------------------------------- the published four


def test_published_manoeuvres_are_registered_through_the_api():
    assert registered_manoeuvres()[:4] == MANOEUVRES == ("descent", "hover", "turnaround", "climb")
    for cls in (Descent, Hover, Turnaround, Climb):
        assert issubclass(cls, Manoeuvre)
        assert _REGISTRY[cls.name].target is cls and _REGISTRY[cls.name].portable
        assert manoeuvre_class(cls.name) is cls
        assert manoeuvre_spec(cls) == cls.name
        assert manoeuvre_class(f"jsbsim_mxs.envs.rewards:{cls.__name__}") is cls
    p = manoeuvre_params("descent")
    assert list(p) == ["x_lim", "u_lim", "w_climb", "w_theta", "w_wp", "waypoints", "v0"]
    assert (p["x_lim"].default, p["x_lim"].gt, p["x_lim"].what) == (30.0, 0.0, "a number > 0")
    assert not p["v0"].settable and "v0" not in manoeuvre_params("descent", settable_only=True)
    assert manoeuvre_params("hover")["hover_steps"].what == "an integer >= 1"


def test_env_builds_through_the_registry():
    """A subclass registered under a new name reaches the env by that name, like a built-in."""

    @dataclass(frozen=True)
    class Quick(Climb):
        name: ClassVar[str] = "quick_climb"

    register_manoeuvre(Quick)
    built = build_manoeuvres(["quick_climb", "hover"], {"x_lim": 12.0, "hover_steps": 9})
    assert list(built) == ["quick_climb", "hover"]
    assert built["quick_climb"] == Quick(x_lim=12.0) and built["hover"] == Hover(hover_steps=9)
    with pytest.raises(ManoeuvreError, match="already registered"):
        register_manoeuvre("quick_climb", "jsbsim_mxs.envs.rewards:Climb")
    assert manoeuvre_spec(Quick) == "quick_climb"  # defined in a function: known here only


def test_register_by_import_path_is_lazy_and_checked():
    register_manoeuvre("hold_level_lazy", "test_manoeuvre_api:Nowhere")
    with pytest.raises(ManoeuvreError, match="has no Nowhere"):
        manoeuvre_class("hold_level_lazy")
    register_manoeuvre("hold_level_lazy", f"{HERE}:HoldLevel", replace=True)
    with pytest.raises(ManoeuvreError, match="is named 'hold_level'"):
        manoeuvre_class("hold_level_lazy")
    with pytest.raises(ManoeuvreError, match="letters"):
        register_manoeuvre("bad name", "x:Y")


# ---------------------------------------------------------------- naming and loading


def test_file_and_module_paths_find_the_same_manoeuvre():
    by_file = manoeuvre_class(f"{HERE}:HoldLevel")
    assert by_file.name == "hold_level" and by_file is not HoldLevel  # a second import
    assert manoeuvre_class(f"{HERE}:HoldLevel") is by_file  # ... made once per path
    assert manoeuvre_spec(by_file) == f"{HERE}:HoldLevel"
    assert manoeuvre_class("hold_level") in (HoldLevel, by_file)
    rel = manoeuvre_class("test_manoeuvre_api.py:HoldLevel", base=HERE.parent)
    assert rel is by_file


@pytest.mark.parametrize(("spec", "match"), [
    ("loop", r"unknown manoeuvre 'loop'; valid names: descent, hover, turnaround, climb"),
    ("no_such_module_xyz:Perch", r"cannot import no_such_module_xyz: ModuleNotFoundError"),
    ("jsbsim_mxs.envs.rewards:Nope", r"jsbsim_mxs.envs.rewards has no Nope"),
    ("jsbsim_mxs.envs.rewards:StepState", r"not a jsbsim_mxs.Manoeuvre subclass"),
    ("missing_file.py:Perch", r"no such file"),
    (":Perch", r"expected 'package.module:Class'"),
])
def test_bad_specs_are_one_line_errors(spec, match):
    with pytest.raises(ManoeuvreError, match=match) as info:
        manoeuvre_class(spec)
    assert "\n" not in str(info.value)


def test_a_module_that_fails_to_import_is_one_line(tmp_path):
    bad = tmp_path / "broken.py"
    bad.write_text("import math\nraise RuntimeError('no\\nway')\n")
    with pytest.raises(ManoeuvreError, match=r"broken.py:X.*RuntimeError: no way") as info:
        manoeuvre_class(f"{bad}:X")
    assert "\n" not in str(info.value)
    syntax = tmp_path / "syntax.py"
    syntax.write_text("def (:\n")
    with pytest.raises(ManoeuvreError, match="SyntaxError"):
        manoeuvre_class(f"{syntax}:X")


def test_classes_that_cannot_be_manoeuvres_are_refused():
    class NotData(Manoeuvre):
        name: ClassVar[str] = "not_data"

        def step(self, s: StepState) -> Outcome:
            return Outcome(0.0, False, None, {})

    with pytest.raises(ManoeuvreError, match="must be a dataclass"):
        register_manoeuvre(NotData)

    @dataclass
    class NoName(HoldLevel):
        name: ClassVar[str] = "2fast"

    with pytest.raises(ManoeuvreError, match="name must be"):
        register_manoeuvre(NoName)

    @dataclass
    class Reserved(HoldLevel):
        name: ClassVar[str] = "reserved"
        airspeed: float = 3.0

    with pytest.raises(ManoeuvreError, match="'airspeed' is an environment option"):
        register_manoeuvre(Reserved)

    @dataclass
    class BadType(HoldLevel):
        name: ClassVar[str] = "bad_type"
        table: dict = field(default_factory=dict)

    with pytest.raises(ManoeuvreError, match="parameter table has type"):
        register_manoeuvre(BadType)

    @dataclass
    class BadDefault(HoldLevel):
        name: ClassVar[str] = "bad_default"
        x_end: float = param(-1.0, gt=0)

    with pytest.raises(ManoeuvreError, match=r"'bad_default': x_end must be a number > 0"):
        register_manoeuvre(BadDefault)

    @dataclass
    class NoStep(Manoeuvre):
        name: ClassVar[str] = "no_step"

    with pytest.raises(ManoeuvreError, match="does not define step"):
        register_manoeuvre(NoStep)


def test_reserved_names_cover_the_env_and_config_options():
    from jsbsim_mxs.envs.env import MXSEnv

    options = set(inspect.signature(MXSEnv.__init__).parameters) - {"self", "reward_params"}
    assert options <= RESERVED_NAMES
    assert set(_SCHEMA["env"]) <= RESERVED_NAMES


# ---------------------------------------------------------------- parameter validation


@pytest.mark.parametrize(("params", "match"), [
    ({"nope": 1.0}, r"unknown parameter 'nope' \(hold_level takes tolerance, w_step, x_end\)"),
    ({"x_end": "30"}, r"manoeuvre 'hold_level': x_end must be a number > 0, got '30'"),
    ({"x_end": True}, r"manoeuvre 'hold_level': x_end must be a number > 0"),
    ({"tolerance": math.nan}, r"manoeuvre 'hold_level': tolerance must be a number > 0"),
    ({"w_step": math.inf}, r"manoeuvre 'hold_level': w_step must be a finite number, got inf"),
    ({"x_end": 0}, r"manoeuvre 'hold_level': x_end must be a number > 0, got 0"),
])
def test_env_validates_parameters_of_a_user_manoeuvre(params, match):
    from jsbsim_mxs.envs.env import MXSEnv

    with pytest.raises(ValueError, match=match) as info:
        MXSEnv(manoeuvre="hold_level", **params)
    assert "\n" not in str(info.value)


def test_make_manoeuvre_converts_and_checks():
    m = make_manoeuvre("hold_level", x_end=30)
    assert m.x_end == 30.0 and isinstance(m.x_end, float)
    with pytest.raises(ManoeuvreError, match=r"'hold_level' does not take parameter\(s\) x_lim"):
        make_manoeuvre("hold_level", x_lim=3.0)


def write(tmp_path: Path, text: str, name: str = "run.toml") -> Path:
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    return path


USER = f'[env]\nmanoeuvre = "{HERE}:HoldLevel"\n'


@pytest.mark.parametrize(("extra", "match"), [
    ("nope = 1\n", r"unknown key env\.nope; valid keys: .*x_end, tolerance, w_step"),
    ('x_end = "far"\n', r"env\.x_end must be a number > 0 \(manoeuvre 'hold_level'\), got 'far'"),
    ("tolerance = nan\n", r"env\.tolerance must be a number > 0 \(manoeuvre 'hold_level'\)"),
    ("w_step = -inf\n", r"env\.w_step must be a finite number"),
    ("x_end = true\n", r"env\.x_end must be"),
    ("x_lim = 30.0\n", r"env\.x_lim is not used by hold_level \(it takes x_end, tolerance"),
])
def test_config_validates_parameters_of_a_user_manoeuvre(tmp_path, extra, match):
    path = write(tmp_path, USER + extra)
    with pytest.raises(ConfigError, match=re.escape(str(path)) + ": " + match) as info:
        load_config(path)
    assert "\n" not in str(info.value)


@pytest.mark.parametrize(("text", "match"), [
    ('[env]\nmanoeuvre = "nowhere.py:Perch"\n', r"env\.manoeuvre: manoeuvre 'nowhere.py:Perch'"),
    ('[env]\nmanoeuvres = ["hover", "no_mod_q:P"]\n', r"env\.manoeuvres: .*cannot import"),
    (f'[env]\nmanoeuvres = ["hold_level", "{HERE}:HoldLevel"]\n', r"env\.manoeuvres names "
     "manoeuvre 'hold_level' twice"),
    ("[env]\nmanoeuvre = 3\n", r"env\.manoeuvre must be a manoeuvre name"),
])
def test_config_names_a_bad_manoeuvre(tmp_path, text, match):
    path = write(tmp_path, text)
    with pytest.raises(ConfigError, match=re.escape(str(path)) + ": " + match):
        load_config(path)


LEVEL_COPY = """
from dataclasses import dataclass
from typing import ClassVar

from jsbsim_mxs import Manoeuvre, Outcome, param


@dataclass
class HoldLevel(Manoeuvre):
    name: ClassVar[str] = "level_copy"
    x_end: float = param(25.0, gt=0)
    tolerance: float = 2.0
    w_step: float = 0.0

    def step(self, s):
        return Outcome(0.0, s.x > self.x_end, None, {})
"""


def test_config_with_a_user_manoeuvre_round_trips(tmp_path):
    (tmp_path / "sub").mkdir()
    (tmp_path / "sub" / "level.py").write_text(LEVEL_COPY)
    path = write(tmp_path / "sub", '[env]\nmanoeuvre = "level.py:HoldLevel"\nx_end = 40\n')
    cfg = load_config(path)
    spec = f"{tmp_path / 'sub' / 'level.py'}:HoldLevel"  # made absolute: a run folder keeps it
    assert cfg.env_kwargs()["manoeuvre"] == spec
    assert {k: cfg.env_kwargs()[k] for k in ("x_end", "tolerance", "w_step")} == {
        "x_end": 40.0, "tolerance": 2.0, "w_step": 0.0}
    again = load_config(write(tmp_path, cfg.to_toml(), "again.toml"))
    assert again == cfg and again.to_toml() == cfg.to_toml()
    # Switching to a published manoeuvre drops the user parameters; back again, defaults.
    climb = cfg.with_overrides({"env.manoeuvre": "climb"})
    assert "x_end" not in climb.env and climb.env_kwargs()["x_lim"] == 30.0
    assert climb.with_overrides({"env.manoeuvre": spec}).env["x_end"] == 25.0
    several = load_preset("F").with_overrides({"env.manoeuvres": ["hover", spec]})
    assert several.env_kwargs()["manoeuvres"] == ("hover", spec)
    assert several.env_kwargs()["hover_steps"] == 250 and several.env_kwargs()["x_end"] == 25.0


def test_published_presets_are_unchanged_by_the_api():
    text = load_preset("B").to_toml()
    assert text.split("[policy]")[0] == (
        'description = "Run B: descent through waypoints (10, -2) and (30, 5)"\n\n[env]\n'
        'manoeuvre = "descent"\nreduced_observation = false\nx_lim = 45.0\nu_lim = 25.0\n'
        "w_climb = 1.0\nw_theta = 0.0\nw_wp = 0.15\nwaypoints = [[10.0, -2.0], [30.0, 5.0]]\n"
        'start = "published"\nairspeed = 15.0\nairspeed_noise = 0.0\nalpha_noise = 0.0\n'
        "gamma_noise = 0.0\nmax_steps = 1000\n\n")


# ---------------------------------------------------------------- the env, train, evaluate


def test_env_flies_a_user_manoeuvre_alone_and_beside_a_published_one():
    from jsbsim_mxs.envs.env import MXSEnv

    env = MXSEnv(manoeuvres=["hover", f"{HERE}:HoldLevel"], reduced_observation=True,
                 x_end=3.0, hover_steps=400)
    assert env.manoeuvre_names == ("hover", "hold_level")
    assert env.rewards["hold_level"].x_end == 3.0 and env.rewards["hover"].hover_steps == 400
    obs, info = env.reset(seed=0, options={"manoeuvre": "hold_level"})
    assert list(obs[-2:]) == [0.0, 1.0]
    done, n = False, 0
    while not done:
        obs, reward, term, trunc, info = env.step([0.0, 0.5])
        n, done = n + 1, term or trunc
    assert term and info["end_reason"] == "x_end" and info["manoeuvre"] == "hold_level"
    assert reward == pytest.approx(10.0 - info["terms"]["deepest"])
    assert info["success"] is (info["terms"]["deepest"] <= 2.0)
    assert n < 30  # 3 m at about 15 m/s


def test_train_and_evaluate_a_user_manoeuvre_through_the_cli(tmp_path):
    from jsbsim_mxs.cli import main

    config = write(tmp_path, f'description = "hold level"\n{USER}x_end = 20.0\n'
                             "reduced_observation = true\n[train]\ncheckpoint_every = 512\n")
    out = tmp_path / "run"
    assert main(["train", "--config", str(config), "--steps", "1024", "--set", "ppo.n_steps=256",
                 "--out", str(out), "--no-progress", "--no-eval"]) == 0
    saved = (out / "config.toml").read_text()
    assert f'manoeuvre = "{HERE}:HoldLevel"' in saved and "x_end = 20.0" in saved
    meta = json.loads((out / "metadata.json").read_text())["manoeuvres"]["hold_level"]
    assert meta["source"] == str(HERE) and len(meta["source_sha256"]) == 64
    # A fresh process finds the manoeuvre from the run folder's config alone.
    done = subprocess.run([sys.executable, "-m", "jsbsim_mxs.cli", "evaluate", str(out),
                           "--episodes", "2"], capture_output=True, text=True, timeout=300,
                          cwd=tmp_path, env={**os.environ, "PYTHONPATH": str(REPO)})
    assert done.returncode == 0, done.stderr
    assert re.search(r"^hold_level: success [0-9.]+, terminal reward .* over 2 episode",
                     done.stdout, re.M)
    summary = json.loads((out / "eval" / "summary.json").read_text())
    result = summary["manoeuvres"]["hold_level"]
    first = result["first_episode"]
    assert first["manoeuvre"] == "hold_level" and isinstance(first["success"], bool)
    assert set(first["terms"]) == {"end", "deepest"}
    if first["end_reason"] == "x_end":
        assert first["terminal_reward"] == pytest.approx(10.0 - first["terms"]["deepest"])
        assert first["success"] is (first["terms"]["deepest"] <= 2.0)
    assert result["success_rate"] in (0.0, 0.5, 1.0)
    for name in ("output.csv", "side.png", "traces.png"):
        assert (out / "eval" / name).stat().st_size > 1000
    # The robustness ladder flies it as it flies the published manoeuvres.
    ladder = write(tmp_path, '[[level]]\nname = "calm"\n[[level]]\nname = "headwind"\n'
                             "wind = { steady = { north = -3.0, down = 0.0 } }\n", "ladder.toml")
    assert main(["robustness", str(out), "--episodes", "2", "--levels", str(ladder),
                 "--no-progress"]) == 0
    rob = json.loads((out / "robustness" / "robustness.json").read_text())
    assert rob["manoeuvres"] == ["hold_level"]
    assert [lv["manoeuvres"]["hold_level"]["episodes"] for lv in rob["levels"]] == [2, 2]


def test_cli_reports_a_bad_user_manoeuvre_in_one_line(tmp_path, capsys):
    from jsbsim_mxs.cli import main

    config = write(tmp_path, USER + "x_end = -3\n")
    assert main(["train", "--config", str(config), "--out", str(tmp_path / "r")]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("jsbsim-mxs train: error: ") and "env.x_end" in err and "\n" not in err
    assert not (tmp_path / "r").exists()
    assert main(["train", "--config", str(write(tmp_path, USER, "ok.toml")), "--set",
                 "env.tolerance=0", "--out", str(tmp_path / "r")]) == 2
    assert "env.tolerance must be a number > 0" in capsys.readouterr().err


def test_the_example_in_the_docs_runs():
    text = (REPO / "docs" / "MANOEUVRE-API.md").read_text()
    code = text.split("```python\n", 1)[1].split("```", 1)[0]
    module = types.ModuleType("doc_example")  # as if the user's own module
    sys.modules["doc_example"] = module
    # dont_inherit: run it as written, without this test module's __future__ import
    exec(compile(code, "MANOEUVRE-API.md", "exec", dont_inherit=True), module.__dict__)
    level = make_manoeuvre("level", x_end=3)
    assert isinstance(level, module.Level) and level.x_end == 3.0
    assert manoeuvre_spec(module.Level) == "doc_example:Level"
    level.reset()
    assert not level.step(st(x=2.0, z=1.5)).terminated
    out = level.step(st(x=3.5, z=0.5))
    assert (out.reward, out.reason, out.success) == (10.0 - 1.5, "x_end", True)


# ---------------------------------------------------------------- the worked example


@pytest.fixture(scope="module")
def Perch():  # noqa: N802 - a class
    return manoeuvre_class(f"{PERCH}:Perch")


def test_perch_example_config_loads(Perch):
    cfg = load_config(REPO / "examples" / "perch.toml")
    kw = cfg.env_kwargs()
    assert kw["manoeuvre"] == f"{PERCH}:Perch" and kw["max_steps"] == 300
    assert (kw["ahead"], kw["below"], kw["radius"], kw["max_speed"]) == (20.0, 5.0, 1.0, 3.0)
    assert jsbsim_mxs.manoeuvre_class("perch") is Perch  # the example registers itself


def test_perch_reward_ends_and_success_as_documented(Perch):
    p = Perch()
    up, level_pitch = math.radians(90.0), 1.0 + (math.radians(45.0) - 0.03) / math.radians(45.0)
    # m = max(d / radius, V / max_speed, pitch term); each new best of c = 1 / max(m, 1) pays
    # w_best times its gain, from the second step on.
    out = p.step(st(x=17.0, z=1.0, speed=6.0, n=1))  # d = 5
    assert (out.reward, out.terminated) == (0.0, False) and out.terms["margin"] == 5.0
    assert p.step(st(x=10.0, z=5.0, speed=6.0, n=2)).reward == 0.0  # d = 10: no new best
    out = p.step(st(x=16.0, z=5.0, speed=6.0, n=3))  # d = 4: a new best
    assert out.reward == out.terms["best"] == pytest.approx(100.0 * (1 / 4 - 1 / 5))
    assert p.step(st(x=20.0, z=5.0, speed=1.0, n=4)).terms["margin"] == pytest.approx(
        level_pitch)  # level, not nose-up: the pitch term binds
    out = p.step(st(x=20.3, z=5.4, speed=2.9, theta=up, n=5))  # d = 0.5
    assert (out.terminated, out.reason, out.success) == (True, "perched", True)
    assert out.terms["margin"] == pytest.approx(2.9 / 3.0)
    assert out.reward == pytest.approx(300.0 + 100.0 * (1.0 - 1 / level_pitch))
    for miss in (dict(x=20.0, z=6.01), dict(speed=3.01), dict(theta=math.radians(44.9)),
                 dict(theta=math.radians(135.1))):
        out = p.step(st(**{"x": 20.0, "z": 5.0, "speed": 1.0, "theta": up, "n": 1, **miss}))
        assert not out.terminated and not out.success and out.terms["margin"] > 1.0, miss
    for edge in (dict(z=6.0), dict(speed=3.0), dict(theta=math.radians(45.0)),
                 dict(theta=math.radians(135.0))):
        out = p.step(st(**{"x": 20.0, "z": 5.0, "speed": 1.0, "theta": up, "n": 1, **edge}))
        assert out.success, edge  # the bounds are inclusive
    for state, reason in ((dict(x=-0.01), "behind_start"), (dict(x=22.01), "hit_wall"),
                          (dict(z=10.01), "hit_ground"), (dict(z=-10.01), "hit_ceiling"),
                          (dict(x=-1.0, z=11.0), "behind_start")):
        p.step(st(x=10.0, z=5.0, speed=6.0, n=1))  # best so far: d = 10
        out = p.step(st(**state, speed=6.0, n=2))
        assert (out.terminated, out.reason, out.success) == (True, reason, False)
        gain = 100.0 * max(1 / out.terms["margin"] - 1 / 10.0, 0.0)
        assert out.reward == pytest.approx(-10.0 + gain)
    assert not p.step(st(x=22.0, z=10.0)).terminated  # the space's bounds are inside


def test_perch_parameters_are_checked(Perch):
    with pytest.raises(ManoeuvreError, match="'perch': min_pitch_deg must be <= max_pitch_deg"):
        Perch(min_pitch_deg=100.0, max_pitch_deg=90.0)
    with pytest.raises(ManoeuvreError, match="'perch': radius must be smaller"):
        Perch(radius=3.0)
    with pytest.raises(ManoeuvreError, match="'perch': ahead must be a number > 0"):
        Perch(ahead=0.0)
