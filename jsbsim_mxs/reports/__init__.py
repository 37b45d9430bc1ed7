"""Stage 10, reports: the result tables of docs/RESULTS.md and the reproductions, behind
`jsbsim-mxs results`.

The last stage before the command line: each module reads run and sweep folders (and flies
their policies where a table needs it) and writes markdown tables and figures. Where a table
needs a CLI command run (`evaluate`, `link`, `robustness`), the command line passes its own
`main` in, so nothing here imports `jsbsim_mxs.cli`.
"""

from __future__ import annotations

import argparse
from collections.abc import Callable
from typing import Any

from ..evaluation import timing
from . import (
    eval_history,
    perch_results,
    recipe_table,
    reproduce,
    results,
    robustness_table,
    scan_checkpoints,
    seed_table,
)

# Subcommand -> (module, one-line help).
REPORTS: dict[str, tuple[Any, str]] = {
    "reproduce": (reproduce, "train runs A-G with several seeds, N at a time"),
    "paper": (results, "collect the reproduction runs into docs/RESULTS.md and figures"),
    "recipe-table": (recipe_table, "a recipe against the published settings: table, curves"),
    "seed-table": (seed_table, "one table of a run's seeds: training and evaluation"),
    "robustness-table": (robustness_table, "compare groups of runs over the ladder"),
    "perch": (perch_results, "collect the perched-landing runs into docs/RESULTS.md"),
    "eval-history": (eval_history, "count the successful evaluations during training"),
    "scan-checkpoints": (scan_checkpoints, "fly every checkpoint of a run, one line each"),
    "time-to-success": (timing, "wall and CPU time to the first successful evaluation"),
}
# The reports that run CLI commands themselves and so take the CLI's main.
_USE_CLI = {"paper", "seed-table", "robustness-table"}


def run_report(name: str, argv: list[str], cli: Callable[[list[str]], int]) -> int:
    """Run report `name` with its own arguments `argv`; its exit code."""
    main = REPORTS[name][0].main
    prog = f"jsbsim-mxs results {name}"
    code = main(argv, prog=prog, cli=cli) if name in _USE_CLI else main(argv, prog=prog)
    return int(code or 0)


def add_results_command(sub: Any, cli: Callable[[list[str]], int]) -> None:
    """`jsbsim-mxs results REPORT [ARGS...]`; `cli` is the command line's own main."""
    listing = "\n".join(f"  {name:<18}{text}" for name, (_, text) in REPORTS.items())
    r = sub.add_parser(
        "results", help="result tables and reproductions (docs/RESULTS.md)",
        formatter_class=argparse.RawDescriptionHelpFormatter,
        description="Make the tables and figures of docs/RESULTS.md from run and sweep\n"
                    "folders, or train the runs they need. `jsbsim-mxs results REPORT --help`\n"
                    "shows a report's own options.",
        epilog=f"reports:\n{listing}")
    r.add_argument("report", choices=list(REPORTS), metavar="REPORT",
                   help="one of: " + ", ".join(REPORTS))
    r.add_argument("args", nargs=argparse.REMAINDER, help="the report's own arguments")
    r.set_defaults(func=lambda args: run_report(args.report, args.args, cli))
