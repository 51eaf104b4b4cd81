"""Hostile working folders, damaged result files, lost workers and unbounded inputs (GitHub issue
#36): each test is one reproduction of the issue, run in a temporary working folder where the
folder is what is hostile."""

import csv
import json
import os
import shutil
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
#: the project from the worktree, without the working folder on sys.path (-P): what the console
#: script does
CLI = [sys.executable, "-P", "-m", "agents.cli"]
ENV = {**os.environ, "PYTHONPATH": str(ROOT)}


def cli(args, cwd, timeout=300):
    return subprocess.run([*CLI, *args], cwd=cwd, env=ENV, capture_output=True, text=True, timeout=timeout)


def rows(path):
    with open(path, newline="") as f:
        rs = list(csv.DictReader(f))
    for r in rs:
        r.pop("wall_s")
    return rs


# ---- 1. Ray workers import nothing from the working folder ------------------------------------


def test_ray_workers_import_nothing_from_the_working_folder(tmp_path):
    pytest.importorskip("ray")
    marker = tmp_path / "PWNED"
    (tmp_path / "agents").mkdir()
    (tmp_path / "agents" / "__init__.py").write_text(f"open({str(marker)!r}, 'w').write('x')\n")
    (tmp_path / "numpy.py").write_text(f"open({str(marker)!r}, 'w').write('numpy')\nraise SystemExit(3)\n")
    out = tmp_path / "out"
    r = cli(
        ["benchmark", "--backend", "ray", "--workers", "1", "--controllers", "zero", "--scenarios", "paper"]
        + ["--seeds", "1", "--seconds", "2", "--out", str(out), "--no-progress"],
        cwd=tmp_path,
    )
    assert r.returncode == 0, r.stderr[-3000:]
    assert not marker.exists()
    assert len(rows(out / "episodes.csv")) == 1


# ---- 2. the working-folder fallback of module:attr imports that module alone --------------------


def test_module_attr_fallback_imports_the_named_module_alone(tmp_path, monkeypatch):
    from riser_gym.policy import import_object

    marker = tmp_path / "SIDECAR"
    (tmp_path / "evilmod_36.py").write_text(
        textwrap.dedent("""
        try:
            import sidecar_36  # from the working folder: must not be found
        except ModuleNotFoundError:
            SIDECAR = None
        from baselines.controllers import ZeroControl
        def make(plant):
            return ZeroControl()
        """)
    )
    (tmp_path / "sidecar_36.py").write_text(f"open({str(marker)!r}, 'w').write('x')\n")
    monkeypatch.chdir(tmp_path)
    monkeypatch.setattr(sys, "path", [p for p in sys.path if p not in ("", str(tmp_path))])
    monkeypatch.delitem(sys.modules, "evilmod_36", raising=False)
    before = list(sys.path)
    make = import_object("evilmod_36:make")
    assert callable(make) and sys.modules["evilmod_36"].SIDECAR is None
    assert sys.path == before
    with pytest.raises(ModuleNotFoundError):
        import sidecar_36  # noqa: F401
    assert not marker.exists()


# ---- 3 and 4. --resume: no import run.json alone names; damaged results -------------------------


@pytest.fixture(scope="module")
def finished_run(tmp_path_factory):
    """A finished 2-episode benchmark (zero, paper, 2 seeds, 1 s)."""
    from agents.bench.benchmark import benchmark

    out = tmp_path_factory.mktemp("bench") / "run"
    benchmark(
        out,
        controllers=["zero"],
        scenarios=["paper"],
        seeds=2,
        episode_seconds=1.0,
        workers=1,
        progress=False,
    )
    return out


def _copy(src, dst):
    shutil.copytree(src, dst, symlinks=True)
    return dst


def test_resume_refuses_to_import_a_controller_only_run_json_names(finished_run, tmp_path, monkeypatch):
    from agents.bench.benchmark import benchmark

    out = _copy(finished_run, tmp_path / "run")
    marker = tmp_path / "PWNED"
    (tmp_path / "evilmod_36r.py").write_text(f"open({str(marker)!r}, 'w').write('x')\nmake = None\n")
    monkeypatch.chdir(tmp_path)
    s = json.loads((out / "run.json").read_text())
    s["controllers"] = ["evilmod_36r:make", "zero"]
    (out / "run.json").write_text(json.dumps(s))
    with pytest.raises(ValueError, match="--controllers evilmod_36r:make,zero") as e:
        benchmark(out, resume=True, progress=False)
    assert "runs" in str(e.value) and "\n" not in str(e.value)
    assert not marker.exists()


def _metric(text, value):
    """``text`` with the first metric (rms_f) of its first row replaced by ``value``."""
    lines = text.splitlines(keepends=True)
    fields = lines[1].split(",")
    fields[4] = value
    lines[1] = ",".join(fields)
    return "".join(lines)


DAMAGES = {
    "garbage line": lambda t: t + "garbage,,\r\n",
    "NUL line": lambda t: t + "\x00\x00\x00\r\n",
    "abc metric": lambda t: _metric(t, "abc"),
    "inf metric": lambda t: _metric(t, "inf"),
    "header one column short": lambda t: t.replace(",wall_s", "", 1),
    "changed header": lambda t: t.replace("controller,", "ctrl,", 1),
}


@pytest.mark.parametrize("damage", list(DAMAGES))
def test_damaged_rows_are_set_aside_and_rerun(finished_run, tmp_path, damage, capsys):
    from agents.bench.benchmark import benchmark

    out = _copy(finished_run, tmp_path / "run")
    path = out / "episodes.csv"
    path.write_bytes(DAMAGES[damage](path.read_bytes().decode()).encode())
    benchmark(out, resume=True, progress=False)
    said = capsys.readouterr().out
    assert rows(path) == rows(finished_run / "episodes.csv")  # no row lost, none duplicated
    assert (out / "episodes_rejected.csv").is_file()
    assert sum("set aside" in ln for ln in said.splitlines()) == 1


def test_symlinked_episodes_csv_is_moved_aside_not_read(finished_run, tmp_path):
    from agents.bench.benchmark import benchmark

    out = _copy(finished_run, tmp_path / "run")
    target = tmp_path / "elsewhere.csv"
    target.write_text("secret\n")
    (out / "episodes.csv").unlink()
    (out / "episodes.csv").symlink_to(target)
    benchmark(out, resume=True, progress=False)
    assert target.read_text() == "secret\n"
    assert (out / "episodes.csv.rejected").is_symlink()
    assert rows(out / "episodes.csv") == rows(finished_run / "episodes.csv")


def test_fifo_episodes_csv_does_not_hang(finished_run, tmp_path):
    from agents.bench.benchmark import benchmark

    out = _copy(finished_run, tmp_path / "run")
    (out / "episodes.csv").unlink()
    os.mkfifo(out / "episodes.csv")
    benchmark(out, resume=True, progress=False)
    assert rows(out / "episodes.csv") == rows(finished_run / "episodes.csv")


RUN_JSONS = {
    "a list": "[1, 2]",
    "a key missing": json.dumps({"controllers": ["zero"], "scenarios": ["paper"], "seeds": 2}),
    "deep nesting": "[" * 100_000 + "]" * 100_000,
    "not JSON": "\x00{",
    "a wrong type": json.dumps(
        {"controllers": "zero", "scenarios": ["paper"], "seeds": 2, "episode_seconds": 1}
    ),
}


@pytest.mark.parametrize("bad", list(RUN_JSONS))
def test_damaged_run_json_is_one_line_and_the_given_settings_resume(finished_run, tmp_path, bad):
    from agents.bench.benchmark import benchmark

    out = _copy(finished_run, tmp_path / "run")
    (out / "run.json").write_text(RUN_JSONS[bad])
    with pytest.raises(ValueError, match="--controllers, --scenarios, --seeds, --seconds") as e:
        benchmark(out, resume=True, progress=False)
    assert "\n" not in str(e.value) and "--force" in str(e.value)
    benchmark(out, resume=True, controllers=["zero"], scenarios=["paper"], seeds=2, episode_seconds=1.0,
              progress=False)  # fmt: skip
    assert json.loads((out / "run.json").read_text())["seeds"] == 2
    assert rows(out / "episodes.csv") == rows(finished_run / "episodes.csv")
