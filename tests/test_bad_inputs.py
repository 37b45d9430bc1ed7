"""Bad inputs found by trying the package as a new user would: each is a one-line error, exit
code 2, no traceback, and nothing on disk lost or half-written."""

from __future__ import annotations

import contextlib
import os
import signal
from collections.abc import Iterator
from pathlib import Path

import pytest

from jsbsim_mxs.cli import main
from jsbsim_mxs.files import InputError, input_lines, read_input, read_input_text


@contextlib.contextmanager
def deadline(seconds: float) -> Iterator[None]:
    """Fail instead of hanging: SIGALRM interrupts even a blocking open() of a FIFO."""

    def hang(*_: object) -> None:
        raise TimeoutError(f"still running after {seconds} s (a hang)")

    old = signal.signal(signal.SIGALRM, hang)
    signal.setitimer(signal.ITIMER_REAL, seconds)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, old)


def one_line_error(capsys: pytest.CaptureFixture, argv: list[str], seconds: float = 30) -> str:
    with deadline(seconds):
        code = main(argv)
    err = capsys.readouterr().err
    lines = [line for line in err.splitlines() if line.strip()]
    assert code == 2, (argv, code, err)
    assert "Traceback" not in err
    assert len(lines) == 1 and lines[0].startswith("jsbsim-mxs "), err
    return lines[0]


@pytest.fixture
def fifo(tmp_path: Path) -> Path:
    path = tmp_path / "pipe.csv"
    os.mkfifo(path)
    return path


# --- the shared input opener -------------------------------------------------------------------
def test_input_opener_refuses_what_is_not_a_regular_file(tmp_path: Path, fifo: Path) -> None:
    with deadline(5):
        for path, why in ((fifo, "not a regular file"), (tmp_path, "is a folder"),
                          (tmp_path / "nope", "No such file"), (Path("/dev/zero"),
                                                                 "not a regular file")):
            with pytest.raises(InputError, match=why):
                read_input(path)
    with pytest.raises(InputError, match="empty file name"):
        read_input("")


def test_input_text_names_the_line_of_a_bad_byte(tmp_path: Path) -> None:
    path = tmp_path / "latin1.csv"
    path.write_bytes(b"\xef\xbb\xbfa,b\n1,2\nK\xf6ln,3\n")  # a BOM, then Latin-1 on line 3
    with pytest.raises(InputError, match=r"line 3: not UTF-8 .*0xf6"):
        read_input_text(path)
    with pytest.raises(InputError, match=r"line 3: not UTF-8"):
        list(input_lines(path))
    path.write_bytes("\ufeffa,b\n1,2\n".encode())
    assert read_input_text(path) == "a,b\n1,2\n"
    assert list(input_lines(path)) == ["a,b\n", "1,2\n"]


@pytest.mark.parametrize("argv", [
    ["generate", "--check", "--fits", "{fifo}"],
    ["trim", "--fits", "{fifo}"],
    ["replay", "{fifo}", "--out", "{tmp}/out.csv"],
    ["fit-lateral", "--data", "{fifo}"],
    ["fit-lateral", "--fits", "{fifo}"],
    ["train", "--config", "{fifo}"],
    ["train", "--waypoints", "{fifo}"],
    ["robustness", "{tmp}/no-run", "--levels", "{fifo}"],
    ["sweep", "{fifo}"],
    ["manoeuvres", "{fifo}:Perch"],
], ids=lambda a: " ".join(a[:2]))
def test_a_fifo_as_input_is_refused_not_waited_on(argv: list[str], fifo: Path, tmp_path: Path,
                                                  capsys: pytest.CaptureFixture) -> None:
    if argv[0] == "manoeuvres":
        fifo = fifo.rename(fifo.with_suffix(".py"))
    line = one_line_error(capsys, [a.format(fifo=fifo, tmp=tmp_path) for a in argv], 20)
    assert "not a regular file" in line and fifo.name in line
