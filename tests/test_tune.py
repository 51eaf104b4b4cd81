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


# ---- the realistic plant (issue 34) -------------------------------------------------------------


def test_gains_of_sets_the_design_bound_only_when_the_grid_has_one():
    c = {"k1": 1e5, "k2": 1e7, "beta": 4.9e-4, "gamma": 2e-7, "kappa": 1.0, "k_cap": 12.0, "k0": 0.0}
    assert tune.gains_of(c).u_M is None  # the paper's search: the plant's u_M, as before
    assert tune.gains_of({**c, "u_M_fg": 8e5, "u_M_h": 1e4}).u_M == (8e5, 8e5, 1e4)
    assert all(s >= 10000 for _, s, _ in tune.REALISTIC_CASES)  # disjoint from the benchmark's 0-9
    assert {s.split("~")[2] for s, _, _ in tune.REALISTIC_CASES} == {"operating", "stress"}


def test_task_score_is_relative_to_station_keeping_and_a_failure_costs_ten():
    z = [{"angle_mean": 2.0, "angle_peak": 4.0, "terminated": False}] * 2
    same = tune.task_score(z, z)
    half = tune.task_score([{"angle_mean": 1.0, "angle_peak": 2.0, "terminated": False}] * 2, z)
    failed = tune.task_score([{**z[0], "terminated": True}, z[0]], z)
    assert (same, half, failed) == (1.0, 0.5, 5.5)


def fake_task_episode(job):
    which, c, (scenario, seed, omega) = job
    a = 2.0 + 0.1 * (seed - 10000) + (0.0 if c is None else c["k2"] * 1e-8 + c["k0"] / 10)
    return {
        "angle_mean": a,
        "angle_peak": 2 * a,
        "stress_peak": 0.5,
        "tension_min": 5e5 * omega[0] + 1e6,
        "terminated": bool(c and c["k0"] > 0.5),
        "limit": "none",
        "t": 200.0,
    }


def test_realistic_search_ranks_by_task_score_and_resumes(monkeypatch, tmp_path):
    monkeypatch.setattr(tune, "_task_episode", fake_task_episode)
    a, b = tmp_path / "a.json", tmp_path / "b.json"
    tune.main(["--plant", "realistic", "--quick", "--workers", "1", "--out", str(a)])
    res = json.loads(a.read_text())
    assert [r["k0"] for r in res["results"]] == [-1.5, 0.0]  # lower angles first
    assert res["results"][0]["score"] < 1.0 < res["results"][1]["score"]
    assert res["results"][0]["u_M_h"] == tune.REALISTIC_GRID["u_M_h"][0]
    log_a = tune.episodes_log(a).read_text().splitlines()
    assert len(log_a) == len(tune.REALISTIC_CASES) * 3  # station keeping only + 2 combinations
    tune.episodes_log(b).write_text("\n".join(log_a[:5]) + "\n")
    tune.main(["--plant", "realistic", "--quick", "--workers", "1", "--out", str(b), "--resume"])
    assert b.read_bytes() == a.read_bytes()


def test_the_shipped_realistic_gains_are_the_searchs_point():
    from baselines.controllers import FTC_PARAMS

    point = {"k1": 2e6, "k2": 1e5, "beta": 4.9e-4, "gamma": 2e-6, "kappa": 1.0, "k_cap": 12.0, "k0": -1.5}
    point.update(u_M_fg=8e5, u_M_h=3e4)
    assert all(v in tune.REALISTIC_GRID[k] for k, v in point.items())
    assert tune.gains_of(point) == FTC_PARAMS["realistic"]
