"""Entry point of a sweep trial's trainer: `python -m jsbsim_mxs.tune.sweep_child ARGS` runs
`jsbsim-mxs ARGS` after making Ctrl-C reach it.

A Ray worker blocks SIGINT in its threads, and the mask survives fork and exec, so the trainer
would never see its KeyboardInterrupt; it is unblocked here, and the parent-death signal is set
to SIGINT so the trainer checkpoints if its worker dies. Both are done after exec, not in a
``preexec_fn``, which can deadlock in a process with threads such as a Ray worker.
"""

from __future__ import annotations

import contextlib
import ctypes
import os
import signal
import sys


def main() -> int:
    parent = os.getppid()
    signal.pthread_sigmask(signal.SIG_UNBLOCK, [signal.SIGINT])
    signal.signal(signal.SIGINT, signal.default_int_handler)
    with contextlib.suppress(OSError, AttributeError):
        ctypes.CDLL(None, use_errno=True).prctl(1, signal.SIGINT)  # PR_SET_PDEATHSIG
    if os.getppid() != parent:  # the worker died before the signal was armed
        return 130
    # Ray runs its workers at niceness 15; the training is the sweep's work, so it runs at the
    # priority of the command that started the sweep (where allowed).
    with contextlib.suppress(OSError, ValueError, KeyError):
        os.setpriority(os.PRIO_PROCESS, 0, int(os.environ["JSBSIM_MXS_SWEEP_NICE"]))
    from jsbsim_mxs.cli import main as cli

    return cli(sys.argv[1:])


if __name__ == "__main__":
    sys.exit(main())
