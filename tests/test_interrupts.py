"""Issue 23, item 5 (files): an interrupted or terminated command leaves nothing behind -- no file in
its output directory, no child process -- and says so in one line with exit 130 (SIGINT) or 143
(SIGTERM); a write that fails part way leaves the output directory as it was."""

from __future__ import annotations

import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from conftest import EXAMPLES

pytestmark = pytest.mark.slow


def _session_processes(sid: int) -> list[int]:
    """The processes still alive in session ``sid`` (every child the command made is in it)."""
    alive = []
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            fields = (entry / "stat").read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        # after the command name: state, ppid, pgrp, session
        if int(fields[3]) == sid and fields[0] != "Z":
            alive.append(int(entry.name))
    return alive


def _interrupt(tmp_path, sig, after_s, argv):
    out = tmp_path / "out"
    # an empty cache of its own: the command proves, compiles and measures everything (about half a
    # minute), so the signal lands mid-run -- on the run's shared cache it could finish within 7 s
    env = {**os.environ, "DESIGNER_CACHE_DIR": str(tmp_path / "cache")}
    proc = subprocess.Popen([sys.executable, "-m", "designer", *argv, "--out", str(out)], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, start_new_session=True, text=True, env=env)  # fmt: skip
    time.sleep(after_s)
    os.kill(proc.pid, sig)
    t0 = time.monotonic()
    stdout, stderr = proc.communicate(timeout=120)  # EOF on both pipes: no child holds them
    waited = time.monotonic() - t0
    deadline = time.monotonic() + 10
    while _session_processes(proc.pid) and time.monotonic() < deadline:
        time.sleep(0.1)
    return proc.returncode, stderr, waited, out, _session_processes(proc.pid)


@pytest.mark.parametrize("sig, code, word", [(signal.SIGINT, 130, "interrupted"), (signal.SIGTERM, 143, "terminated")])
@pytest.mark.parametrize("after_s", [3.0, 7.0])
def test_simulate_interrupted_leaves_nothing(tmp_path, sig, code, word, after_s):
    rc, stderr, waited, out, alive = _interrupt(tmp_path, sig, after_s,
                                                ["simulate", str(EXAMPLES / "paper_sim.toml"), "--compare", "all"])
    if rc == 0:  # finished before the signal: the machine was fast; nothing to judge
        pytest.skip(f"simulate finished within {after_s} s")
    assert rc == code, stderr
    assert stderr.strip().splitlines()[-1] == f"designer: {word}"
    assert waited < 30
    assert not alive, f"processes left behind: {alive}"
    files = [p for p in out.rglob("*")] if out.exists() else []
    assert files == [], files
    stages = [p for p in tmp_path.iterdir() if p.name.startswith(".designer-stage")]
    assert stages == []


@pytest.mark.skipif(os.geteuid() != 0 or shutil.which("mount") is None, reason="mounting a small tmpfs needs root")
def test_simulate_into_a_full_filesystem_leaves_nothing(tmp_path):
    mnt = tmp_path / "small"
    mnt.mkdir()
    res = subprocess.run(["mount", "-t", "tmpfs", "-o", "size=256k", "tmpfs", str(mnt)], capture_output=True, text=True,
                         check=False)  # fmt: skip
    if res.returncode != 0:
        if os.environ.get("CI"):
            pytest.fail(f"cannot mount a tmpfs: {res.stderr}")
        pytest.skip(f"cannot mount a tmpfs here: {res.stderr.strip()}")
    try:
        out = mnt / "sim"
        run = subprocess.run([sys.executable, "-m", "designer", "simulate", str(EXAMPLES / "paper_sim.toml"), "--out",
                              str(out)], capture_output=True, text=True, timeout=600, check=False)  # fmt: skip
        assert run.returncode == 1, run.stderr
        said = [line for line in run.stderr.splitlines() if line.startswith("designer:")]  # besides progress
        assert len(said) == 1 and said[0].startswith("designer: error:"), run.stderr
        assert not out.exists() or not any(out.rglob("*"))
        assert [p.name for p in mnt.iterdir() if p.name != "sim"] == []
    finally:
        subprocess.run(["umount", str(mnt)], check=False)


@pytest.mark.skipif(os.geteuid() != 0 or shutil.which("mount") is None, reason="mounting a small tmpfs needs root")
def test_generate_with_fmus_into_a_nearly_full_filesystem_leaves_nothing(tmp_path):
    """The controller's files fit (about 45 kB), its two FMUs do not: before the one generate
    sequence the C files stayed behind; now the FMUs are part of the one staged write."""
    spec = tmp_path / "fmu.toml"
    text = (EXAMPLES / "paper_sim.toml").read_text()
    spec.write_text(text.replace('name = "paper_sim"', 'name = "fmu_t"') + "\n[export]\nfmu = [2, 3]\n")
    mnt = tmp_path / "small"
    mnt.mkdir()
    res = subprocess.run(["mount", "-t", "tmpfs", "-o", "size=64k", "tmpfs", str(mnt)], capture_output=True, text=True,
                         check=False)  # fmt: skip
    if res.returncode != 0:
        if os.environ.get("CI"):
            pytest.fail(f"cannot mount a tmpfs: {res.stderr}")
        pytest.skip(f"cannot mount a tmpfs here: {res.stderr.strip()}")
    try:
        out = mnt / "gen"
        run = subprocess.run([sys.executable, "-m", "designer", "generate", str(spec), "--out", str(out)],
                             capture_output=True, text=True, timeout=600, check=False)  # fmt: skip
        assert run.returncode == 1, run.stderr
        assert run.stderr.strip().splitlines()[-1].startswith("designer: error:"), run.stderr
        assert list(mnt.rglob("*")) == []
    finally:
        subprocess.run(["umount", str(mnt)], check=False)


LOST_SIGNAL = r"""
import gc, os, signal, sys, time
from designer import cli

signal.signal(signal.SIGTERM, cli._on_stop_signal(cli.Terminated))
signal.signal(signal.SIGALRM, cli._retry_stop)


class Finalized:
    def __del__(self):  # the handler runs in here: its exception is "ignored" and lost
        os.kill(os.getpid(), signal.SIGTERM)
        for _ in range(1000):
            pass


t0 = time.monotonic()
try:
    Finalized()
    gc.collect()
    while time.monotonic() - t0 < 5.0:  # Python work the retry lands in
        sum(range(1000))
except cli.Terminated:
    cli._caught_stop()  # as main does: no more retries (an armed one would end the exit with SIGALRM)
    print(f"terminated after {time.monotonic() - t0:.3f} s")
    sys.exit(0)
print("the signal was lost")
sys.exit(1)
"""


@pytest.mark.parametrize("run", range(3))
def test_a_stop_signal_lost_in_a_finalizer_is_raised_again(run):
    """A SIGTERM whose handler ran inside a ``__del__`` (or a weakref callback: importlib's module
    locks, where ``designer simulate`` lost one in a few signals sent in its first second) is not
    lost: the retry raises it again within a quarter of a second."""
    res = subprocess.run([sys.executable, "-c", LOST_SIGNAL], capture_output=True, text=True, timeout=60)
    assert res.returncode == 0, res.stdout + res.stderr
    assert "Exception ignored" in res.stderr  # the first raise was indeed swallowed
    assert float(res.stdout.split()[2]) < 1.0, res.stdout
