"""The Ray backend: ``riser-gym benchmark --backend ray`` writes the process pool's episodes.csv
(bit for bit but wall_s) on an embedded local Ray, and ``riser-gym sweep`` runs a tiny Ray Tune
sweep that writes its results table and best config. Skipped without the [ray] extra."""

import csv
import json
import subprocess
import sys
from pathlib import Path

import pytest

pytest.importorskip("ray")
pytest.importorskip("ray.tune")

ROOT = Path(__file__).resolve().parents[1]
RUN = [
    "--controllers",
    "zero,ftc",
    "--scenarios",
    "paper",
    "--seeds",
    "1",
    "--seconds",
    "5",
    "--workers",
    "2",
    "--no-progress",
]


def rows(path):
    with open(path, newline="") as f:
        rs = list(csv.DictReader(f))
    for r in rs:
        r.pop("wall_s")
    return rs


def cli(*args, timeout=240):
    return subprocess.run(
        [sys.executable, "-m", "agents.cli", *args],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=timeout,
    )


def test_ray_benchmark_equals_process_pool(tmp_path):
    p = cli("benchmark", "--out", str(tmp_path / "process"), *RUN)
    assert p.returncode == 0, p.stderr
    r = cli("benchmark", "--out", str(tmp_path / "ray"), *RUN, "--backend", "ray")
    assert r.returncode == 0, r.stderr
    assert "local Ray (2 CPUs)" in r.stdout
    assert "Traceback" not in r.stderr
    a, b = rows(tmp_path / "process" / "episodes.csv"), rows(tmp_path / "ray" / "episodes.csv")
    assert len(a) == 2 and a == b
    # resume on the other backend: nothing left to run
    r = cli("benchmark", "--out", str(tmp_path / "ray"), "--resume", "--no-progress", "--backend", "ray")
    assert r.returncode == 0 and "0 of 2 episodes" in r.stdout, r.stderr


def test_address_needs_ray_backend(tmp_path):
    r = cli("benchmark", "--out", str(tmp_path / "x"), *RUN, "--address", "auto")
    assert r.returncode == 2 and "needs backend='ray'" in r.stderr


@pytest.mark.slow
def test_tiny_sweep(tmp_path):
    out = tmp_path / "sweep"
    args = [
        "sweep",
        "--algo",
        "ppo",
        "--seeds",
        "0",
        "--set",
        "lr=1e-4,3e-4",
        "n_envs=2",
        "n_steps=64",
        "batch_size=64",
        "n_epochs=1",
        "--timesteps",
        "256",
        "--eval-seeds",
        "1",
        "--eval-seconds",
        "2",
        "--workers",
        "2",
        "--out",
        str(out),
    ]
    r = cli(*args)
    assert r.returncode == 0, r.stdout[-2000:] + r.stderr[-3000:]
    with open(out / "results.csv", newline="") as f:
        res = list(csv.DictReader(f))
    assert sorted(float(x["learning_rate"]) for x in res) == [1e-4, 3e-4]
    for x in res:
        run = Path(x["run"])
        assert run.parent == out / "trials" and (run / "policy.safetensors").is_file()
        assert int(x["timesteps"]) >= 256
    best = json.loads((out / "best_config.json").read_text())
    assert best["config"]["learning_rate"] in (1e-4, 3e-4) and best["metric"] == "return"
    assert "| config |" in (out / "summary.md").read_text()
    # resume: every trial is read back, nothing retrained
    r = cli("sweep", "--resume", "--out", str(out))
    assert r.returncode == 0, r.stderr[-3000:]
    assert (out / "results.csv").read_text().count("\n") == 3
