"""Simulations stay in bounds: chunks made as they are needed, a bounded number in flight, ctrl-C stops every worker."""

from __future__ import annotations

import contextlib
import multiprocessing
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from dialog.domain import load_domain
from dialog.sim import runner
from dialog.sim.runner import IN_FLIGHT, MAX_TRIALS, RunSpec, TrialTable, chunks, run_trials

ROOT = Path(__file__).resolve().parent.parent


def test_chunks_are_made_as_they_are_taken():
    parts = chunks(MAX_TRIALS, 2)
    assert next(parts) == (0, 250) and next(parts) == (250, 500)  # 250 a chunk: 10**7 / (2 workers * 8) is more
    assert list(chunks(5, 2)) == [(0, 1), (1, 2), (2, 3), (3, 4), (4, 5)]  # ceil(5 / 16) = 1 trial a chunk
    covered = list(chunks(1000, 3))  # ceil(1000 / 24) = 42 a chunk
    assert covered[0] == (0, 42) and covered[-1] == (966, 1000) and len(covered) == 24


def test_a_trial_row_takes_the_bytes_stated():
    table = TrialTable(1000)
    arrays = (table.desired, table.picked, table.time_s, table.questions)
    assert sum(a.nbytes for a in arrays) == 1000 * runner.BYTES_PER_TRIAL == 20_000  # int32 ×3 + float64


def test_no_more_than_two_chunks_a_worker_are_in_flight(monkeypatch):
    taken, done, most = [0], [0], [0]

    def counted(trials, workers):
        for part in chunks(trials, workers):
            taken[0] += 1
            most[0] = max(most[0], taken[0] - done[0])
            yield part

    def progress(k):
        done[0] += 1

    monkeypatch.setattr(runner, "chunks", counted)
    spec = RunSpec(load_domain("fetch"), "unambiguous", seed=5)
    result = run_trials(spec, 64, workers=2, progress=progress)  # ceil(64 / 16) = 4 a chunk: 16 chunks
    assert taken[0] == done[0] == 16
    assert most[0] == IN_FLIGHT * 2  # a new chunk is taken only as one comes back
    alone = run_trials(spec, 64, workers=1)
    np.testing.assert_array_equal(result.time_s, alone.time_s)


def test_an_error_in_a_worker_is_raised_here_and_every_worker_stopped(monkeypatch):
    def broken(self, indices):
        raise ValueError(f"trials {indices.start} to {indices.stop} broke")

    monkeypatch.setattr(runner.Worker, "run", broken)  # the forked workers inherit it
    spec = RunSpec(load_domain("fetch"), "unambiguous", seed=5)
    with pytest.raises(ValueError, match="broke"):
        run_trials(spec, 64, workers=2)
    assert multiprocessing.active_children() == []


def test_an_error_while_collecting_stops_every_worker():
    spec = RunSpec(load_domain("fetch"), "unambiguous", seed=5)
    with pytest.raises(ZeroDivisionError):
        run_trials(spec, 64, workers=2, progress=lambda k: 1 / 0)
    assert multiprocessing.active_children() == []


def group_alive(pgid: int) -> list[str]:
    """The live (not zombie) processes of a process group."""
    listing = subprocess.run(["ps", "-o", "pid=,stat=", "-g", str(pgid)], capture_output=True, text=True).stdout
    return [line for line in listing.splitlines() if "Z" not in line.split()[1]]


@pytest.mark.skipif(not hasattr(os, "killpg"), reason="process groups are POSIX")
def test_ctrl_c_stops_every_worker_within_a_second():
    """ctrl-C in a terminal sends SIGINT to the whole foreground process group: the command and its workers."""
    command = [sys.executable, str(ROOT / "cli.py"), "simulate", "fetch", "--trials", str(MAX_TRIALS), "--workers", "2"]
    process = subprocess.Popen(command, start_new_session=True, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    try:
        deadline = time.monotonic() + 30
        while len(group_alive(process.pid)) < 3 and time.monotonic() < deadline:
            time.sleep(0.05)
        assert len(group_alive(process.pid)) == 3, "the command and its two workers did not start"
        time.sleep(1.0)  # well into the run
        status = Path(f"/proc/{process.pid}/status")
        if status.exists():  # ten million trials set up: no list of indices, only the table (not yet touched)
            rss_kb = int(next(line for line in status.read_text().splitlines() if line.startswith("VmRSS")).split()[1])
            assert rss_kb < 400_000
        os.killpg(process.pid, signal.SIGINT)
        interrupted = time.monotonic()
        while group_alive(process.pid) and time.monotonic() - interrupted < 5:
            time.sleep(0.02)
        stopped_after = time.monotonic() - interrupted
        _, err = process.communicate(timeout=5)
        assert stopped_after < 1.0 and process.returncode == 130
        assert b"Traceback" not in err
    finally:  # a failed check must not leave ten million trials running
        if group_alive(process.pid):
            with contextlib.suppress(ProcessLookupError):
                os.killpg(process.pid, signal.SIGKILL)
        process.wait(timeout=5)
