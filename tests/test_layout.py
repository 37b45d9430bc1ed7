"""The package follows the data flow: no stage imports a later one (read from the source)."""

from __future__ import annotations

import ast
from pathlib import Path

PACKAGE = Path(__file__).resolve().parent.parent / "jsbsim_mxs"
STAGES = ("aero", "flight", "envs", "training", "tune", "evaluation", "plots", "deploy")
# Modules every stage may use; the rest of the top level (cli, train_cli) comes last.
HELPERS = {"__version__", "manoeuvres", "policy", "files", "paths"}
# Left as they were when the package was grouped: figures drawn on demand, and the sweep
# trial's process running the CLI.
KNOWN = {
    ("envs.env", "plots.plots"),
    ("evaluation.evaluate", "plots.plots"),
    ("evaluation.evaluate", "plots.plots3d"),
    ("evaluation.robustness", "plots.robustness_plots"),
    ("tune.sweep_child", "cli"),
}


def _imports(path: Path, package: list[str]) -> set[str]:
    """Every jsbsim_mxs module `path` imports (module level or in a function), package-relative."""
    found = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom):
            if node.level:
                base = package[:len(package) - node.level + 1]
            elif (node.module or "").startswith("jsbsim_mxs"):
                base = []
            else:
                continue
            target = [*base, *(node.module or "").split(".")] if node.module else base
            target = [p for p in target if p]
            if target and target[0] == "jsbsim_mxs":
                target = target[1:]
            if node.module is None or (len(target) == 1 and target[0] in STAGES):
                found.update(".".join([*target, a.name]) for a in node.names)
            else:
                found.add(".".join(target))
        elif isinstance(node, ast.Import):
            found.update(a.name.removeprefix("jsbsim_mxs.") for a in node.names
                         if a.name.startswith("jsbsim_mxs."))
    return {f for f in found if f}


def test_no_stage_imports_a_later_one():
    bad = []
    for stage in STAGES:
        for path in sorted((PACKAGE / stage).glob("*.py")):
            here = f"{stage}.{path.stem}"
            for target in _imports(path, ["jsbsim_mxs", stage]):
                head = target.split(".")[0]
                if head in STAGES:
                    later = STAGES.index(head) > STAGES.index(stage)
                else:
                    later = head not in HELPERS
                if later and (here, target) not in KNOWN:
                    bad.append(f"{here} imports {target}")
    assert not bad, bad
    assert all((PACKAGE / s / "__init__.py").is_file() for s in STAGES)


def test_known_exceptions_still_exist():
    # An exception that is gone should leave KNOWN (and the stage docstrings) too.
    for here, target in KNOWN:
        stage, module = here.split(".")
        assert target in _imports(PACKAGE / stage / f"{module}.py", ["jsbsim_mxs", stage]), here


def test_importing_the_package_loads_no_torch() -> None:
    # Registering the presets (some with SB3 keywords beyond the schema) must stay light.
    import subprocess
    import sys

    code = ("import sys, jsbsim_mxs; "
            "print(sorted(m for m in ('torch', 'stable_baselines3') if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"
