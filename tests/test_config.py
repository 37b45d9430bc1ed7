"""Run configurations: presets, round trips, overrides and every kind of error."""

from __future__ import annotations

import inspect
import json
import re
from pathlib import Path

import pytest

from jsbsim_mxs.training import config
from jsbsim_mxs.training.config import (
    PRESETS,
    PUBLISHED_PRESETS,
    ConfigError,
    RunConfig,
    describe_changes,
    load_config,
    load_preset,
    load_waypoints,
    preset_path,
)

SB3_PPO_DEFAULTS = {
    "learning_rate": 3e-4,
    "n_steps": 2048,
    "batch_size": 64,
    "n_epochs": 10,
    "gamma": 0.99,
    "gae_lambda": 0.95,
    "clip_range": 0.2,
    "ent_coef": 0.0,
    "vf_coef": 0.5,
    "max_grad_norm": 0.5,
}
COMMON = {"start": "published", "airspeed": 15.0, "airspeed_noise": 0.0, "alpha_noise": 0.0,
          "gamma_noise": 0.0}
COMMON["max_steps"] = 1000
DESCENT = {"x_lim": 30.0, "u_lim": 25.0, "w_climb": 1.0, "w_theta": 0.0, "w_wp": 0.0}
DESCENT["waypoints"] = ()

# The table of runs in docs/MANOEUVRES.md: env_kwargs, depth, timesteps.
EXPECTED = {
    "A": ({"manoeuvre": "descent", "reduced_observation": False, **DESCENT}, 2, 500_000),
    "B": (
        {
            "manoeuvre": "descent",
            "reduced_observation": False,
            **DESCENT,
            "x_lim": 45.0,
            "w_wp": 0.15,
            "waypoints": ((10.0, -2.0), (30.0, 5.0)),
        },
        2,
        500_000,
    ),
    "C": ({"manoeuvre": "hover", "reduced_observation": False, "hover_steps": 250}, 2, 1_500_000),
    "D": ({"manoeuvre": "turnaround", "reduced_observation": True, "w_climb": 1.0}, 2, 500_000),
    "E": (
        {"manoeuvre": "climb", "reduced_observation": True, "x_lim": 30.0, "w_theta": 0.0},
        2,
        500_000,
    ),
    "F": (
        {
            "manoeuvres": ("hover", "descent"),
            "reduced_observation": True,
            **DESCENT,
            "hover_steps": 250,
        },
        3,
        1_000_000,
    ),
    "G": (
        {
            "manoeuvres": ("hover", "descent"),
            "reduced_observation": True,
            **DESCENT,
            "w_theta": 1.0,
            "hover_steps": 250,
            "airspeed_noise": 1.0,
            "alpha_noise": 0.2,
        },
        3,
        1_000_000,
    ),
}


def write(tmp_path: Path, text: str, name: str = "config.toml") -> Path:
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    return path


def raises(match_file: str, *keys: str):
    """ConfigError whose message names the file and every dotted key given."""
    pattern = re.escape(match_file) + ".*" + ".*".join(re.escape(k) for k in keys)
    return pytest.raises(ConfigError, match=pattern)


# ---------------------------------------------------------------- presets


@pytest.mark.parametrize("name", PUBLISHED_PRESETS)
def test_preset_gives_the_published_run(name):
    env, depth, timesteps = EXPECTED[name]
    cfg = load_preset(name)
    assert cfg.env_kwargs() == {**COMMON, **env}
    assert cfg.policy == {"depth": depth, "width": 64, "activation": "tanh",
                          "critic": "shared", "actor": "shared"}
    assert cfg.ppo == SB3_PPO_DEFAULTS
    assert cfg.train["timesteps"] == timesteps
    assert (cfg.train["n_envs"], cfg.train["seed"]) == (1, 0)
    assert cfg.description.startswith(f"Run {name}")
    assert cfg.source == f"preset {name}"


def test_preset_spot_values():
    assert load_preset("B").env_kwargs()["waypoints"] == ((10.0, -2.0), (30.0, 5.0))
    f = load_preset("F")
    assert f.policy["depth"] == 3
    assert f.env_kwargs()["manoeuvres"] == ("hover", "descent")
    assert "manoeuvre" not in f.env_kwargs()
    assert load_preset("C").train["timesteps"] == 1_500_000


@pytest.mark.parametrize("name", PRESETS)
def test_preset_file_writes_out_every_ppo_key_under_a_comment_header(name):
    text = preset_path(name).read_text(encoding="utf-8")
    assert text.startswith(f"# Run {name.split('-')[0]} ")
    if re.search(r'^base = "', text, flags=re.M):  # its base spells them out; it holds changes
        assert list(load_preset(name).ppo)[:len(SB3_PPO_DEFAULTS)] == list(SB3_PPO_DEFAULTS)
        return
    keys = re.findall(r"^(\w+) =", text.split("[ppo]")[1].split("[")[0], flags=re.M)
    # Every preset spells out the ten published keys; a recipe may add SB3 keywords after them.
    extra = 0 if name in PUBLISHED_PRESETS else len(keys) - len(SB3_PPO_DEFAULTS)
    assert keys[:len(keys) - extra] == list(SB3_PPO_DEFAULTS) and extra >= 0


def test_preset_names_are_case_insensitive_and_checked():
    assert load_preset("e") == load_preset("E")
    assert preset_path("g").name == "G.toml"
    # The message lists every preset, in order.
    with pytest.raises(ConfigError, match=re.escape(", ".join(sorted(PRESETS)))):
        load_preset("Z")


def test_ppo_defaults_match_sb3():
    ppo = pytest.importorskip("stable_baselines3").PPO
    params = inspect.signature(ppo).parameters
    assert {k: params[k].default for k in SB3_PPO_DEFAULTS} == SB3_PPO_DEFAULTS


def test_ppo_kwargs():
    torch = pytest.importorskip("torch")
    kw = load_preset("A").ppo_kwargs()
    assert kw["policy_kwargs"]["net_arch"] == {"pi": [64, 64], "vf": [64, 64]}
    assert kw["policy_kwargs"]["activation_fn"] is torch.nn.Tanh
    assert {k: kw[k] for k in SB3_PPO_DEFAULTS} == SB3_PPO_DEFAULTS
    relu = load_preset("F").with_overrides({"policy.activation": "relu", "policy.width": 32})
    kw = relu.ppo_kwargs()
    assert kw["policy_kwargs"]["net_arch"] == {"pi": [32] * 3, "vf": [32] * 3}
    assert kw["policy_kwargs"]["activation_fn"] is torch.nn.ReLU
    sb3 = pytest.importorskip("stable_baselines3")
    assert set(kw) <= set(inspect.signature(sb3.PPO).parameters)


# ---------------------------------------------------------------- files, defaults, round trip


def test_minimal_file_takes_defaults(tmp_path):
    cfg = load_config(write(tmp_path, '[env]\nmanoeuvre = "climb"\n'))
    assert cfg.env_kwargs() == {
        "manoeuvre": "climb",
        "reduced_observation": False,
        "x_lim": 30.0,
        "w_theta": 0.0,
        **COMMON,
    }
    assert cfg.description == ""
    assert cfg.train == {
        "algo": "PPO",
        "lr_schedule": "constant",
        "advantage_norm": "minibatch",
        "reward_scale": (),
        "grad_clip": "global",
        "timesteps": 500_000,
        "seed": 0,
        "n_envs": 1,
        "vec_env": "dummy",
        "checkpoint_every": 50_000,
        "eval_episodes": 1,
        "eval_every": 20_000,
        "eval_during_episodes": 3,
        "until_success": False,
        "reproducible": True,
        "init_from": "",
        "imitate": "",
        "imitate_episodes": 60,
        "imitate_rounds": 4,
        "imitate_keep": 0.0,
        "imitate_keep_schedule": "constant",
    }


def test_int_given_for_float_becomes_float(tmp_path):
    cfg = load_config(write(tmp_path, '[env]\nmanoeuvre = "climb"\nx_lim = 40\n'))
    assert cfg.env["x_lim"] == 40.0 and isinstance(cfg.env["x_lim"], float)


def test_empty_manoeuvres_beside_manoeuvre_is_fine(tmp_path):
    cfg = load_config(write(tmp_path, '[env]\nmanoeuvre = "hover"\nmanoeuvres = []\n'))
    assert cfg.env_kwargs()["manoeuvre"] == "hover"


@pytest.mark.parametrize("name", PRESETS)
def test_to_toml_round_trips(tmp_path, name):
    cfg = load_preset(name)
    text = cfg.to_toml()
    assert text == cfg.to_toml()
    again = load_config(write(tmp_path, text))
    assert again == cfg
    assert again.to_toml() == text
    assert again.source == str(tmp_path / "config.toml")


def test_to_toml_round_trips_awkward_values(tmp_path):
    cfg = load_preset("B").with_overrides(
        {
            "description": 'quote " backslash \\ tab \t newline \n del \x7f é',
            "ppo.learning_rate": 1.234e-5,
            "train.timesteps": 123_456_789,
            "env.waypoints": [[0, 0], [1e-7, -3.5]],
            "env.start": "trim",
            "env.airspeed": 12.3,
        }
    )
    text = cfg.to_toml()
    assert "timesteps = 123_456_789" in text
    assert load_config(write(tmp_path, text)) == cfg


def test_to_toml_writes_only_what_the_manoeuvre_uses():
    text = load_preset("E").to_toml()
    assert 'manoeuvre = "climb"' in text
    for unused in ("manoeuvres", "w_wp", "waypoints", "u_lim", "hover_steps"):
        assert f"{unused} =" not in text


# ---------------------------------------------------------------- overrides


def test_overrides_apply():
    base = load_preset("A")
    cfg = base.with_overrides({"train.seed": 7, "env.x_lim": 40, "ppo.batch_size": 128})
    assert (cfg.train["seed"], cfg.env["x_lim"], cfg.ppo["batch_size"]) == (7, 40.0, 128)
    assert base.train["seed"] == 0  # the original is untouched
    assert cfg.source == "preset A + <overrides>"
    assert base.with_overrides({}) == base


def test_overrides_are_validated():
    base = load_preset("A")
    with raises("<overrides>", "ppo.batch_size"):
        base.with_overrides({"ppo.batch_size": -3})
    with raises("cli", "train.seed"):
        base.with_overrides({"train.seed": True}, source="cli")
    with raises("<overrides>", "env.hover_steps"):
        base.with_overrides({"env.hover_steps": 100})  # descent has no hover_steps
    with raises("<overrides>", "train.nope"):
        base.with_overrides({"train.nope": 1})
    with raises("<overrides>", "nope"):
        base.with_overrides({"nope.x": 1})
    with raises("<overrides>", "train"):
        base.with_overrides({"train": {"seed": 1}})


def test_override_switching_manoeuvre_drops_inherited_parameters():
    climb = load_preset("B").with_overrides({"env.manoeuvre": "climb"})
    # climb takes an x_lim too, but B's 45 m is the descent's: climb's own 30 m applies
    assert load_preset("B").env["x_lim"] == 45.0 and climb.env_kwargs()["x_lim"] == 30.0
    assert "w_wp" not in climb.env_kwargs() and climb.env["w_wp"] == 0.0
    # kept where the manoeuvre that took it is still flown
    both = load_preset("B").with_overrides({"env.manoeuvres": ["descent", "climb"]})
    assert both.env_kwargs()["x_lim"] == 45.0
    spin = load_preset("roll-recipe").with_overrides({"env.manoeuvre": "spin_recovery"})
    assert load_preset("roll-recipe").env["level_deg"] == 15.0
    assert spin.env_kwargs()["level_deg"] == 20.0  # spin_recovery's, not roll's
    several = load_preset("A").with_overrides({"env.manoeuvres": ["descent", "turnaround"]})
    assert several.env_kwargs()["manoeuvres"] == ("descent", "turnaround")
    assert "manoeuvre" not in several.env_kwargs()
    single = load_preset("F").with_overrides({"env.manoeuvre": "hover"})
    assert set(single.env_kwargs()) == {"manoeuvre", "reduced_observation", "hover_steps", *COMMON}
    with raises("<overrides>", "env.manoeuvre", "env.manoeuvres"):
        load_preset("A").with_overrides({"env.manoeuvre": "hover", "env.manoeuvres": ["climb"]})


def test_waypoints_from_a_file_as_override(tmp_path):
    path = write(tmp_path, "x,z\n5,1\n20,3\n", "wps.csv")
    cfg = load_preset("B").with_overrides({"env.waypoints": load_waypoints(path)})
    assert cfg.env_kwargs()["waypoints"] == ((5.0, 1.0), (20.0, 3.0))


# ---------------------------------------------------------------- errors


BAD = [
    ('[env]\nmanoeuvre = "climb"\nnope = 1\n', ["env.nope"]),
    ('[env]\nmanoeuvre = "climb"\n[nope]\nx = 1\n', ["nope"]),
    ('nope = 1\n[env]\nmanoeuvre = "climb"\n', ["nope"]),
    ("env = 3\n", ["env"]),
    ('[env]\nmanoeuvre = "climb"\n[ppo]\nn_steps = "2048"\n', ["ppo.n_steps"]),
    ('[env]\nmanoeuvre = "climb"\n[ppo]\nn_steps = 2048.0\n', ["ppo.n_steps"]),
    ('[env]\nmanoeuvre = "climb"\n[train]\nseed = true\n', ["train.seed"]),
    ('[env]\nmanoeuvre = "climb"\nx_lim = true\n', ["env.x_lim"]),
    ('[env]\nmanoeuvre = "climb"\nreduced_observation = 1\n', ["env.reduced_observation"]),
    ('[env]\nmanoeuvre = "climb"\n[ppo]\nbatch_size = -3\n', ["ppo.batch_size"]),
    ('[env]\nmanoeuvre = "climb"\n[ppo]\nbatch_size = 1\n', ["ppo.batch_size"]),
    ('[env]\nmanoeuvre = "climb"\n[ppo]\ngamma = 0.0\n', ["ppo.gamma"]),
    ('[env]\nmanoeuvre = "climb"\n[ppo]\ngamma = 1.5\n', ["ppo.gamma"]),
    ('[env]\nmanoeuvre = "climb"\n[ppo]\nlearning_rate = 0\n', ["ppo.learning_rate"]),
    ('[env]\nmanoeuvre = "climb"\n[ppo]\nlearning_rate = inf\n', ["ppo.learning_rate"]),
    ('[env]\nmanoeuvre = "climb"\n[train]\ntimesteps = 0\n', ["train.timesteps"]),
    ('[env]\nmanoeuvre = "climb"\n[train]\nn_envs = 0\n', ["train.n_envs"]),
    ('[env]\nmanoeuvre = "climb"\n[train]\nvec_env = "ray"\n', ["train.vec_env"]),
    ('[env]\nmanoeuvre = "climb"\n[policy]\ndepth = 0\n', ["policy.depth"]),
    ('[env]\nmanoeuvre = "climb"\n[policy]\nwidth = 0\n', ["policy.width"]),
    ('[env]\nmanoeuvre = "climb"\n[policy]\nactivation = "gelu"\n', ["policy.activation"]),
    ('[env]\nmanoeuvre = "climb"\nx_lim = 0\n', ["env.x_lim"]),
    ('[env]\nmanoeuvre = "descent"\nu_lim = -1\n', ["env.u_lim"]),
    ('[env]\nmanoeuvre = "turnaround"\nw_climb = 0\n', ["env.w_climb"]),
    ('[env]\nmanoeuvre = "climb"\nmax_steps = 0\n', ["env.max_steps"]),
    ('[env]\nmanoeuvre = "hover"\nhover_steps = 0\n', ["env.hover_steps"]),
    ('[env]\nmanoeuvre = "climb"\nairspeed = 30.0\n', ["env.airspeed"]),
    ('[env]\nmanoeuvre = "climb"\nstart = "trim"\nairspeed = 9\n', ["env.airspeed"]),
    ('[env]\nmanoeuvre = "climb"\nairspeed = 16.0\n', ["env.airspeed", "env.start"]),
    ('[env]\nmanoeuvre = "climb"\nairspeed_noise = -1\n', ["env.airspeed_noise"]),
    ('[env]\nmanoeuvre = "climb"\ngamma_noise = -0.1\n', ["env.gamma_noise"]),
    ('[env]\nmanoeuvre = "climb"\nairspeed = 25.0\nairspeed_noise = 1\n', ["env.airspeed_noise"]),
    ('[env]\nmanoeuvre = "climb"\nstart = "cold"\n', ["env.start"]),
    ('[env]\nmanoeuvre = "loop"\n', ["env.manoeuvre"]),
    ('[env]\nmanoeuvres = ["hover", "loop"]\n', ["env.manoeuvres"]),
    ('[env]\nmanoeuvres = ["hover", "hover"]\n', ["env.manoeuvres"]),
    ('[env]\nmanoeuvres = "hover"\n', ["env.manoeuvres"]),
    ('[env]\nmanoeuvre = "climb"\nw_wp = 0.15\n', ["env.w_wp"]),
    ('[env]\nmanoeuvre = "climb"\nw_wp = 0.0\n', ["env.w_wp"]),  # explicit, even at default
    ('[env]\nmanoeuvre = "hover"\nx_lim = 30\n', ["env.x_lim"]),
    ('[env]\nmanoeuvres = ["hover", "climb"]\nwaypoints = []\n', ["env.waypoints"]),
    ('[env]\nmanoeuvre = "climb"\nmanoeuvres = ["hover"]\n', ["env.manoeuvre", "env.manoeuvres"]),
    ("[env]\nreduced_observation = true\n", ["env.manoeuvre"]),
    ("[env]\nmanoeuvres = []\n", ["env.manoeuvre"]),
    ("[train]\nseed = 1\n", ["env.manoeuvre"]),
    ('[env]\nmanoeuvre = "descent"\nwaypoints = [[1, 2, 3]]\n', ["env.waypoints"]),
    ('[env]\nmanoeuvre = "descent"\nwaypoints = [1, 2]\n', ["env.waypoints"]),
    ('[env]\nmanoeuvre = "descent"\nwaypoints = [[1, "2"]]\n', ["env.waypoints"]),
    ('[env]\nmanoeuvre = "descent"\nwaypoints = [[1, nan]]\n', ["env.waypoints"]),
    ('[env]\nmanoeuvre = "descent"\nwaypoints = [[1, true]]\n', ["env.waypoints"]),
    ('description = 3\n[env]\nmanoeuvre = "climb"\n', ["description"]),
]


@pytest.mark.parametrize(("text", "keys"), BAD)
def test_bad_config_names_file_and_key(tmp_path, text, keys):
    path = write(tmp_path, text, "bad_run.toml")
    with raises(str(path), *keys) as info:
        load_config(path)
    assert "\n" not in str(info.value)


def test_missing_file_and_bad_toml_name_the_file(tmp_path):
    with raises("absent.toml"):
        load_config(tmp_path / "absent.toml")
    with raises("broken.toml", "invalid TOML"):
        load_config(write(tmp_path, "[env\nmanoeuvre = ", "broken.toml"))
    path = tmp_path / "binary.toml"
    path.write_bytes(b"\xff\xfe\x00")
    with raises("binary.toml"):
        load_config(path)


def test_config_error_is_a_value_error():
    assert issubclass(ConfigError, ValueError)
    assert RunConfig.__dataclass_params__.frozen


# ---------------------------------------------------------------- waypoint files


GOOD_WAYPOINTS = ((10.0, -2.0), (30.0, 5.0))


@pytest.mark.parametrize(
    ("name", "text"),
    [
        ("w.csv", "x,z\n10,-2\n30,5\n"),
        ("w.csv", " X , Z \r\n10.0, -2.0\r\n\r\n30,5e0\r\n\r\n"),
        ("w.toml", "waypoints = [[10, -2], [30.0, 5.0]]\n"),
        ("w.json", json.dumps([[10, -2], [30, 5]])),
        ("W.JSON", json.dumps({"waypoints": [[10, -2.0], [30, 5]]})),
    ],
)
def test_load_waypoints_good(tmp_path, name, text):
    got = load_waypoints(write(tmp_path, text, name))
    assert got == GOOD_WAYPOINTS
    assert all(isinstance(v, float) for pair in got for v in pair)


@pytest.mark.parametrize(
    ("name", "text", "match"),
    [
        ("w.csv", "x,y\n1,2\n", "header x,z"),
        ("w.csv", "10,-2\n30,5\n", "header x,z"),
        ("w.csv", "", "header x,z"),
        ("w.csv", "x,z\n1,2\n3\n", "row 3"),
        ("w.csv", "x,z\n1,2\n\n3,four\n", "row 4"),
        ("w.csv", "x,z\n1,2,3\n", "row 2"),
        ("w.csv", "x,z\nnan,2\n", "row 2"),
        ("w.csv", "x,z\n", "no waypoints"),
        ("w.toml", "points = [[1, 2]]\n", "waypoints"),
        ("w.toml", "waypoints = [[1, 2]]\nextra = 1\n", "waypoints"),
        ("w.toml", "waypoints = [[1, 2, 3]]\n", "waypoints"),
        ("w.toml", "waypoints = [[1, 2]\n", "invalid TOML"),
        ("w.json", "[[1, 2], [3]]", "waypoints"),
        ("w.json", '{"points": [[1, 2]]}', "waypoints"),
        ("w.json", "[[1, NaN]]", "waypoints"),
        ("w.json", "[[1, true]]", "waypoints"),
        ("w.json", "[[1, 2]", "invalid JSON"),
        ("w.json", "[]", "no waypoints"),
        ("w.txt", "1,2\n", ".csv, .toml or .json"),
    ],
)
def test_load_waypoints_bad(tmp_path, name, text, match):
    path = write(tmp_path, text, name)
    with pytest.raises(ConfigError, match=re.escape(str(path)) + ".*" + re.escape(match)):
        load_waypoints(path)


def test_load_waypoints_missing_file(tmp_path):
    with raises("none.csv"):
        load_waypoints(tmp_path / "none.csv")


def test_presets_directory_holds_exactly_the_presets():
    folder = Path(config.__file__).parents[1] / "presets"
    assert sorted(p.stem for p in folder.glob("*.toml")) == list(PRESETS)


@pytest.mark.parametrize("name", ["A", "C", "E"])
def test_wind_presets_are_their_published_run_plus_randomisation(name):
    base, windy = load_preset(name), load_preset(f"{name}-wind")
    kwargs = windy.env_kwargs()
    ranges = kwargs.pop("wind_randomisation")
    assert set(ranges) == {"steady", "gust", "turbulence"}
    assert kwargs == {**base.env_kwargs(), "airspeed_noise": 1.0, "alpha_noise": 0.2}
    assert (windy.policy, windy.ppo, windy.train) == (base.policy, base.ppo, base.train)


def test_bad_wind_in_a_config_names_the_key(tmp_path):
    path = write(tmp_path, '[env]\nmanoeuvre = "climb"\n[env.wind.steady]\nnorth = 40\n')
    with raises("env.wind.steady.north: must be a finite number within -10..10"):
        load_config(path)
    path = write(tmp_path, '[env]\nmanoeuvre = "climb"\n[env.wind_randomisation.turbulence]\n'
                           'severity = ["gale"]\n')
    with raises("env.wind_randomisation.turbulence.severity"):
        load_config(path)


@pytest.mark.parametrize("dotted", ["airframe_randomisation.mass", "wind.steady.north"])
def test_a_dotted_key_into_an_env_table_says_to_set_the_table_whole(dotted):
    # --set env.airframe_randomisation.mass=[0.9,1.1] names the table and how to set it.
    with pytest.raises(config.ConfigError, match=rf"env\.{dotted.split('.')[0]} is set whole, "
                       r"as a TOML inline table"):
        config.load_preset("E").with_overrides({f"env.{dotted}": [0.9, 1.1]})


def test_description_names_learner_changes_of_train_but_not_run_length():
    base = load_preset("E")
    cfg = base.with_overrides({"train.n_envs": 8, "ppo.n_steps": 256,
                               "train.lr_schedule": "linear", "train.seed": 3,
                               "train.timesteps": 4096})
    cfg = cfg.with_overrides({"description": describe_changes(base, cfg)})
    assert "train.n_envs = 8" in cfg.description
    assert "train.lr_schedule = \"linear\"" in cfg.description
    assert "ppo.n_steps = 256" in cfg.description
    assert "seed" not in cfg.description and "timesteps" not in cfg.description
    assert describe_changes(base, base.with_overrides({"train.seed": 3})) == base.description


def test_description_names_an_option_set_back_to_its_default():
    base = load_preset("spin").with_overrides({"env.spin_lead": 6.0})
    cfg = base.with_overrides({"env.spin_lead": 0.0})
    assert "env.spin_lead = 0.0" in describe_changes(base, cfg)
    hover = load_preset("E").with_overrides({"env.manoeuvre": "hover"})
    assert "x_lim" not in describe_changes(load_preset("E"), hover)  # dropped, not changed
