"""The console kit shared by swa, traffic and learn (swa/console.py, swa/cli_arguments.py): argument
types that refuse quickly what cannot be meant, the atomic writer, the exit codes of what escapes a command."""

from __future__ import annotations

import argparse
import os
import stat
import time
from fractions import Fraction

import pytest

from swa import cli_arguments, console


@pytest.mark.parametrize("text", ["1e999999999", "-1e999999999", "1e-999999999", "9" * 200, "1/0", "wide", "", "inf"])
def test_exact_number_refuses_fast(text):
    start = time.process_time()
    with pytest.raises(argparse.ArgumentTypeError):
        cli_arguments.exact_number(text)
    assert time.process_time() - start < 0.5


@pytest.mark.parametrize(("text", "value"), [("1", Fraction(1)), ("3/2", Fraction(3, 2)), ("0.25", Fraction(1, 4)),
                                             ("1e-3", Fraction(1, 1000)), ("2E2", Fraction(200)), (" 5 ", Fraction(5))])
def test_exact_number_reads_exactly(text, value):
    assert cli_arguments.exact_number(text) == value


def test_margin_is_not_negative():
    assert cli_arguments.exact_margin("0") == 0
    with pytest.raises(argparse.ArgumentTypeError, match="cannot be negative"):
        cli_arguments.exact_margin("-1/2")


@pytest.mark.parametrize("kind", [cli_arguments.positive_seconds, cli_arguments.positive_number])
@pytest.mark.parametrize("text", ["inf", "-inf", "nan", "-5", "1e999999999", "x" * 500])
def test_limits_are_finite(kind, text):
    with pytest.raises(argparse.ArgumentTypeError):
        kind(text)


def test_whole_numbers():
    assert cli_arguments.positive_int("7") == 7 and cli_arguments.seed_number("0") == 0
    for bad in ("0", "-3", "1.5", "1e3", "9" * 500):
        with pytest.raises(argparse.ArgumentTypeError):
            cli_arguments.positive_int(bad)
    with pytest.raises(argparse.ArgumentTypeError):
        cli_arguments.seed_number(str(2**32))


def test_write_atomic_keeps_the_mode_of_the_file_it_replaces(tmp_path):
    target = tmp_path / "out.txt"
    console.write_text_atomic(target, "one")
    mask = os.umask(0)
    os.umask(mask)
    assert stat.S_IMODE(target.stat().st_mode) == 0o666 & ~mask
    target.chmod(0o600)
    console.write_text_atomic(target, "two")
    assert target.read_text() == "two" and stat.S_IMODE(target.stat().st_mode) == 0o600
    assert [p.name for p in tmp_path.iterdir()] == ["out.txt"]


def test_write_atomic_leaves_the_target_on_error(tmp_path):
    target = tmp_path / "out.bin"
    console.write_bytes_atomic(target, b"old")

    def broken(tmp):
        tmp.write_bytes(b"half")
        raise OSError("disk full")

    with pytest.raises(OSError):
        console.write_atomic(target, broken)
    assert target.read_bytes() == b"old" and [p.name for p in tmp_path.iterdir()] == ["out.bin"]
    with pytest.raises(FileNotFoundError):
        console.write_text_atomic(tmp_path / "no" / "dir.txt", "x")
    console.write_text_atomic(tmp_path / "made" / "dir.txt", "x", parents=True)
    assert (tmp_path / "made" / "dir.txt").read_text() == "x"


def test_run_main_exit_codes(capsys):
    def bug() -> int:
        raise ZeroDivisionError("one line\nand more")

    def interrupted() -> int:
        raise KeyboardInterrupt

    assert console.run_main("prog", bug) == console.EXIT_INTERNAL
    err = capsys.readouterr().err
    assert err.startswith("prog: internal error (a bug, not an answer about the input): ZeroDivisionError: one line\n")
    assert "Traceback" in err
    assert console.run_main("prog", bug, traceback_shown=False) == 70
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--debug" in err
    assert console.run_main("prog", interrupted) == console.EXIT_INTERRUPTED
    assert console.run_main("prog", lambda: 3) == 3
