"""An installed wheel works without the checkout: it carries the JSBSim root (aircraft/ and
scripts/ as data, no Python files in them), the presets and their derived files, the C template,
and every user command."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
SOURCES = ("pyproject.toml", "README.md", "jsbsim_mxs", "aircraft", "scripts")


@pytest.fixture(scope="module")
def wheel(tmp_path_factory: pytest.TempPathFactory) -> Path:
    # Built from a copy, so the checkout gets no build/ or egg-info folder.
    src = tmp_path_factory.mktemp("src")
    for name in SOURCES:
        if (ROOT / name).is_dir():
            shutil.copytree(ROOT / name, src / name,
                            ignore=shutil.ignore_patterns("__pycache__", "*.pyc"))
        else:
            shutil.copy2(ROOT / name, src / name)
    out = tmp_path_factory.mktemp("wheel")
    subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation",
                    "-q", "-w", str(out), str(src)], check=True, capture_output=True, timeout=600)
    (path,) = out.glob("jsbsim_mxs-*.whl")
    return path


def test_the_wheel_holds_the_data_and_no_python_in_the_jsbsim_root(wheel: Path) -> None:
    names = set(zipfile.ZipFile(wheel).namelist())
    for data in ("aircraft/mxs2/mxs2.xml", "aircraft/mxs2/mxs2_fits.toml",
                 "scripts/mxs2_level.xml", "presets/E.toml", "presets/env_ids.json",
                 "presets/rl_zoo3_ppo.yml", "deploy/templates/mxs_policy.c.in",
                 "deploy/templates/mxs_policy.h.in", "data/ladder.toml", "reports/__init__.py"):
        assert f"jsbsim_mxs/{data}" in names, data
    assert not [n for n in names if n.startswith(("jsbsim_mxs/aircraft/", "jsbsim_mxs/scripts/"))
                and n.endswith(".py")]
    assert not (ROOT / "aircraft" / "__init__.py").exists()
    assert not (ROOT / "scripts" / "__init__.py").exists()


def test_the_unpacked_wheel_flies_and_answers_every_command(wheel: Path, tmp_path: Path) -> None:
    site = tmp_path / "site"
    zipfile.ZipFile(wheel).extractall(site)
    code = """
import gymnasium as gym, jsbsim_mxs
from jsbsim_mxs.paths import jsbsim_root
from jsbsim_mxs.deploy.export import _template
root = jsbsim_root()
assert root == jsbsim_mxs.__path__[0] or str(root) == jsbsim_mxs.__path__[0], root
assert (root / "aircraft" / "mxs2" / "mxs2.xml").is_file() and (root / "scripts").is_dir()
env = gym.make("jsbsim_mxs/RunE-v0")
env.reset(seed=0)
_, reward, *_ = env.step([0.0, 1.0])
assert "mxs_controller_step" in _template("mxs_policy.c").template
print("ok", root)
"""
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    env["PYTHONPATH"] = str(site)
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          cwd=tmp_path, env=env, timeout=300)
    assert proc.returncode == 0 and proc.stdout.startswith("ok"), proc.stderr[-3000:]
    assert str(site) in proc.stdout  # the unpacked copy, not the checkout
    for argv in (["--help"], ["results", "--help"], ["results", "seed-table", "--help"]):
        proc = subprocess.run([sys.executable, "-m", "jsbsim_mxs.cli", *argv],
                              capture_output=True, text=True, cwd=tmp_path, env=env, timeout=300)
        assert proc.returncode == 0, (argv, proc.stderr[-2000:])
