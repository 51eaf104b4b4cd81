"""``riser-gym benchmark`` as a long job: Ctrl-C keeps the finished episodes and ``--resume``
completes them, workers die with the parent, output folders are refused, forced or protected
against symlinks. Baselines only (zero, ftc), short episodes, 2 workers, in subprocesses."""

import csv
import io
import json
import os
import shlex
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
CLI = [sys.executable, "-m", "agents.cli", "benchmark"]
SMALL = ["--controllers", "zero,ftc", "--scenarios", "paper", "--workers", "2", "--no-progress"]
RUN = SMALL + ["--seeds", "4", "--seconds", "20"]  # 8 episodes


def start(out, *args):
    """The benchmark in its own session (a process group of its own), so signals stay there."""
    return subprocess.Popen(
        CLI + ["--out", str(out), *args],
        cwd=ROOT,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,
    )


def run(out, *args, timeout=120):
    return subprocess.run(
        CLI + ["--out", str(out), *args], cwd=ROOT, capture_output=True, text=True, timeout=timeout
    )


def finish(p, timeout=60):
    """``(returncode, stdout, stderr)``; the process group is killed if it hangs."""
    try:
        out, err = p.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        kill_group(p)
        out, err = p.communicate()
        pytest.fail(f"benchmark did not exit within {timeout} s; stderr: {err}")
    return p.returncode, out, err


def kill_group(p):
    try:
        os.killpg(p.pid, signal.SIGKILL)
    except ProcessLookupError:
        pass


def wait_for(cond, timeout, what):
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        v = cond()
        if v:
            return v
        time.sleep(0.05)
    pytest.fail(f"timed out after {timeout} s waiting for {what}")


def read(path):
    with open(path, newline="") as f:  # keep the "\r\n" line ends
        return f.read()


def data_lines(out):
    """The complete data lines of ``out/episodes.csv`` (with their line ends)."""
    path = Path(out) / "episodes.csv"
    if not path.exists():
        return []
    lines = read(path).splitlines(keepends=True)
    return [ln for ln in lines[1:] if ln.endswith("\n")]


def rows(out):
    """Rows of ``out/episodes.csv`` in file order, every column but wall_s, as strings."""
    with open(Path(out) / "episodes.csv", newline="") as f:
        return [{k: v for k, v in r.items() if k != "wall_s"} for r in csv.DictReader(f)]


def parse_line(out, line):
    header = read(Path(out) / "episodes.csv").splitlines()[0].split(",")
    return {k: v for k, v in zip(header, next(csv.reader(io.StringIO(line)))) if k != "wall_s"}


def stderr_line(err):
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert len(lines) == 1, err
    assert "Traceback" not in err
    return lines[0]


def resume_command(msg):
    """The command the interrupt message names, run with this interpreter."""
    cmd = shlex.split(msg.split("resume with: ", 1)[1])
    assert cmd[:3] == ["riser-gym", "benchmark", "--resume"], msg
    return [sys.executable, "-m", "agents.cli"] + cmd[1:]


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    """An uninterrupted run of RUN."""
    out = tmp_path_factory.mktemp("reference")
    r = run(out, *RUN)
    assert r.returncode == 0, r.stderr
    assert f"writing {out}/" in r.stdout.splitlines()[0]
    return out


def interrupt(out, send):
    """Start RUN, call ``send(p)`` once the first episode line is in episodes.csv; return
    (returncode, stderr line, kept lines)."""
    p = start(out, *RUN)
    try:
        wait_for(lambda: data_lines(out), 90, "the first episode line")
        send(p)
        rc, _, err = finish(p)
    finally:
        kill_group(p)
    return rc, stderr_line(err), data_lines(out)


def test_sigint_keeps_finished_episodes_and_resume_completes_them(tmp_path, reference):
    out = tmp_path / "run"
    rc, msg, kept = interrupt(out, lambda p: p.send_signal(signal.SIGINT))
    assert rc == 130
    assert f"kept {len(kept)} of 8 episodes in {out / 'episodes.csv'}" in msg, msg
    assert 1 <= len(kept) < 8
    ref = rows(reference)
    assert all(parse_line(out, ln) in ref for ln in kept)  # every kept line whole and right
    assert not (out / "summary.md").exists()

    r = subprocess.run(
        resume_command(msg) + ["--workers", "2", "--no-progress"],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert r.returncode == 0, r.stderr
    assert f"({8 - len(kept)} of 8 episodes to run" in r.stdout
    assert rows(out) == ref
    assert (out / "timeseries_paper.png").stat().st_size > 10_000
    meta = json.loads((out / "results.json").read_text())["meta"]
    with open(out / "episodes.csv", newline="") as f:
        walls = [float(r["wall_s"]) for r in csv.DictReader(f)]
    assert meta["episodes_wall_s"] == round(sum(walls), 1) > 0  # the kept episodes' time counted


def test_sigint_to_the_process_group_leaves_no_traceback(tmp_path, reference):
    out = tmp_path / "run"
    rc, msg, kept = interrupt(out, lambda p: os.killpg(p.pid, signal.SIGINT))
    assert rc == 130 and "resume with: riser-gym benchmark --resume --out" in msg
    assert 1 <= len(kept) and all(parse_line(out, ln) in rows(reference) for ln in kept)


def _children(pid):
    """``{child pid: start time}`` of the live children of ``pid``."""
    kids = {}
    for d in Path("/proc").iterdir():
        if d.name.isdigit():
            try:
                f = (d / "stat").read_text().rsplit(")", 1)[1].split()
            except (OSError, IndexError):
                continue
            if int(f[1]) == pid and f[0] != "Z":
                kids[int(d.name)] = f[19]
    return kids


def _alive(pid, started):
    try:
        f = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    except OSError:
        return False
    return f[0] != "Z" and f[19] == started  # a zombie has exited; another start time is another process


@pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="needs /proc")
def test_workers_exit_when_the_parent_is_killed(tmp_path):
    p = start(tmp_path / "run", *SMALL, "--seeds", "8", "--seconds", "30")
    try:
        wait_for(lambda: data_lines(tmp_path / "run"), 90, "the first episode line")
        kids = wait_for(lambda: (k := _children(p.pid)) and len(k) >= 2 and k, 10, "2 workers")
        p.kill()
        p.wait(10)
        wait_for(
            lambda: not any(_alive(k, s) for k, s in kids.items()),
            10,
            f"workers {sorted(kids)} to exit after SIGKILL of their parent",
        )
    finally:
        kill_group(p)


def test_non_empty_out_is_refused(tmp_path):
    (tmp_path / "notes.txt").write_text("mine")
    r = run(tmp_path, *SMALL, "--seeds", "1", "--seconds", "10")
    assert r.returncode == 2
    line = stderr_line(r.stderr)
    assert "already holds files" in line and "--resume" in line and "--force" in line
    assert sorted(p.name for p in tmp_path.iterdir()) == ["notes.txt"]


def test_force_removes_the_benchmarks_own_files_only(tmp_path):
    (tmp_path / "notes.txt").write_text("mine")
    (tmp_path / "timeseries_x.png").write_bytes(b"stale")
    (tmp_path / "summary.md").write_text("old summary")
    (tmp_path / "trajectories").mkdir()
    (tmp_path / "trajectories" / "old__zero.npz").write_bytes(b"stale")
    r = run(tmp_path, *SMALL, "--seeds", "1", "--seconds", "10", "--force")
    assert r.returncode == 0, r.stderr
    assert (tmp_path / "notes.txt").read_text() == "mine"
    assert not (tmp_path / "timeseries_x.png").exists()
    assert not (tmp_path / "trajectories" / "old__zero.npz").exists()
    assert (tmp_path / "summary.md").read_text().startswith("# Benchmark (1 seed, 10 s episodes)")
    saved = sorted(p.name for p in (tmp_path / "trajectories").iterdir())
    assert saved == ["paper__ftc.npz", "paper__zero.npz"]


def test_nothing_is_written_through_a_symlink(tmp_path):
    target = tmp_path / "elsewhere.md"
    target.write_text("keep me")
    out = tmp_path / "run"
    out.mkdir()
    (out / "summary.md").symlink_to(target)
    r = run(out, *SMALL, "--seeds", "1", "--seconds", "10", "--force")
    assert r.returncode == 0, r.stderr
    assert target.read_text() == "keep me"
    assert not (out / "summary.md").is_symlink() and "# Benchmark" in (out / "summary.md").read_text()

    link = tmp_path / "link"
    link.symlink_to(out)
    r = run(link, *SMALL, "--seeds", "1", "--seconds", "10", "--force")
    assert r.returncode == 2 and "is a symlink" in stderr_line(r.stderr)


def test_resume_drops_a_partial_last_line(tmp_path, reference):
    out = tmp_path / "run"
    out.mkdir()
    (out / "run.json").write_text((reference / "run.json").read_text())
    text = read(reference / "episodes.csv").splitlines(keepends=True)
    (out / "episodes.csv").write_text("".join(text[:3]) + text[3][:40], newline="")
    r = run(out, "--resume", "--workers", "2", "--no-progress")
    assert r.returncode == 0, r.stderr
    assert "(6 of 8 episodes to run" in r.stdout
    assert rows(out) == rows(reference)


def test_resume_refuses_conflicting_settings(tmp_path, reference):
    before = (reference / "episodes.csv").read_bytes()
    r = run(reference, "--resume", "--seeds", "3", "--seconds", "20", "--controllers", "zero,pd")
    assert r.returncode == 2
    line = stderr_line(r.stderr)
    assert "--seeds 3 (run.json: 4)" in line and "--controllers zero,pd (run.json: zero,ftc)" in line
    assert "--seconds" not in line  # 20 agrees with run.json
    assert (reference / "episodes.csv").read_bytes() == before
    r = run(tmp_path / "none", "--resume")
    assert r.returncode == 2 and "run.json does not exist" in stderr_line(r.stderr)


@pytest.mark.parametrize(
    "args, expected",
    [
        (["--controllers", "zero,nope"], "controllers: 'nope' is unknown"),
        (["--scenarios", "moon"], "scenario 'moon' is unknown"),
    ],
)
def test_bad_settings_fail_before_any_episode(tmp_path, args, expected):
    out = tmp_path / "run"
    r = run(out, *args, "--seeds", "1", "--seconds", "10")
    assert r.returncode == 2 and expected in stderr_line(r.stderr)
    assert not out.exists()


def test_impossible_out_fails_at_the_start(tmp_path):
    (tmp_path / "file").write_text("")
    r = run(tmp_path / "file" / "run", *SMALL, "--seeds", "1", "--seconds", "10")
    assert r.returncode == 2 and "cannot be created" in stderr_line(r.stderr)
    r = run(tmp_path / "file", *SMALL, "--seeds", "1", "--seconds", "10")
    assert r.returncode == 2 and "is a file" in stderr_line(r.stderr)


def test_benchmark_function_returns_the_summary_and_saves_trajectories(tmp_path):
    import numpy as np

    from agents.bench.benchmark import benchmark, load_trajectory

    summary = benchmark(
        tmp_path,
        controllers=("zero",),
        scenarios=["paper"],
        seeds=1,
        episode_seconds=10.0,
        workers=1,
        progress=False,
    )
    assert summary["paper|zero"]["n"] == 1 and set(summary) == {"paper|zero"}
    tr = load_trajectory(tmp_path / "trajectories" / "paper__zero.npz")
    assert isinstance(tr.terminated, bool) and isinstance(tr.control_period, float)
    assert tr.x.ndim == 3 and np.isclose(tr.t[-1], 10.0, atol=2 * tr.control_period)
    assert np.all(np.isinf(tr.omega_flip_time))  # paper: no reversal
    # a file saved before omega_flip_time existed loads with its default (never)
    with np.load(tmp_path / "trajectories" / "paper__zero.npz") as z:
        np.savez(tmp_path / "old.npz", **{k: z[k] for k in z.files if k != "omega_flip_time"})
    old = load_trajectory(tmp_path / "old.npz")
    assert np.all(np.isinf(old.omega_flip_time)) and np.array_equal(old.t, tr.t)


def test_the_interrupt_message_names_no_file_when_no_episode_had_finished(tmp_path):
    from agents.bench.benchmark import BenchmarkInterrupted

    msg = str(BenchmarkInterrupted(0, 8, tmp_path))
    assert "kept 0 of 8 episodes (none had finished)" in msg and "episodes.csv" not in msg
    assert f"kept 3 of 8 episodes in {tmp_path / 'episodes.csv'}" in str(BenchmarkInterrupted(3, 8, tmp_path))


def test_quick_keeps_the_seeds_given_and_refuses_zero(tmp_path):
    out = tmp_path / "q"
    r = run(out, "--controllers", "zero", "--scenarios", "paper", "--quick", "--seeds", "2", "--seconds", "2")
    assert r.returncode == 0, r.stderr
    assert json.loads((out / "run.json").read_text())["seeds"] == 2
    r = run(tmp_path / "z", "--controllers", "zero", "--quick", "--seeds", "0")
    assert r.returncode == 2 and "seeds=0" in r.stderr and not (tmp_path / "z" / "episodes.csv").exists()


class _Stop(Exception):
    pass


def test_each_scenario_runs_its_own_length_unless_seconds_is_given(tmp_path, monkeypatch):
    """episode_seconds=None (the CLI's default): the deepwater task's 400 s, the paper's 200 s; a
    given --seconds applies to every scenario; run.json keeps null, so --resume does the same."""
    from agents.bench import benchmark as bm

    seen = []

    def fake_run_jobs(jobs, workers, **kw):
        seen.append({(j.scenario, j.episode_seconds) for j in jobs})
        raise _Stop
        yield  # a generator, like run_jobs

    monkeypatch.setattr(bm, "run_jobs", fake_run_jobs)
    scen = ["paper", "nominal~realistic~operating", "paper~realistic~stress"]
    for out, secs in (("own", None), ("given", 30.0)):
        with pytest.raises(_Stop):
            bm.benchmark(
                tmp_path / out,
                controllers=["zero"],
                scenarios=scen,
                seeds=1,
                episode_seconds=secs,
                workers=1,
                progress=False,
            )
    assert seen[0] == {
        ("paper", 200.0),
        ("nominal~realistic~operating", 400.0),
        ("paper~realistic~stress", 400.0),
    }
    assert seen[1] == {(s, 30.0) for s in scen}
    assert json.loads((tmp_path / "own" / "run.json").read_text())["episode_seconds"] is None
    with pytest.raises(_Stop):
        bm.benchmark(tmp_path / "own", resume=True, workers=1, progress=False)
    assert seen[2] == seen[0]
    with pytest.raises(ValueError, match="--seconds 30"):  # a given length conflicts with run.json's null
        bm.benchmark(tmp_path / "own", resume=True, episode_seconds=30.0, workers=1, progress=False)
