"""Train PPO or SAC (Stable-Baselines3) on the batched ``RiserVessel-v0``.

Hyperparameters come from an rl-zoo3-format YAML (``agents/configs/{ppo,sac}.yml``); the env
keyword arguments from ``agents/configs/env.yml`` (or ``--env-kwargs``). The run folder gets
``model.zip``, ``vecnormalize.pkl`` (the final model), ``best/`` (the model and statistics at
the best periodic evaluation, on eval seeds disjoint from the benchmark's), ``config.json``
(everything needed to rebuild the run, with the wall time), ``evaluations.npz``,
``monitor.csv``, checkpoints and ``curve.png``.

    riser-gym train --algo ppo --scenario paper --timesteps 2e6 --out runs/ppo
    riser-gym train --algo sac --resume runs/sac   # continue a run
"""

from __future__ import annotations

import ast
import json
import time
from pathlib import Path

import numpy as np
import yaml

CONFIG_DIR = Path(__file__).resolve().parent / "configs"
ENV_ID = "RiserVessel-v0"


def load_hyperparams(algo: str, path: str | Path | None = None) -> dict:
    """The rl-zoo3 hyperparameters of ``algo`` for RiserVessel-v0."""
    path = Path(path) if path else CONFIG_DIR / f"{algo}.yml"
    with open(path) as f:
        conf = yaml.safe_load(f)
    if ENV_ID not in conf:
        raise ValueError(f"{path} has no {ENV_ID!r} section; found {sorted(conf)}")
    return dict(conf[ENV_ID])


def load_env_kwargs(path: str | Path | None = None) -> dict:
    path = Path(path) if path else CONFIG_DIR / "env.yml"
    with open(path) as f:
        return dict(yaml.safe_load(f).get("env_kwargs", {}))


def load_training_options(path: str | Path | None = None) -> dict:
    path = Path(path) if path else CONFIG_DIR / "env.yml"
    with open(path) as f:
        return dict(yaml.safe_load(f).get("training", {}))


def _parse_policy_kwargs(s):
    if not isinstance(s, str):
        return s or {}
    import torch.nn as nn  # noqa: F401  (names allowed in rl-zoo3 strings)

    tree = ast.parse(s, mode="eval")
    return eval(compile(tree, "<policy_kwargs>", "eval"), {"dict": dict, "nn": nn})  # rl-zoo3 convention


def split_hyperparams(hp: dict):
    """(algo kwargs, n_envs, n_timesteps, normalize kwargs or None, frame_stack)."""
    hp = dict(hp)
    n_envs = int(hp.pop("n_envs", 1))
    n_timesteps = int(float(hp.pop("n_timesteps", 1e5)))
    hp.pop("policy", None)
    norm = hp.pop("normalize", False)
    if isinstance(norm, str):
        norm = ast.literal_eval(norm)
    if norm is True:
        norm = {}
    frame_stack = int(hp.pop("frame_stack", 1) or 1)
    if "policy_kwargs" in hp:
        hp["policy_kwargs"] = _parse_policy_kwargs(hp["policy_kwargs"])
    for k in ("learning_rate", "buffer_size", "batch_size", "n_steps", "learning_starts"):
        if k in hp and isinstance(hp[k], str):
            hp[k] = float(hp[k])
    for k in ("buffer_size", "batch_size", "n_steps", "learning_starts", "n_epochs", "train_freq",
              "gradient_steps"):
        if k in hp and not isinstance(hp[k], (list, tuple)):
            hp[k] = int(hp[k])
    return hp, n_envs, n_timesteps, (norm if norm is not False else None), frame_stack


def make_vec_env(n_envs: int, env_kwargs: dict, frame_stack: int, norm: dict | None, seed: int,
                 monitor_file: str | None = None, training: bool = True, vecnormalize_path=None,
                 energy_shaping: float = 0.0, gamma: float = 0.99):
    """The SB3 training stack: batched env -> VecMonitor -> VecFrameStack -> VecNormalize.

    VecMonitor records the env's own reward; shaping (training only) is applied below it.
    """
    from stable_baselines3.common.vec_env import VecFrameStack, VecMonitor, VecNormalize

    from agents.vec_adapter import EnergyShaping, RiserSB3VecEnv

    venv = RiserSB3VecEnv(n_envs, **env_kwargs)
    venv.seed(seed)
    venv = VecMonitor(venv, filename=monitor_file)  # the env's own reward
    if energy_shaping:  # the eval env gets it too (coef 0) so wrapper stacks match for syncing
        venv = EnergyShaping(venv, energy_shaping if training else 0.0, gamma)
    if frame_stack > 1:
        venv = VecFrameStack(venv, frame_stack)
    if vecnormalize_path is not None:
        venv = VecNormalize.load(str(vecnormalize_path), venv)
        venv.training = training
        if not training:
            venv.norm_reward = False
    elif norm is not None:
        venv = VecNormalize(venv, training=training, **norm)
        if not training:
            venv.norm_reward = False
    return venv


def train(algo: str = "ppo", out: str | Path = "runs/ppo", timesteps: float | None = None,
          seed: int = 0, config: str | None = None, env_kwargs: dict | None = None,
          n_envs: int | None = None, eval_freq: int = 50_000, eval_episodes: int = 2,
          checkpoint_freq: int = 200_000, tensorboard: str | None = None, resume: bool = False,
          progress: bool = True, verbose: int = 0, device: str = "cpu",
          energy_shaping: float | None = None) -> Path:
    """Train and save a model; returns the run folder. ``timesteps`` overrides the YAML budget."""
    import torch
    from stable_baselines3 import PPO, SAC
    from stable_baselines3.common.callbacks import (
        BaseCallback,
        CallbackList,
        CheckpointCallback,
        EvalCallback,
    )

    algos = {"ppo": PPO, "sac": SAC}
    if algo not in algos:
        raise ValueError(f"algo={algo!r} is unknown; allowed: {sorted(algos)}")
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    hp_raw = load_hyperparams(algo, config)
    hp, cfg_envs, cfg_steps, norm, frame_stack = split_hyperparams(hp_raw)
    n_envs = n_envs or cfg_envs
    total = int(float(timesteps)) if timesteps is not None else cfg_steps
    ekw = load_env_kwargs() if env_kwargs is None else dict(env_kwargs)
    if energy_shaping is None:
        energy_shaping = float(load_training_options().get("energy_shaping", 0.0))
    torch.set_num_threads(1)
    torch.manual_seed(seed)
    np.random.seed(seed)
    resume_model = out / "model.zip" if resume else None
    history = _previous_history(out) if resume else None  # the run's evaluations and episodes so far
    venv = make_vec_env(n_envs, ekw, frame_stack, norm, seed, monitor_file=str(out / "monitor.csv"),
                        vecnormalize_path=(out / "vecnormalize.pkl") if resume else None,
                        energy_shaping=energy_shaping, gamma=float(hp.get("gamma", 0.99)))
    eval_env = make_vec_env(1, ekw, frame_stack, norm, seed + 10_000, training=False,
                            energy_shaping=energy_shaping)
    cls = algos[algo]
    if resume_model is not None and resume_model.exists():
        model = cls.load(str(resume_model), env=venv, device=device, tensorboard_log=tensorboard)
    else:
        model = cls("MlpPolicy", venv, seed=seed, verbose=verbose, device=device,
                    tensorboard_log=tensorboard, **hp)
    class SaveBest(BaseCallback):
        """On a new best evaluation: save the model and its VecNormalize statistics to out/best."""

        def _on_step(self) -> bool:
            (out / "best").mkdir(exist_ok=True)
            self.model.save(str(out / "best" / "model.zip"))
            if hasattr(venv, "save"):
                venv.save(str(out / "best" / "vecnormalize.pkl"))
            (out / "best" / "step.txt").write_text(str(self.model.num_timesteps))
            return True

    evaluation = EvalCallback(eval_env, n_eval_episodes=eval_episodes, eval_freq=max(1, eval_freq // n_envs),
                              log_path=str(out), callback_on_new_best=SaveBest(), deterministic=True,
                              verbose=0)
    if history and history["evaluations"] is not None:  # a resumed run keeps its best so far
        evaluation.best_mean_reward = float(history["evaluations"]["results"].mean(axis=1).max())
    callbacks = [evaluation]
    if checkpoint_freq:
        callbacks.append(CheckpointCallback(max(1, checkpoint_freq // n_envs), str(out / "checkpoints"),
                                            name_prefix=algo, save_vecnormalize=True))
    t0 = time.time()
    model.learn(total, callback=CallbackList(callbacks), progress_bar=progress,
                reset_num_timesteps=not resume, tb_log_name=algo)
    wall = time.time() - t0
    if history:
        _merge_history(out, history, evaluated=bool(evaluation.evaluations_timesteps))
    model.save(str(out / "model.zip"))
    if hasattr(venv, "save"):
        venv.save(str(out / "vecnormalize.pkl"))
    prev = {}
    if resume and (out / "config.json").exists():
        prev = json.loads((out / "config.json").read_text())
    meta = {"algo": algo, "env_id": ENV_ID, "env_kwargs": ekw, "hyperparams": hp_raw,
            "n_envs": n_envs, "frame_stack": frame_stack, "normalize": norm, "seed": seed,
            "energy_shaping": energy_shaping,
            "timesteps": int(model.num_timesteps),
            "wall_time_s": round(wall + prev.get("wall_time_s", 0.0), 1),
            "machine": "2 CPU cores, no GPU (torch CPU build, 1 torch thread)"}
    (out / "config.json").write_text(json.dumps(meta, indent=1))
    plot_curve(out)
    venv.close()
    eval_env.close()
    return out


def _previous_history(out: Path) -> dict:
    """A run's evaluations.npz (arrays) and monitor.csv (episode lines) before it is resumed."""
    ev = out / "evaluations.npz"
    mon = out / "monitor.csv"
    evals = dict(np.load(ev)) if ev.exists() else None
    lines = mon.read_text().splitlines()[2:] if mon.exists() else []  # without the two header lines
    return {"evaluations": evals, "monitor": lines}


def _merge_history(out: Path, history: dict, evaluated: bool) -> None:
    """Prepend the pre-resume evaluations and episodes to the files the resumed run wrote."""
    ev = out / "evaluations.npz"
    old = history["evaluations"]
    if old is not None and evaluated:
        new = dict(np.load(ev))
        merged = {}
        for k in new:
            if k not in old:
                continue
            a, b = old[k], new[k]
            if a.ndim == 2 and a.shape[1] != b.shape[1]:  # another number of eval episodes: keep means
                a, b = a.mean(axis=1, keepdims=True), b.mean(axis=1, keepdims=True)
            merged[k] = np.concatenate([a, b])
        np.savez(ev, **merged)
    mon = out / "monitor.csv"
    if history["monitor"] and mon.exists():
        lines = mon.read_text().splitlines()
        mon.write_text("\n".join(lines[:2] + history["monitor"] + lines[2:]) + "\n")


def export_model(run: str | Path, dest: str | Path, which: str = "best") -> Path:
    """Copy a run's model (``which``: "best" evaluation or "final") into ``dest`` with its files.

    ``dest`` gets model.zip, vecnormalize.pkl, config.json (plus ``selected``), curve.png,
    evaluations.npz and monitor.csv: what the shipped models in agents/models hold.
    """
    import shutil

    run, dest = Path(run), Path(dest)
    dest.mkdir(parents=True, exist_ok=True)
    src = run / "best" if which == "best" else run
    for f in ("model.zip", "vecnormalize.pkl"):
        shutil.copy(src / f, dest / f)
    meta = json.loads((run / "config.json").read_text())
    if which == "best":
        step = int((run / "best" / "step.txt").read_text())
        meta["selected"] = (f"best of the periodic deterministic evaluations (eval env seed {meta['seed'] + 10_000}, "
                            f"disjoint from the benchmark's seeds), at step {step} of {meta['timesteps']}")
    else:
        meta["selected"] = "final model"
    (dest / "config.json").write_text(json.dumps(meta, indent=1))
    for f in ("curve.png", "evaluations.npz", "monitor.csv"):
        if (run / f).exists():
            shutil.copy(run / f, dest / f)
    return dest


def plot_curve(run: str | Path) -> Path | None:
    """Training curve: monitor episode returns and periodic deterministic evaluations."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    run = Path(run)
    fig, ax = plt.subplots(figsize=(6, 3.5))
    mon = run / "monitor.csv"
    if mon.exists():
        import csv

        with open(mon) as f:
            rows = [r for r in csv.reader(f) if r and not r[0].startswith("#")][1:]
        if rows:
            r = np.array([float(x[0]) for x in rows])
            steps = np.cumsum([float(x[1]) for x in rows])
            ax.plot(steps, r, ".", ms=2, alpha=0.4, label="training episodes")
    ev = run / "evaluations.npz"
    if ev.exists():
        d = np.load(ev)
        ax.plot(d["timesteps"], d["results"].mean(axis=1), "-o", ms=3, label="evaluation (deterministic)")
    ax.set_xlabel("environment steps")
    ax.set_ylabel("episode return (symlog)")
    ax.set_yscale("symlog", linthresh=100.0)  # early failures cost 1e5, good policies ~ -500
    ax.set_title(run.name)
    ax.legend(fontsize=8)
    fig.tight_layout()
    path = run / "curve.png"
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path
