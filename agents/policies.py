"""Trained SB3 agents behind the same ``predict``/``reset`` interface as the baselines.

A run folder (``agents/models/ppo``, ``agents/models/sac`` or a training output) holds
``model.zip``, ``vecnormalize.pkl`` and ``config.json``. :class:`TrainedAgent` rebuilds the
observation pipeline of training (frame stacking, VecNormalize statistics, frozen) for plain
single-env or batched observations, so the benchmark runs agents and baselines alike.
"""

from __future__ import annotations

import json
import pickle
from pathlib import Path

import numpy as np

MODELS_DIR = Path(__file__).resolve().parent / "models"
# ppo_known, sac_known: trained with omega = +1 known; ppo_sign, sac_sign: those lifted to any sign
# by a learned sign estimator (agents/sign_adaptive.py)
SHIPPED = ("ppo", "sac", "ppo_known", "sac_known", "ppo_sign", "sac_sign")


def model_dir(name_or_path: str | Path) -> Path:
    p = Path(name_or_path)
    if p.is_dir():
        return p
    if str(name_or_path) in SHIPPED:
        return MODELS_DIR / str(name_or_path)
    raise ValueError(f"agent {name_or_path!r} is neither a run folder nor a shipped model {list(SHIPPED)}")


class TrainedAgent:
    """A saved PPO/SAC model with its frame stack and observation normalisation."""

    def __init__(self, run: str | Path, torch_threads: int | None = 1):
        import torch
        from stable_baselines3 import PPO, SAC

        if torch_threads:
            torch.set_num_threads(torch_threads)  # small MLPs: threads only oversubscribe the cores

        self.run = model_dir(run)
        cfg_path = self.run / "config.json"
        if not cfg_path.exists():
            raise FileNotFoundError(f"{cfg_path} is missing: not a riser-gym run folder")
        self.config = json.loads(cfg_path.read_text())
        cls = {"ppo": PPO, "sac": SAC}[self.config["algo"]]
        self.model = cls.load(str(self.run / "model.zip"), device="cpu")
        self.n_stack = int(self.config.get("frame_stack", 1))
        self.norm = None
        vn = self.run / "vecnormalize.pkl"
        if vn.exists():
            with open(vn, "rb") as f:
                self.norm = pickle.load(f)
            self.norm.training = False
        self.obs_dim = int(self.model.observation_space.shape[0]) // self.n_stack
        self.env_kwargs = dict(self.config.get("env_kwargs", {}))
        self.name = self.config["algo"]
        self._stack = None

    def reset(self, n_envs: int | None = None):
        self._stack = None if n_envs is None else np.zeros((n_envs, self.obs_dim * self.n_stack), np.float32)

    def predict(self, obs, state=None, episode_start=None, deterministic=True):
        obs = np.asarray(obs, dtype=np.float32)
        single = obs.ndim == 1
        batch = obs.reshape(1, -1) if single else obs
        if batch.shape[1] != self.obs_dim:
            raise ValueError(f"observation has {batch.shape[1]} values; this agent was trained on "
                             f"{self.obs_dim} (env kwargs {self.env_kwargs})")
        n = batch.shape[0]
        if self._stack is None or self._stack.shape[0] != n:
            self.reset(n)
            episode_start = np.ones(n, bool)
        if episode_start is not None:
            mask = np.broadcast_to(np.asarray(episode_start, bool), (n,))
            self._stack[mask] = 0.0
        d = self.obs_dim
        self._stack[:, :-d] = self._stack[:, d:]
        self._stack[:, -d:] = batch
        x = self.norm.normalize_obs(self._stack.copy()) if self.norm is not None else self._stack
        action, _ = self.model.predict(x, deterministic=deterministic)
        return (action[0] if single else action), state


def is_agent(name_or_path: str | Path) -> bool:
    """A shipped agent's name or a run folder (anything else names a baseline controller)."""
    return str(name_or_path) in SHIPPED or Path(name_or_path).is_dir()


def load_agent(name_or_path: str | Path):
    """A shipped agent by name or a run folder: :class:`TrainedAgent`, or
    :class:`~agents.sign_adaptive.SignAdaptiveAgent` for a lift of a base agent (its config
    names a ``base``)."""
    config = json.loads((model_dir(name_or_path) / "config.json").read_text())
    if "base" in config:
        from agents.sign_adaptive import SignAdaptiveAgent

        return SignAdaptiveAgent(name_or_path)
    return TrainedAgent(name_or_path)
