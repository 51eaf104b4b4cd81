"""riser_gym.pool: a Ctrl-C at any moment of a pool's wait stops it and the interpreter exits; a
job's error reaches the caller; the SIGINT helpers pass a recorded Ctrl-C on."""

import json
import os
import signal
import subprocess
import sys
import textwrap
import time

import pytest

from riser_gym.pool import imap_unordered, sigint_deferred, sigint_recorded

# Thousands of 2 ms jobs on 2 workers, so the parent spends its time in the pool's wait; SIGINT
# at a drawn moment. Before the handler only recorded the signal, a KeyboardInterrupt raised in
# concurrent.futures' wait left a future's lock held and the exit hung in about 1 run of 3.
INTERRUPTED = textwrap.dedent(
    """
    import os, random, signal, sys, threading, time
    from riser_gym.pool import imap_unordered
    random.seed(int(sys.argv[1]))
    got = []
    try:
        for i, r in imap_unordered(time.sleep, [0.002] * 20000, 2):
            got.append(i)
            if len(got) == 1:
                delay = random.uniform(0.05, 0.5)
                threading.Timer(delay, os.kill, (os.getpid(), signal.SIGINT)).start()
    except KeyboardInterrupt:
        print("interrupted after", len(got), flush=True)
    """
)


@pytest.mark.parametrize("draw", range(12))
def test_sigint_during_the_wait_stops_the_pool_and_the_process_exits(draw):
    try:
        r = subprocess.run(
            [sys.executable, "-c", INTERRUPTED, str(draw)], capture_output=True, text=True, timeout=60
        )
    except subprocess.TimeoutExpired:
        pytest.fail("the process did not exit within 60 s of its Ctrl-C")
    assert r.returncode == 0, r.stderr
    assert r.stdout.startswith("interrupted after "), r.stdout + r.stderr
    assert 1 <= int(r.stdout.split()[-1]) < 20000
    assert "Traceback" not in r.stderr


def test_results_are_indexed_and_a_job_error_reaches_the_caller():
    assert sorted(imap_unordered(abs, [-3, 1, -2], 2)) == [(0, 3), (1, 1), (2, 2)]
    with pytest.raises(TypeError):
        list(imap_unordered(abs, [1, "x", 2], 2))


def test_a_stopped_pool_has_closed_its_wake_up_pipe():
    # concurrent.futures' exit hook writes to every pool's wake-up pipe that is not yet closed;
    # a manager thread closing its pipe at that moment gave "OSError: [Errno 9] Bad file
    # descriptor" on stderr after a Ctrl-C. A pool stopped early must have closed it already.
    from concurrent.futures import process

    for _ in range(5):
        before = set(process._threads_wakeups.values())
        it = imap_unordered(time.sleep, [0.01] + [0.3] * 7, 2)
        next(it)
        this_pool = [w for w in process._threads_wakeups.values() if w not in before]
        assert len(this_pool) == 1 and not this_pool[0]._closed
        it.close()
        assert this_pool[0]._closed


def test_a_recorded_sigint_is_passed_on_at_the_end_of_a_deferred_block():
    seen = []
    with pytest.raises(KeyboardInterrupt):
        with sigint_deferred():
            signal.raise_signal(signal.SIGINT)
            seen.append("block ran to its end")
    assert seen == ["block ran to its end"]
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler


def test_nothing_is_recorded_where_sigint_is_ignored():
    prev = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        with sigint_recorded() as got:
            signal.raise_signal(signal.SIGINT)
        assert not got
        got.deliver()  # nothing to pass on
    finally:
        signal.signal(signal.SIGINT, prev)


def test_ctrl_c_stops_riser_gym_tune_and_nothing_is_written(tmp_path):
    """The terminal's Ctrl-C (SIGINT to the process group) while the tuning episodes run."""
    out = tmp_path / "tune.json"
    p = subprocess.Popen(
        [sys.executable, "-m", "agents.cli", "tune", "--quick", "--out", str(out)],
        cwd=tmp_path,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,
    )
    log = tmp_path / "tune.json.episodes.jsonl"
    try:
        t0 = time.time()  # Ctrl-C once the first episode is logged (the quick run lasts seconds)
        while not (log.is_file() and log.read_bytes()) and p.poll() is None and time.time() - t0 < 60:
            time.sleep(0.02)
        assert p.poll() is None, "riser-gym tune ended before its Ctrl-C"
        os.killpg(p.pid, signal.SIGINT)
        _, err = p.communicate(timeout=30)
    except subprocess.TimeoutExpired:
        pytest.fail("riser-gym tune did not exit within 30 s of its Ctrl-C")
    finally:
        try:
            os.killpg(p.pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
    assert p.returncode == 130, err
    assert err.strip() == (
        f"riser-gym: tune interrupted; {out} not written; the finished episodes are in {log}; "
        f"continue with: riser-gym tune --resume --out {out} --quick"
    ), err
    assert not out.exists()
    assert all("job" in json.loads(line) for line in log.read_text().splitlines())  # each line whole
