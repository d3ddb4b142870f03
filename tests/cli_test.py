"""bench.cli: what every entry point shares (closed pipes, Ctrl-C)."""

from __future__ import annotations

import subprocess
import sys

import pytest

from bench.cli import run_main


def test_closed_pipe_is_no_traceback():
    # `python -m bench.design --ctrl all | head -0`: the reader is gone before the
    # first line is written (closed right after the start, long before the import ends)
    p = subprocess.Popen(
        [sys.executable, "-m", "bench.design", "--ctrl", "all"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
    )
    p.stdout.close()
    err = p.stderr.read().decode()
    p.wait(timeout=120)
    assert "Traceback" not in err, err
    assert p.returncode == 1


def test_interrupt_exits_130(capsys):
    def main() -> int:
        raise KeyboardInterrupt

    with pytest.raises(SystemExit) as e:
        run_main(main)
    assert e.value.code == 130
    assert capsys.readouterr().err.strip() == "interrupted"


def test_status_is_passed_through():
    with pytest.raises(SystemExit) as e:
        run_main(lambda: 2)
    assert e.value.code == 2
