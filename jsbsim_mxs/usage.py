"""`UsageError`: a bad command-line value, shared by every command module without a cycle; and
`run_tool`, how the scripts of tools/ end on Ctrl-C (as the CLI does)."""

from __future__ import annotations

import sys
from collections.abc import Callable


class UsageError(Exception):
    """A bad option value: reported in one line with exit code 2."""


def run_tool(main: Callable[[], int | None]) -> int:
    """A tools/ script's exit code: its main's, or 130 with one line on Ctrl-C (no traceback)."""
    try:
        return int(main() or 0)
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130
