"""The sweep's progress bar is drawn on a terminal only (issue 23: tqdm flooded CI logs)."""

from __future__ import annotations

import fcntl
import os
import pty
import struct
import subprocess
import sys
import termios

import pytest
from _fixtures import ONE_DESIGN_STUDY  # tests/_fixtures.py

from grasp.design.sweep import show_progress

BAR = "design × task"


def _design(tmp_path, stderr) -> subprocess.CompletedProcess:
    study = tmp_path / "tiny.toml"
    study.write_text(ONE_DESIGN_STUDY)
    argv = [sys.executable, "-m", "grasp", "design", str(study), "--no-plots"]
    argv += ["--out", str(tmp_path / "out")]
    env = {**os.environ, "MPLBACKEND": "Agg"}
    return subprocess.run(argv, stdout=subprocess.PIPE, stderr=stderr, env=env, timeout=600)


@pytest.mark.slow  # a grasp design process: 8-10 s on a busy machine
def test_no_bar_when_stderr_is_a_pipe(tmp_path):
    run = _design(tmp_path, subprocess.PIPE)
    assert run.returncode == 0, run.stderr
    err = run.stderr.decode()
    assert BAR not in err and "\r" not in err, err
    assert "study 'tiny'" in run.stdout.decode()  # the table is still printed


@pytest.mark.slow
def test_a_bar_on_a_terminal(tmp_path):
    leader, follower = pty.openpty()
    # a terminal of 24 x 100 characters (a new pty is 0 wide: tqdm would draw nothing)
    fcntl.ioctl(follower, termios.TIOCSWINSZ, struct.pack("HHHH", 24, 100, 0, 0))
    try:
        run = _design(tmp_path, follower)
        os.close(follower)
        follower = -1
        chunks = []
        while True:
            try:
                data = os.read(leader, 65536)
            except OSError:  # the terminal's other end is closed: all read
                break
            if not data:
                break
            chunks.append(data)
    finally:
        if follower != -1:
            os.close(follower)
        os.close(leader)
    assert run.returncode == 0
    assert BAR in b"".join(chunks).decode(errors="replace")


def test_show_progress_asks_the_stream(monkeypatch):
    class Stream:
        def __init__(self, tty):
            self.tty = tty

        def isatty(self):
            return self.tty

    monkeypatch.setattr(sys, "stderr", Stream(True))
    assert show_progress(True) and not show_progress(False)
    monkeypatch.setattr(sys, "stderr", Stream(False))
    assert not show_progress(True)
