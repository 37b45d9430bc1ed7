"""Presets that show only what differs: `base = "C"` and the keys that change. Every preset
resolves to the config it resolved to when each file still repeated its base (the config.toml
written into a run folder stays complete), so every preset trains as before."""

from __future__ import annotations

import json
import tomllib
from pathlib import Path

import pytest

from jsbsim_mxs.cli import main
from jsbsim_mxs.training.config import (
    PRESETS,
    ConfigError,
    load_config,
    load_preset,
    load_preset_env,
    preset_path,
)

GOLDEN = Path(__file__).resolve().parent / "data" / "presets_resolved.json"


@pytest.mark.parametrize("name", PRESETS)
def test_every_preset_resolves_as_before(name: str) -> None:
    # The golden file holds each preset's resolved config.toml from before the presets named
    # their bases; a change here changes what the preset trains.
    golden = json.loads(GOLDEN.read_text(encoding="utf-8"))
    assert sorted(golden) == sorted(PRESETS)
    cfg = load_preset(name)
    assert cfg.to_toml() == golden[name]
    assert load_preset_env(name).env_kwargs() == cfg.env_kwargs()


@pytest.mark.parametrize("name", PRESETS)
def test_the_run_folder_copy_reads_back_the_same(name: str, tmp_path: Path) -> None:
    cfg = load_preset(name)
    path = tmp_path / "config.toml"
    path.write_text(cfg.to_toml(), encoding="utf-8")
    assert "base" not in tomllib.loads(path.read_text()) and load_config(path) == cfg


def test_recipes_and_wind_presets_hold_only_what_differs() -> None:
    for name in PRESETS:
        raw = tomllib.loads(preset_path(name).read_text(encoding="utf-8"))
        if name.endswith(("-recipe", "-wind")):
            assert raw["base"] == name.split("-")[0], name
            assert "ppo" not in raw or len(raw["ppo"]) <= 2, name  # not the ten published keys
        base = raw.get("base")
        if base:  # nothing the file sets is what its base has already
            resolved = load_preset(base)
            for table, keys in raw.items():
                if isinstance(keys, dict):
                    same = [k for k, v in keys.items() if getattr(resolved, table).get(k) == v]
                    assert not same, (name, table, same)


def test_a_config_of_ones_own_may_name_a_preset_or_a_file_as_base(tmp_path: Path) -> None:
    mine = tmp_path / "mine.toml"
    mine.write_text('base = "e"\n[ppo]\nlearning_rate = 1e-4\n[train]\ntimesteps = 4096\n')
    cfg = load_config(mine)
    assert cfg.ppo["learning_rate"] == 1e-4 and cfg.train["timesteps"] == 4096
    assert cfg.env == load_preset("E").env and cfg.description == load_preset("E").description
    child = tmp_path / "sub" / "child.toml"
    child.parent.mkdir()
    child.write_text('base = "../mine.toml"\ndescription = "mine, deeper"\n[env]\nx_lim = 40.0\n')
    deeper = load_config(child)
    assert deeper.env["x_lim"] == 40.0 and deeper.ppo["learning_rate"] == 1e-4
    assert deeper.description == "mine, deeper"


@pytest.mark.parametrize(("text", "needle"), [
    ('base = "Q"\n', "base 'Q': unknown preset 'Q'"),
    ("base = 3\n", "base must be a preset name or a .toml file, got 3"),
    ('base = "loop.toml"\n', "leads back to itself"),
    ('base = "nothere.toml"\n', "nothere.toml"),
    ('base = "E"\n[ppo]\nlerning_rate = 1e-4\n', "lerning_rate"),
])
def test_a_bad_base_is_one_line_naming_the_file(text: str, needle: str, tmp_path: Path,
                                                capsys: pytest.CaptureFixture) -> None:
    path = tmp_path / "loop.toml"
    path.write_text(text)
    with pytest.raises(ConfigError, match=r"loop\.toml"):
        load_config(path)
    assert main(["train", "--config", str(path), "--out", str(tmp_path / "run")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and needle in err and "Traceback" not in err, err
    assert not (tmp_path / "run").exists()
