"""Training keeps its work: Ctrl-C saves a loadable run, --resume continues it and its logs,
an existing run is not overwritten (GitHub issue #12, item 6)."""

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("stable_baselines3")

ROOT = Path(__file__).resolve().parents[1]
EK = {"scenario": "paper", "include_action": True, "episode_seconds": 3.0}


def _cli() -> list[str]:
    script = Path(sys.executable).parent / "riser-gym"
    if script.exists():
        return [str(script)]
    return [sys.executable, "-c", "import sys; from agents.cli import main; sys.exit(main())"]


def _run(args, cwd, **kw):
    env = dict(os.environ, PYTHONPATH=str(ROOT), PYTHONWARNINGS="ignore")
    return subprocess.run(
        [*_cli(), *args], cwd=cwd, env=env, capture_output=True, text=True, timeout=120, **kw
    )


def _lines(text: str) -> list[str]:
    return [ln for ln in text.splitlines() if ln.strip()]


def test_ctrl_c_saves_a_loadable_run_and_resume_finishes_it(tmp_path, capsys):
    from agents.policy.loading import load_agent

    run = tmp_path / "run"
    args = [
        "train",
        "--algo",
        "ppo",
        "--timesteps",
        "8192",
        "--n-envs",
        "2",
        "--eval-freq",
        "2048",
        "--checkpoint-freq",
        "2048",
        "--no-progress",
        "--out",
        str(run),
        "--set",
        "episode_seconds=3.0",
    ]
    env = dict(os.environ, PYTHONPATH=str(ROOT), PYTHONWARNINGS="ignore")
    proc = subprocess.Popen(
        [*_cli(), *args], cwd=tmp_path, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
    )
    t0 = time.time()
    while not list((run / "checkpoints").glob("step_*")) and proc.poll() is None and time.time() - t0 < 90:
        time.sleep(0.05)
    assert proc.poll() is None, "training ended before the first checkpoint"
    proc.send_signal(signal.SIGINT)
    out, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, err
    assert "Traceback" not in err and "Traceback" not in out
    msg = _lines(err)
    assert len(msg) == 1 and f"riser-gym train --resume {run}" in msg[0], err
    cfg = json.loads((run / "config.json").read_text())
    assert cfg["interrupted"] is True and 0 < cfg["timesteps"] < 8192
    assert cfg["machine"]["cpu_count"] == os.cpu_count() and "torch" in cfg["machine"]
    agent = load_agent(run)  # a path: the saved run
    a, _ = agent.predict(np.zeros(15, np.float32))
    assert a.shape == (3,) and np.all(np.isfinite(a))
    assert not list(run.rglob("*.pkl")) and not list(run.rglob("*.zip"))

    monitor = (run / "monitor.csv").read_text().splitlines()
    evals = np.load(run / "evaluations.npz")["timesteps"]
    # the documented form, with the algo and the run given again
    r = _run(["train", "--algo", "ppo", "--resume", str(run), "--no-progress"], tmp_path)
    assert r.returncode == 0, r.stderr
    cfg = json.loads((run / "config.json").read_text())
    assert cfg["interrupted"] is False and cfg["timesteps"] == 8192 and cfg["target_timesteps"] == 8192
    after = (run / "monitor.csv").read_text().splitlines()
    assert len(after) > len(monitor) and after[: len(monitor)] == monitor
    ev = np.load(run / "evaluations.npz")["timesteps"]
    assert len(ev) > len(evals) and np.array_equal(ev[: len(evals)], evals) and np.all(np.diff(ev) > 0)
    assert load_agent(run).config["timesteps"] == cfg["timesteps"]

    # the finished run is not overwritten without --resume or --force (the CLI's main, in-process)
    from agents.cli import main

    before = {p: p.read_bytes() for p in run.rglob("*") if p.is_file()}
    capsys.readouterr()
    assert (
        main(
            [
                "train",
                "--algo",
                "ppo",
                "--timesteps",
                "2000",
                "--n-envs",
                "2",
                "--no-progress",
                "--out",
                str(run),
            ]
        )
        != 0
    )
    err = capsys.readouterr().err
    msg = _lines(err)
    assert len(msg) == 1 and "--resume" in msg[0] and "--force" in msg[0], err
    assert {p: p.read_bytes() for p in run.rglob("*") if p.is_file()} == before


def test_resume_after_sigkill_uses_the_latest_checkpoint_and_force_replaces(tmp_path):
    from agents.policy import serialization as ser
    from agents.policy.loading import load_agent
    from agents.training import run_state
    from agents.training.train import train

    run = tmp_path / "sac"
    train(
        "sac",
        out=run,
        timesteps=1200,
        n_envs=2,
        eval_freq=400,
        eval_episodes=1,
        checkpoint_freq=400,
        progress=False,
        env_kwargs=EK,
    )
    steps = sorted(int(p.name.split("_")[1]) for p in (run / "checkpoints").glob("step_*"))
    assert steps == [400, 800, 1200]
    # only the latest state keeps a replay buffer
    assert (run / ser.BUFFER_FILE).exists() and not list((run / "checkpoints").rglob(ser.BUFFER_FILE))
    assert load_agent(run / "checkpoints" / "step_800").config["timesteps"] == 800
    # as after SIGKILL at step ~900: the top-level state is older than the last checkpoint
    (run / "checkpoints" / "step_1200").rename(tmp_path / "gone")
    for f in (ser.POLICY_FILE, ser.STATE_FILE, ser.CONFIG_FILE, ser.NORM_FILE, ser.BUFFER_FILE):
        (run / f).unlink()
    assert run_state.latest_state(run) == (800, run / "checkpoints" / "step_800")
    mon = (run / "monitor.csv").read_text().splitlines()
    with pytest.raises(ValueError, match="algo='ppo' differs"):
        train("ppo", out=run, resume=True, progress=False)
    train(out=run, timesteps=1600, resume=True, progress=False)
    cfg = json.loads((run / "config.json").read_text())
    assert cfg["timesteps"] == 1600 and cfg["training_state"]["replay_buffer"]
    assert (run / "monitor.csv").read_text().splitlines()[: len(mon)] == mon
    ev = np.load(run / "evaluations.npz")["timesteps"]
    assert np.all(np.diff(ev) > 0) and ev[-1] == 1600
    with pytest.raises(ValueError, match="already has 1600 steps"):
        train(out=run, resume=True, progress=False)
    # --force deletes the run's outputs (not other files) and starts again
    (run / "notes.txt").write_text("mine")
    train(
        "ppo",
        out=run,
        timesteps=600,
        n_envs=2,
        eval_freq=0,
        checkpoint_freq=0,
        progress=False,
        env_kwargs=EK,
        force=True,
    )
    cfg = json.loads((run / "config.json").read_text())
    assert (
        cfg["algo"] == "ppo" and not (run / "checkpoints").exists() and not (run / ser.BUFFER_FILE).exists()
    )
    assert (run / "notes.txt").read_text() == "mine"


def test_resumed_sac_continues_its_parameters_and_buffer(tmp_path):
    """The model rebuilt for resuming has the saved weights, optimizer state, counters and buffer."""
    import torch
    from stable_baselines3 import SAC

    from agents.policy import serialization as ser
    from agents.policy.config import split_hyperparams
    from agents.policy.stack import make_vec_env
    from agents.training import run_state

    run = tmp_path / "run"
    run.mkdir()
    hp, *_ = split_hyperparams(
        {
            "learning_starts": 50,
            "buffer_size": 1000,
            "batch_size": 32,
            "policy_kwargs": "dict(net_arch=[16])",
            "ent_coef": "auto",
        }
    )
    venv = make_vec_env(2, EK, 1, {"norm_obs": True}, 0)
    model = SAC("MlpPolicy", venv, seed=0, device="cpu", **hp)
    model.learn(200)
    vn = ser.find_vecnormalize(venv)
    run_state.save_run_state(run, model, vn, {"algo": "sac"})
    cfg = ser.read_config(run)
    fresh = SAC("MlpPolicy", make_vec_env(2, EK, 1, {"norm_obs": True}, 1), seed=1, device="cpu", **hp)
    run_state.load_run_state(fresh, run, cfg)
    for k, v in model.policy.state_dict().items():
        assert torch.equal(v, fresh.policy.state_dict()[k]), k
    assert torch.equal(model.log_ent_coef, fresh.log_ent_coef)
    assert fresh.num_timesteps == model.num_timesteps == 200 and fresh._n_updates == model._n_updates > 0
    s0, s1 = model.actor.optimizer.state_dict(), fresh.actor.optimizer.state_dict()
    assert all(torch.equal(s0["state"][i]["exp_avg"], s1["state"][i]["exp_avg"]) for i in s0["state"])
    rb0, rb1 = model.replay_buffer, fresh.replay_buffer
    assert rb1.pos == rb0.pos and np.array_equal(rb0.observations, rb1.observations)
    assert np.array_equal(rb0.rewards, rb1.rewards)
    norm = json.loads((run / ser.NORM_FILE).read_text())
    assert np.array_equal(np.asarray(norm["obs_rms"]["mean"]), vn.obs_rms.mean)
    venv.close()


def test_train_sign_refuses_an_existing_run_unless_forced(tmp_path, capsys):
    from agents.cli import main
    from agents.training.sign_estimator import train
    from riser_gym.files import OutputExists

    out = tmp_path / "sign"
    out.mkdir()
    (out / "estimator.pt").write_bytes(b"old")
    (out / "notes.txt").write_text("mine")
    with pytest.raises(OutputExists, match="--force"):
        train(out, iterations=1, n_envs=2, steps=40, epochs=1)
    assert (out / "estimator.pt").read_bytes() == b"old"
    assert main(["train-sign", "--out", str(out), "--iterations", "1", "--n-envs", "2"]) == 2
    assert "--force" in capsys.readouterr().err
    train(out, iterations=1, n_envs=2, steps=40, epochs=1, force=True)
    assert (out / "estimator.pt").read_bytes() != b"old" and (out / "notes.txt").read_text() == "mine"
    cfg = json.loads((out / "config.json").read_text())
    assert cfg["machine"]["cpu_count"] == os.cpu_count()


def test_linear_learning_rate_follows_the_runs_total_across_a_resume(tmp_path):
    """``learning_rate: lin_<start>`` (rl-zoo3) decays to 0 over the run's total steps; a run
    resumed from a checkpoint continues the same schedule."""
    import torch
    import yaml

    from agents.policy import serialization as ser
    from agents.policy.config import split_hyperparams
    from agents.training.train import train

    start = 1e-3
    for bad in ("lin_x", "fast", "lin_-1", True, 0.0):
        with pytest.raises(ValueError, match=r"learning_rate=.*allowed: a number > 0 or 'lin_"):
            split_hyperparams({"learning_rate": bad})
    sched = split_hyperparams({"learning_rate": f"lin_{start}"})[0]["learning_rate"]
    assert [sched(p) for p in (1.0, 0.5, 0.0)] == [start, start / 2, 0.0]
    conf = tmp_path / "lin.yml"
    hp = {"n_envs": 2, "n_steps": 32, "batch_size": 64, "n_epochs": 1, "learning_rate": f"lin_{start}"}
    conf.write_text(yaml.safe_dump({"RiserVessel-v0": hp}))

    def lr(folder):  # the learning rate of the last update before ``folder`` was saved
        state = torch.load(folder / ser.STATE_FILE, weights_only=True)
        return state["params"]["policy.optimizer"]["param_groups"][0]["lr"]

    run = tmp_path / "run"
    kw = dict(eval_freq=0, progress=False)
    train(config=str(conf), out=run, timesteps=192, env_kwargs=EK, checkpoint_freq=64, **kw)
    # updates after 64, 128, 192 steps, at lr start x (1 - steps/192); a checkpoint at step k is
    # saved while the rollout that ends at k is collected, so it holds the lr of the update before
    want = {64: start, 128: start * (1 - 64 / 192), 192: start * (1 - 128 / 192)}
    for k, v in want.items():
        assert lr(run / "checkpoints" / f"step_{k}") == pytest.approx(v, rel=1e-9)
    assert lr(run) == 0.0
    # as after SIGKILL at step ~100: only the step-64 checkpoint is left; resume to the same total
    for k in (128, 192):
        (run / "checkpoints" / f"step_{k}").rename(tmp_path / f"gone_{k}")
    for f in (ser.POLICY_FILE, ser.STATE_FILE, ser.CONFIG_FILE, ser.NORM_FILE):
        (run / f).unlink(missing_ok=True)
    train(out=run, resume=True, **kw)
    # the resumed run's update after step 128 used progress 1 - 128/192 of the run, not of the resume
    assert lr(run / "checkpoints" / "step_192") == pytest.approx(want[192], rel=1e-9) and lr(run) == 0.0


def test_the_resume_hint_after_ctrl_c_is_a_command_that_runs():
    """A Ctrl-C in the last update leaves a run with all its steps: plain --resume would be
    refused, so the hint asks for a larger total; a folder name with a space is quoted."""
    import shlex

    from agents.training.train import TrainingInterrupted

    mid = TrainingInterrupted(Path("runs/my run"), 4096, 8192).resume_command()
    assert shlex.split(mid) == ["riser-gym", "train", "--resume", "runs/my run"]
    end = TrainingInterrupted(Path("runs/ppo"), 8192, 8192).resume_command()
    assert shlex.split(end) == ["riser-gym", "train", "--resume", "runs/ppo", "--timesteps", "16384"]


def test_init_from_starts_a_new_run_from_a_saved_agent_and_refuses_one_that_does_not_fit(
    tmp_path, monkeypatch
):
    """``init_from``: the new run's policy and normalisation start as the saved agent's (before
    any update, its actions are the saved agent's), it is recorded, and the reports count its
    steps and time; an agent of another network or frame stack, a resume and a folder without
    an agent are refused before anything is written."""
    import torch
    import yaml

    from agents.policy import serialization as ser
    from agents.studies import multiseed
    from agents.training.train import train

    hp = {"n_envs": 2, "n_steps": 32, "batch_size": 64, "n_epochs": 1, "frame_stack": 2}
    hp["normalize"] = "{'norm_obs': True, 'norm_reward': True}"
    conf = tmp_path / "a.yml"
    conf.write_text(yaml.safe_dump({"RiserVessel-v0": hp}))
    kw = dict(eval_freq=64, checkpoint_freq=0, progress=False, env_kwargs=EK, config=str(conf))
    src = train(out=tmp_path / "src", timesteps=128, **kw)
    src_cfg = ser.read_config(src)

    # one update at a learning rate of 1e-12 moves no weight by more than ~1e-10 (Adam's step is
    # about the learning rate): the new run's policy is the source's; a run from scratch's is not
    frozen = tmp_path / "frozen.yml"
    frozen.write_text(yaml.safe_dump({"RiserVessel-v0": {**hp, "learning_rate": 1e-12}}))
    fkw = {**kw, "config": str(frozen)}
    run = train(out=tmp_path / "ft", timesteps=64, init_from=src, **fkw)
    scratch = train(out=tmp_path / "scratch", timesteps=64, seed=5, **fkw)
    a, b, c0 = (ser.load_policy(f)[0].state_dict() for f in (src, run, scratch))
    assert a.keys() == b.keys() and all(torch.allclose(a[k], b[k], rtol=0, atol=1e-8) for k in a)
    assert not all(torch.allclose(a[k], c0[k], rtol=0, atol=1e-8) for k in a)
    # init_log_std resets the loaded action noise and nothing else; refused without init_from
    reset = tmp_path / "reset.yml"
    reset.write_text(
        yaml.safe_dump({"RiserVessel-v0": {**hp, "learning_rate": 1e-12, "init_log_std": -0.25}})
    )
    reset_run = train(out=tmp_path / "reset", timesteps=64, init_from=src, **{**kw, "config": str(reset)})
    assert ser.read_config(reset_run)["hyperparams"]["init_log_std"] == -0.25
    r = ser.load_policy(reset_run)[0].state_dict()
    assert torch.allclose(r["log_std"], torch.full_like(r["log_std"], -0.25), rtol=0, atol=1e-8)
    assert not torch.allclose(a["log_std"], r["log_std"], rtol=0, atol=1e-3)
    assert all(torch.allclose(a[k], r[k], rtol=0, atol=1e-8) for k in a if k != "log_std")
    # a resume continues the run's own parameters: no second load of the source, no second reset
    import agents.training.train as train_module

    def no_reload(*args, **kwargs):
        raise AssertionError("a resume loaded the init_from agent again")

    monkeypatch.setattr(train_module, "load_init_weights", no_reload)
    train(out=reset_run, resume=True, timesteps=128, progress=False)
    assert ser.read_config(reset_run)["hyperparams"]["init_log_std"] == -0.25
    monkeypatch.undo()
    with pytest.raises(ValueError, match=r"init_log_std=-0.25 without init_from"):
        train(out=tmp_path / "noinit", timesteps=64, **{**kw, "config": str(reset)})
    bad = tmp_path / "bad.yml"
    bad.write_text(yaml.safe_dump({"RiserVessel-v0": {**hp, "init_log_std": 3.0}}))
    with pytest.raises(ValueError, match=r"init_log_std=3.0; allowed: a number in \[-5, 1\]"):
        train(out=tmp_path / "bad", timesteps=64, init_from=src, **{**kw, "config": str(bad)})
    sde = tmp_path / "sde.yml"
    sde.write_text(yaml.safe_dump({"RiserVessel-v0": {**hp, "init_log_std": -1.0, "use_sde": True}}))
    with pytest.raises(ValueError, match=r"init_log_std=-1.0 with algo='ppo', use_sde=True; allowed: a PPO"):
        train(out=tmp_path / "sde", timesteps=64, init_from=src, **{**kw, "config": str(sde)})
    for name in ("noinit", "bad", "sde"):
        assert not (tmp_path / name).exists(), name
    unset = tmp_path / "unset.yml"  # null: unset, as for target_kl
    unset.write_text(yaml.safe_dump({"RiserVessel-v0": {**hp, "init_log_std": None}}))
    train(out=tmp_path / "unset", timesteps=64, **{**kw, "config": str(unset)})

    cfg = ser.read_config(run)
    assert cfg["init_from"]["run"] == str(src) and cfg["init_from"]["timesteps"] == src_cfg["timesteps"]
    assert cfg["init_from"]["train_time_s"] == src_cfg["train_time_s"]
    src_norm = json.loads((src / ser.NORM_FILE).read_text())["obs_rms"]["count"]
    assert json.loads((run / ser.NORM_FILE).read_text())["obs_rms"]["count"] > src_norm  # continued
    c = multiseed.curve(run)
    with np.load(run / "evaluations.npz") as d:
        assert np.array_equal(c["steps"], d["timesteps"] + src_cfg["timesteps"])
        assert np.allclose(c["train_time_s"], d["train_time_s"] + src_cfg["train_time_s"])
    assert multiseed._budget(cfg) == f"{src_cfg['timesteps']:.3g} steps + 64 steps"

    # a resume keeps the record and refuses a second init_from
    with pytest.raises(ValueError, match=r"init_from=.*a resumed run continues its own parameters"):
        train(out=run, resume=True, timesteps=128, init_from=src, progress=False)
    train(out=run, resume=True, timesteps=128, progress=False)
    assert ser.read_config(run)["init_from"] == cfg["init_from"]

    # agents whose weights do not fit, and a folder without one: refused, nothing written
    for name, change, what in (
        ("wide", {"policy_kwargs": "dict(net_arch=[8])"}, "policy_kwargs"),
        ("stack", {"frame_stack": 3}, "frame_stack"),
    ):
        other = tmp_path / f"{name}.yml"
        other.write_text(yaml.safe_dump({"RiserVessel-v0": {**hp, **change}}))
        with pytest.raises(ValueError, match=rf"init_from='.*src': its {what} is .*this run's"):
            train(out=tmp_path / name, timesteps=64, init_from=src, **{**kw, "config": str(other)})
        assert not (tmp_path / name).exists()
    with pytest.raises(ValueError, match=r"init_from='.*nothing' holds no policy.safetensors"):
        train(out=tmp_path / "x", timesteps=64, init_from=tmp_path / "nothing", **kw)
    assert not (tmp_path / "x").exists()
