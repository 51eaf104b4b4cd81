"""riser-gym tune keeps its finished episodes: each is appended to OUT.episodes.jsonl at once, and
--resume runs only the missing ones, giving the results file of an uninterrupted run. The
episodes are a cheap stand-in (no simulation)."""

import json

import numpy as np
import pytest

from baselines import tune


def fake_episode(job):
    """Deterministic metrics from the job alone, with NumPy scalars as the real metrics have."""
    which, c, (seed, omega) = job
    k = 0.0 if c is None else c["k1"] * 1e-7 + c["k0"] / 3
    return {
        "rms_f": np.float64(1.0 + seed * 1e-3 + k * 0.1 + omega[0] / 30),
        "rms_g": np.float64(1.1 + k / 7),
        "rms_h": np.float64(0.5 + k / 11),
        "terminated": bool(k > 0.9),
    }


@pytest.fixture
def cheap(monkeypatch):
    monkeypatch.setattr(tune, "_episode", fake_episode)


def test_resume_runs_only_the_missing_episodes_and_gives_the_same_results(cheap, tmp_path):
    jobs = [("ftc", {"k1": 1e7, "k0": float(i)}, (100 + i % 3, (1.0, -1.0, 1.0))) for i in range(7)]
    full = tune._run(jobs, 1)
    log = tmp_path / "t.episodes.jsonl"
    assert tune._run(jobs, 1, log) == full
    lines = log.read_text().splitlines()
    assert len(lines) == len(jobs)
    log.write_text("\n".join(lines[:3]) + "\n" + lines[3][:20])  # killed while writing line 4
    assert tune._run(jobs, 1, log) == full
    keys = [json.loads(line)["job"] for line in log.read_text().splitlines()]
    assert sorted(keys) == sorted(json.dumps(j, sort_keys=True) for j in jobs)  # each job once


def test_tune_resume_writes_the_file_of_an_uninterrupted_run(cheap, tmp_path):
    a, b = tmp_path / "a.json", tmp_path / "b.json"
    tune.main(["--quick", "--workers", "1", "--out", str(a)])
    log_a = tune.episodes_log(a).read_text().splitlines()
    log_b = tune.episodes_log(b)
    log_b.write_text("\n".join(log_a[:15]) + "\n")  # interrupted after 15 episodes
    with pytest.raises(SystemExit):  # a run that would start over is refused
        tune.main(["--quick", "--workers", "1", "--out", str(b)])
    assert not b.exists()
    tune.main(["--quick", "--workers", "1", "--out", str(b), "--resume"])
    assert b.read_bytes() == a.read_bytes()
    tune.main(["--quick", "--workers", "1", "--out", str(b), "--force"])
    assert b.read_bytes() == a.read_bytes() and len(log_b.read_text().splitlines()) == len(log_a)


def test_the_refusal_names_the_file_and_the_choices(cheap, tmp_path, capsys):
    out = tmp_path / "r.json"
    tune.episodes_log(out).write_text("")
    with pytest.raises(SystemExit):
        tune.main(["--quick", "--out", str(out)])
    err = capsys.readouterr().err
    assert str(tune.episodes_log(out)) in err and "--resume" in err and "--force" in err
