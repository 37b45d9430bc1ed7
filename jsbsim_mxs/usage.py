"""`UsageError`: a bad command-line value, shared by every command module without a cycle."""

from __future__ import annotations


class UsageError(Exception):
    """A bad option value: reported in one line with exit code 2."""
