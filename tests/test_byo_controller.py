"""Bring your own controller: `module:attr` in `riser-gym benchmark --controllers` and
`riser-gym simulate --controller`, checked before any episode runs, and `agents.evaluate`.
The example is docs/snippets/byo_controller.py (short episodes, baselines only beside it)."""

import csv
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
BYO = "docs.snippets.byo_controller:make_policy"
LABEL = "saturated damper (example)"


def cli(*args, cwd=ROOT, pythonpath=None):
    env = {**os.environ, "MPLBACKEND": "Agg"}
    if pythonpath is not None:
        env["PYTHONPATH"] = os.pathsep.join([str(pythonpath), str(ROOT)])
    return subprocess.run(
        [sys.executable, "-m", "agents.cli", *args],
        cwd=cwd,
        env=env,
        capture_output=True,
        text=True,
        timeout=300,
    )


@pytest.fixture(scope="module")
def cli_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("byo") / "bench"
    r = cli(
        "benchmark",
        "--controllers",
        f"{BYO},zero",
        "--scenarios",
        "paper",
        "--seeds",
        "2",
        "--seconds",
        "20",
        "--workers",
        "2",
        "--no-progress",
        "--out",
        str(out),
    )
    return r, out


def test_benchmark_cli_runs_an_import_path_beside_the_shipped_controllers(cli_run):
    r, out = cli_run
    assert r.returncode == 0, r.stderr
    md = (out / "summary.md").read_text()
    assert f"| scenario | {LABEL} | ZeroControl |" in md and f"| {LABEL} |" in md
    with open(out / "episodes.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    assert [(r["controller"], r["seed"]) for r in rows] == [
        (BYO, "0"),
        (BYO, "1"),
        ("zero", "0"),
        ("zero", "1"),
    ]


def test_evaluate_matches_the_cli_and_has_the_benchmark_columns(cli_run):
    import agents
    from agents.bench.benchmark import METRICS
    from docs.snippets.byo_controller import make_policy

    _, out = cli_run
    with open(out / "episodes.csv", newline="") as f:
        reader = csv.DictReader(f)
        header, rows = reader.fieldnames, list(reader)
    res = agents.evaluate(make_policy, scenarios=["paper"], seeds=2, episode_seconds=20, compare=("zero",))
    assert res.controller == LABEL and res.controllers == [LABEL, "zero"]
    assert [list(e) for e in res.episodes] == [header] * 4 and set(METRICS) <= set(header)
    for e, row in zip(res.episodes, rows):  # same episodes as the CLI's, metric for metric
        assert e["seed"] == int(row["seed"])
        for k in ("rms_f", "rms_g", "rms_h", "control_energy", "return"):
            assert float(e[k]) == float(row[k]), k
    assert (
        f"| {LABEL} |" in res.markdown and "| ZeroControl |" in res.markdown and "### paper" in res.markdown
    )
    assert f"paper|{LABEL}" in res.summary and res.summary["paper|zero"]["n"] == 2
    res.to_csv(out / "api.csv")
    assert (out / "api.csv").read_text().splitlines()[0] == ",".join(header)


def test_evaluate_takes_an_object_and_an_import_path():
    import agents
    from baselines.controllers import PlantInfo
    from docs.snippets.byo_controller import SaturatedDamper

    obj = SaturatedDamper(PlantInfo(), sign=(-1.0, 1.0, 1.0))
    res = agents.evaluate(obj, scenarios="paper", seeds=[1], episode_seconds=6, compare=())
    assert len(res.episodes) == 1 and np.isfinite(res.episodes[0]["rms_f"])
    res = agents.evaluate(BYO, scenarios=["paper"], seeds=1, episode_seconds=6, compare=("zero",), workers=1)
    assert res.controllers == [BYO, "zero"] and res.labels[BYO] == LABEL
    with pytest.raises(ValueError, match="no predict"):
        agents.evaluate(object(), seeds=1, episode_seconds=6)
    with pytest.raises(ValueError, match="scenario 'nope' is unknown"):
        agents.evaluate(obj, scenarios=["nope"], seeds=1, episode_seconds=6)


def test_simulate_cli_runs_an_import_path():
    r = cli("simulate", "--controller", BYO, "--seconds", "6", "--out", "")
    assert r.returncode == 0, r.stderr
    assert f"controller {BYO}" in r.stdout and "RMS over riser" in r.stdout


@pytest.mark.parametrize(
    "spec, message",
    [
        ("no_such_pkg_xyz.mod:make", "module 'no_such_pkg_xyz.mod' cannot be imported"),
        ("docs.snippets.byo_controller:nope", "has no attribute 'nope'"),
        ("docs.snippets.byo_controller:np", "has no predict("),
    ],
)
def test_a_bad_import_path_is_a_one_line_error_before_any_episode(tmp_path, spec, message):
    out = tmp_path / "bench"
    r = cli(
        "benchmark",
        "--controllers",
        f"zero,{spec}",
        "--scenarios",
        "paper",
        "--seeds",
        "1",
        "--seconds",
        "5",
        "--no-progress",
        "--out",
        str(out),
    )
    assert r.returncode == 2 and message in r.stderr
    assert len(r.stderr.strip().splitlines()) == 1 and "Traceback" not in r.stderr
    assert not out.exists()  # nothing ran, nothing written
    r = cli("simulate", "--controller", spec, "--seconds", "5", "--out", "")
    assert r.returncode == 2 and message in r.stderr and len(r.stderr.strip().splitlines()) == 1


def test_only_the_module_attr_form_imports(tmp_path):
    """A module that records being imported: a plain name never imports it; `module:attr` does."""
    marker = tmp_path / "imported"
    (tmp_path / "byo_marker_mod.py").write_text(
        f"open({str(marker)!r}, 'w').close()\nfrom docs.snippets.byo_controller import make_policy\n"
    )
    for name in ("byo_marker_mod", "byo_marker_mod.make_policy"):
        r = cli(
            "benchmark",
            "--controllers",
            name,
            "--scenarios",
            "paper",
            "--seeds",
            "1",
            "--seconds",
            "5",
            "--no-progress",
            "--out",
            str(tmp_path / "b1"),
            cwd=tmp_path,
            pythonpath=tmp_path,
        )
        assert r.returncode == 2 and "is unknown" in r.stderr
        r = cli(
            "simulate", "--controller", name, "--seconds", "5", "--out", "", cwd=tmp_path, pythonpath=tmp_path
        )
        assert r.returncode == 2
        assert not marker.exists()
    r = cli(
        "simulate",
        "--controller",
        "byo_marker_mod:make_policy",
        "--seconds",
        "5",
        "--out",
        "",
        cwd=tmp_path,
        pythonpath=tmp_path,
    )
    assert r.returncode == 0, r.stderr
    assert marker.exists()


def test_import_riser_gym_stays_free_of_agents_and_torch():
    code = (
        "import sys, riser_gym; "
        "bad = [m for m in ('torch', 'agents', 'agents.bench.benchmark', 'stable_baselines3') if m in sys.modules]; "
        "assert not bad, bad; import agents; from agents.bench import evaluation; "
        "bad = [m for m in ('torch', 'stable_baselines3') if m in sys.modules]; assert not bad, bad"
    )
    r = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, timeout=60)
    assert r.returncode == 0, r.stderr
