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


# ---- 6. riser-gym dataset: Ctrl-C keeps the finished episodes, --resume finishes the run --------


def test_dataset_interrupt_keeps_episodes_and_resume_equals_an_uninterrupted_run(tmp_path, monkeypatch):
    minari = pytest.importorskip("minari")
    pytest.importorskip("h5py")
    import numpy as np

    from agents.studies import dataset as D

    monkeypatch.setenv("MINARI_DATASETS_PATH", str(tmp_path / "unused"))
    out = tmp_path / "datasets"
    kw = dict(
        episodes=3, episode_seconds=1.0, ref_episodes=1, ref_controllers=("pd",), out=out, progress=False
    )
    D.make_dataset("ftc", "paper", dataset_id="riser/paper/whole-v0", **kw)
    real = D._env_and_policy

    def interrupted(*a, **k):  # Ctrl-C at the first step of the third episode
        env, policy = real(*a, **k)
        starts = {"n": 0}
        reset, predict = policy.reset, policy.predict

        def count():
            starts["n"] += 1
            reset()

        def stop(obs, **kw):
            if starts["n"] == 3:
                raise KeyboardInterrupt
            return predict(obs, **kw)

        policy.reset, policy.predict = count, stop
        return env, policy

    monkeypatch.setattr(D, "_env_and_policy", interrupted)
    with pytest.raises(D.DatasetInterrupted) as e:
        D.make_dataset("ftc", "paper", dataset_id="riser/paper/cut-v0", **kw)
    assert e.value.kept == 2 and "--resume" in str(e.value) and "\n" not in str(e.value)
    partial = out / D.PARTIAL / "riser_paper_cut-v0"
    assert sorted(p.name for p in partial.glob("episode_*.npz")) == ["episode_0.npz", "episode_1.npz"]
    assert not list(partial.glob("tmp*"))  # Minari's temporary storage removed
    (partial / "tmpleftover").mkdir()  # what a SIGKILL leaves
    (partial / "tmpleftover" / "main_data.hdf5").write_bytes(b"x" * 100)
    monkeypatch.setattr(D, "_env_and_policy", real)
    with pytest.raises(ValueError, match="settings differ"):
        D.make_dataset("ftc", "paper", dataset_id="riser/paper/cut-v0", resume=True, **{**kw, "episodes": 4})
    ds = D.make_dataset("ftc", "paper", dataset_id="riser/paper/cut-v0", resume=True, **kw)
    assert not partial.exists()
    whole = minari.load_dataset("riser/paper/whole-v0")
    assert ds.total_episodes == whole.total_episodes == 3
    for a, b in zip(ds.iterate_episodes(), whole.iterate_episodes()):
        assert a.id == b.id and np.array_equal(a.observations, b.observations)
        assert np.array_equal(a.actions, b.actions) and np.array_equal(a.rewards, b.rewards)
        assert sorted(a.infos) == sorted(b.infos)
        assert all(np.array_equal(a.infos[k], b.infos[k]) for k in a.infos)


# ---- 7. inputs without bounds: refused by name before any work ----------------------------------


@pytest.mark.parametrize(
    "kw, name",
    [
        (dict(eval_freq=-1), "eval_freq"),
        (dict(checkpoint_freq=-1, eval_freq=0), "checkpoint_freq"),
        (dict(timesteps=-5), "timesteps"),
        (dict(n_envs=0), "n_envs"),
        (dict(n_envs=100_000), "n_envs"),
        (dict(timesteps=1e6, checkpoint_freq=1), "checkpoint_freq"),
        (dict(timesteps=float("nan")), "timesteps"),
    ],
)
def test_train_counts_out_of_bounds_are_refused_before_anything_is_written(tmp_path, kw, name):
    pytest.importorskip("stable_baselines3")
    from agents.training.train import train

    out = tmp_path / "run"
    with pytest.raises(ValueError, match=name) as e:
        train("ppo", out=out, **{"timesteps": 256, **kw}, progress=False)
    assert "allowed" in str(e.value) and "\n" not in str(e.value)
    assert not out.exists()


def test_yaml_n_envs_and_normalize_are_checked():
    from agents.policy.config import split_hyperparams

    with pytest.raises(ValueError, match="n_envs=100000"):
        split_hyperparams({"n_envs": 100_000})
    for code in ('__import__("os").system("true")', "{1:", "x" * 5000):  # item 8: a code-like string
        with pytest.raises(ValueError, match="normalize") as e:
            split_hyperparams({"normalize": code})
        assert "\n" not in str(e.value)
    assert split_hyperparams({"normalize": "{'norm_reward': False}"})[3] == {"norm_reward": False}


def test_huge_benchmark_and_sweep_counts_are_refused_at_once(tmp_path):
    import time

    from agents.bench.benchmark import benchmark
    from agents.studies.sweep import parse_seeds

    t0 = time.time()
    for kw, name in ((dict(seeds=1_000_000_000), "seeds"), (dict(episode_seconds=1e-9), "episode_seconds")):
        with pytest.raises(ValueError, match=name):
            benchmark(tmp_path / "b", controllers=["zero"], scenarios=["paper"], **kw, progress=False)
        assert not (tmp_path / "b").exists()  # no run.json to block the next run
    with pytest.raises(ValueError, match="at most 10000"):
        parse_seeds("0-999999999")
    assert time.time() - t0 < 30
    assert parse_seeds("0-2,5") == [0, 1, 2, 5]


@pytest.fixture
def agent_copy(tmp_path):
    from agents.policy.loading import MODELS_DIR

    dst = tmp_path / "agent"
    shutil.copytree(MODELS_DIR / "ppo", dst)
    return dst


def _load(folder):
    from agents.policy.loading import load_agent

    return load_agent(folder)


def test_agent_folder_symlinks_fifos_and_huge_files_are_refused(agent_copy, tmp_path):
    pytest.importorskip("stable_baselines3")
    _load(agent_copy)  # the copy loads
    pol = agent_copy / "policy.safetensors"
    pol.unlink()
    pol.symlink_to("/dev/zero")
    with pytest.raises(ValueError, match="symlink"):
        _load(agent_copy)
    pol.unlink()
    shutil.copy(ROOT / "agents" / "models" / "ppo" / "policy.safetensors", pol)
    norm = agent_copy / "normalization.json"
    norm.unlink()
    os.mkfifo(norm)  # read forever before: now refused at once
    with pytest.raises(ValueError, match="not a regular file"):
        _load(agent_copy)
    norm.unlink()
    norm.write_bytes(b" " * (17 << 20))  # over the JSON cap
    with pytest.raises(ValueError, match="at most"):
        _load(agent_copy)


def test_agent_net_arch_too_large_is_refused_before_allocating(agent_copy):
    pytest.importorskip("stable_baselines3")
    cfg = json.loads((agent_copy / "config.json").read_text())
    cfg["policy"]["kwargs"]["net_arch"] = {"pi": [200_000, 200_000], "vf": [64]}
    (agent_copy / "config.json").write_text(json.dumps(cfg))
    with pytest.raises(ValueError, match="net_arch"):
        _load(agent_copy)


def test_agent_tensors_of_another_dtype_are_refused_at_load(agent_copy):
    pytest.importorskip("stable_baselines3")
    from safetensors.torch import load_file, save_file

    path = agent_copy / "policy.safetensors"
    state = load_file(path)
    k = next(iter(state))
    save_file({**state, k: state[k].to(__import__("torch").int32)}, path)
    with pytest.raises(ValueError, match=f"{k}.*int32"):
        _load(agent_copy)


def test_sign_estimator_sizes_are_bounded():
    from agents.policy.sign_lift import check_estimator_size

    assert check_estimator_size({"hidden": 64, "window": 32}, "x") == (32, 64)
    for cfg, name in (
        ({"hidden": 10**9, "window": 32}, "hidden"),
        ({"hidden": 64, "window": 10**10}, "window"),
    ):
        with pytest.raises(ValueError, match=name):
            check_estimator_size(cfg, "x")


# ---- 8. tracebacks where one line is due ---------------------------------------------------------


def test_tampered_training_state_is_one_line(tmp_path):
    pytest.importorskip("stable_baselines3")
    import pickle

    from agents.policy.loading import load_sb3
    from agents.training.run_state import load_run_state

    model, _ = load_sb3("ppo")
    (tmp_path / "training_state.pt").write_bytes(pickle.dumps({"params": 1}) + b"tampered")
    with pytest.raises(ValueError, match="training_state.pt is damaged") as e:
        load_run_state(model, tmp_path, {"training_state": {"num_timesteps": 1}})
    assert "\n" not in str(e.value)


def test_single_env_refuses_non_dict_reset_options_like_the_vector_env():
    import gymnasium as gym

    import riser_gym  # noqa: F401
    from riser_gym.errors import InvalidArgument

    env = gym.make("RiserVessel-v0", episode_seconds=1.0).unwrapped
    with pytest.raises(InvalidArgument, match="options='abc'"):
        env.reset(options="abc")
    env.reset(options={})


def test_sigterm_saves_training_like_ctrl_c(tmp_path):
    pytest.importorskip("stable_baselines3")
    import signal
    import time

    run = tmp_path / "run"
    args = ["train", "--algo", "ppo", "--timesteps", "8192", "--n-envs", "2", "--eval-freq", "0"]
    args += ["--checkpoint-freq", "2048", "--no-progress", "--out", str(run), "--set", "episode_seconds=3.0"]
    proc = subprocess.Popen([*CLI, *args], cwd=tmp_path, env={**ENV, "PYTHONWARNINGS": "ignore"},
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)  # fmt: skip
    t0 = time.time()
    while not list((run / "checkpoints").glob("step_*")) and proc.poll() is None and time.time() - t0 < 120:
        time.sleep(0.05)
    assert proc.poll() is None, "training ended before the first checkpoint"
    time.sleep(
        2.0
    )  # steps after the checkpoint (a rollout and an update take < 1 s here), which SIGTERM must not lose
    proc.send_signal(signal.SIGTERM)
    out, err = proc.communicate(timeout=120)
    assert proc.returncode == 130 and "Traceback" not in err, err[-2000:]
    cfg = json.loads((run / "config.json").read_text())
    assert cfg["interrupted"] is True
    step = max(int(p.name.split("_")[1]) for p in (run / "checkpoints").glob("step_*"))
    assert cfg["timesteps"] > step  # saved at the signal, not only the last checkpoint


# ---- 9. the numba cache folder: every component of its path ------------------------------------


def _cache_dir_of(tmp_path, cache_dir):
    env = {k: v for k, v in ENV.items() if k != "RISER_GYM_NO_CACHE"}
    code = "import riser_gym._jit as j; print(j.ensure_cache())"
    r = subprocess.run([sys.executable, "-P", "-c", code], capture_output=True, text=True, timeout=120,
                       env={**env, "NUMBA_CACHE_DIR": str(cache_dir)}, cwd=tmp_path)  # fmt: skip
    assert r.returncode == 0, r.stderr
    return r.stdout.strip(), r.stderr


def test_cache_folder_is_checked_along_its_whole_path(tmp_path):
    parent = tmp_path / "shared"
    (parent / "cache").mkdir(parents=True)
    (parent / "cache").chmod(0o700)
    got, _ = _cache_dir_of(tmp_path, parent / "cache")
    assert got == os.path.realpath(parent / "cache")  # private and safe: used
    parent.chmod(0o777)  # world-writable, not sticky: the private folder could be swapped
    got, err = _cache_dir_of(tmp_path, parent / "cache")
    assert got == "None" and "writable by other users" in err and "not sticky" in err
    parent.chmod(0o1777)  # sticky (like /tmp): others cannot rename it
    got, _ = _cache_dir_of(tmp_path, parent / "cache")
    assert got == os.path.realpath(parent / "cache")
    parent.chmod(0o755)
    link = tmp_path / "link"
    link.symlink_to(parent / "cache")
    got, _ = _cache_dir_of(tmp_path, link)
    assert got == os.path.realpath(parent / "cache")  # the user's own link: its target, resolved
    if os.getuid() == 0:  # another user's link to a private folder: refused
        os.lchown(link, 65534, 65534)
        got, err = _cache_dir_of(tmp_path, link)
        assert got == "None" and "owned by uid 65534" in err


# ---- 5. a lost Ray worker: its task is retried; a killed driver leaves no Ray process -----------


def _procs():
    """{pid: (ppid, sid, cmdline)} of the processes now."""
    out = {}
    for pid in os.listdir("/proc"):
        if not pid.isdigit():
            continue
        try:
            stat = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
            cmd = Path(f"/proc/{pid}/cmdline").read_bytes().replace(b"\0", b" ").decode(errors="replace")
        except OSError:
            continue
        out[int(pid)] = (int(stat[1]), int(stat[3]), cmd)
    return out


def _ray_of(driver: int) -> set:
    """The pids of the local Ray a driver started: every process in the sessions of its children."""
    procs = _procs()
    sids = {sid for pid, (ppid, sid, _) in procs.items() if ppid == driver and sid == pid}
    return {pid for pid, (_, sid, _) in procs.items() if sid in sids}


def _tasks_of(driver: int) -> list:
    """The pids of the Ray workers of ``driver`` running a benchmark task now."""
    procs = _procs()
    return [p for p in _ray_of(driver) if procs.get(p, (0, 0, ""))[2].startswith("ray::_task")]


def _wait_for(pred, timeout):
    import time

    t0 = time.time()
    while time.time() - t0 < timeout:
        got = pred()
        if got:
            return got
        time.sleep(0.2)
    return None


@pytest.mark.skipif(not Path("/proc").is_dir(), reason="needs /proc")
def test_lost_ray_worker_is_retried_and_a_killed_driver_leaves_no_ray_process(tmp_path):
    pytest.importorskip("ray")
    import signal

    args = [
        "benchmark",
        "--backend",
        "ray",
        "--workers",
        "2",
        "--controllers",
        "zero",
        "--scenarios",
        "paper",
    ]
    args += ["--seeds", "2", "--seconds", "20", "--no-progress"]
    proc = subprocess.Popen([*CLI, *args, "--out", str(tmp_path / "a")], cwd=tmp_path, env=ENV,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)  # fmt: skip
    busy = _wait_for(lambda: _tasks_of(proc.pid), 180)
    assert busy, "no Ray task started"
    os.kill(busy[0], signal.SIGKILL)  # a worker lost mid-episode
    out, err = proc.communicate(timeout=300)
    assert proc.returncode == 0 and "Traceback" not in err, err[-3000:]
    assert len(rows(tmp_path / "a" / "episodes.csv")) == 2

    proc = subprocess.Popen([*CLI, *args, "--out", str(tmp_path / "b")], cwd=tmp_path, env=ENV,
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)  # fmt: skip
    assert _wait_for(lambda: _tasks_of(proc.pid), 180)
    ray_pids = _ray_of(proc.pid)
    assert any("raylet" in _procs().get(p, (0, 0, ""))[2] for p in ray_pids)
    proc.kill()
    proc.wait()
    left = _wait_for(lambda: not (ray_pids & set(_procs())), 15)
    assert left, f"Ray processes outlived the driver: {[_procs().get(p) for p in ray_pids & set(_procs())]}"


def test_retries_run_out_is_one_line_with_the_resume_command(tmp_path, monkeypatch, capsys):
    from agents.bench import benchmark as B
    from agents.bench.ray_backend import WorkerLost
    from agents.cli import main

    def lost(*a, **k):
        raise WorkerLost("a Ray worker died 4 times running the same task (WorkerCrashedError)")

    monkeypatch.setattr(B, "benchmark", lost)
    with pytest.raises(SystemExit) as e:
        main(["benchmark", "--out", str(tmp_path / "o"), "--backend", "ray"])
    assert e.value.code == 1
    err = [ln for ln in capsys.readouterr().err.splitlines() if ln.strip()]
    assert len(err) == 1 and "died 4 times" in err[0]
    assert f"riser-gym benchmark --resume --out {tmp_path / 'o'}" in err[0]
