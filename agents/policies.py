"""Trained SB3 agents behind the same ``predict``/``reset`` interface as the baselines.

An agent folder (``agents/models/<name>`` or a training run) holds ``policy.safetensors``,
``normalization.json`` and ``config.json`` (:mod:`agents.serialization`; loading runs no code
from the folder). :class:`TrainedAgent` rebuilds the observation pipeline of training (frame
stacking, frozen VecNormalize statistics) for plain single-env or batched observations, so the
benchmark runs agents and baselines alike.

A shipped name (:data:`SHIPPED`) always means the shipped model, whatever the current folder
holds; a run folder is taken only as an explicit path (with a path separator, or starting with
``.`` or ``~``: ``./my_run``, ``runs/ppo``).
"""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np

from agents import serialization as ser
from riser_gym.policy import BatchedPolicy

MODELS_DIR = Path(__file__).resolve().parent / "models"
# ppo_known, sac_known: trained with omega = +1 known; ppo_sign, sac_sign: those lifted to any sign
# by a learned sign estimator (agents/sign_adaptive.py)
SHIPPED = ("ppo", "sac", "ppo_known", "sac_known", "ppo_sign", "sac_sign")


def is_path(name_or_path: str | Path) -> bool:
    """Whether ``name_or_path`` is written as a path (a separator, or a leading '.' or '~')."""
    s = os.fspath(name_or_path)
    return os.sep in s or "/" in s or (os.altsep is not None and os.altsep in s) or s.startswith((".", "~"))


def _baselines() -> set[str]:
    from baselines.controllers import CONTROLLERS

    return set(CONTROLLERS) | {"ftc-table1"}


def model_dir(name_or_path: str | Path) -> Path:
    """The folder of a shipped agent's name, or of a run folder given as a path."""
    s = os.fspath(name_or_path)
    if s in SHIPPED:
        return MODELS_DIR / s
    if is_path(s):
        p = Path(s).expanduser()
        if not p.is_dir():
            raise ValueError(f"agent {s!r}: no such run folder")
        return p
    raise ValueError(f"agent {s!r} is not a shipped model (allowed: {list(SHIPPED)}); to load a run folder, "
                     f"pass it as a path, e.g. ./{s}")


def make_env(env_kwargs: dict, **overrides):
    """``gym.make("RiserVessel-v0", **{**env_kwargs, **overrides})``."""
    import gymnasium as gym

    import riser_gym  # noqa: F401  (registers the env)

    return gym.make("RiserVessel-v0", **{**env_kwargs, **overrides})


def _agent_make_env(self, **overrides):
    """The plain env this agent was trained on: ``gym.make("RiserVessel-v0", **{**self.env_kwargs,
    **overrides})`` (e.g. ``scenario="sign_flip"``, ``episode_seconds=30``). The frame stack and
    the frozen observation normalisation are inside the agent, so the env has no wrappers."""
    return make_env(self.env_kwargs, **overrides)


class TrainedAgent(BatchedPolicy):
    """A saved PPO/SAC policy with its frame stack and observation normalisation.

    ``trust_pickle=True`` also loads a legacy pickle-based folder (model.zip, vecnormalize.pkl):
    unpickling can run code from that folder.
    """

    def __init__(self, run: str | Path, torch_threads: int | None = 1, trust_pickle: bool = False):
        import torch

        if torch_threads:
            torch.set_num_threads(torch_threads)  # small MLPs: threads only oversubscribe the cores

        self.run = model_dir(run)
        self.config = ser.read_config(self.run)
        if ser.is_legacy(self.run):
            model, self.norm = ser.load_legacy(self.run, trust_pickle=trust_pickle, config=self.config)
            self.policy = model.policy
            self.policy.set_training_mode(False)
        else:
            self.policy, self.norm = ser.load_policy(self.run, self.config)
        self.n_stack = int(self.config.get("frame_stack", 1))
        self.obs_dim = int(self.policy.observation_space.shape[0]) // self.n_stack
        self.env_kwargs = dict(self.config.get("env_kwargs", {}))
        self.name = self.config["algo"]
        self.reset()

    make_env = _agent_make_env
    obs_dtype = np.float32

    def _check(self, batch):
        if batch.shape[1] != self.obs_dim:
            raise ValueError(f"observation has {batch.shape[1]} values; this agent was trained on "
                             f"{self.obs_dim} (env kwargs {self.env_kwargs})")

    def _begin(self, n: int):
        self._stack = np.zeros((n, self.obs_dim * self.n_stack), np.float32)

    def _act(self, batch, start, deterministic):
        self._stack[start] = 0.0
        d = self.obs_dim
        self._stack[:, :-d] = self._stack[:, d:]
        self._stack[:, -d:] = batch
        x = self.norm.normalize_obs(self._stack.copy()) if self.norm is not None else self._stack
        return self._policy_actions(x, deterministic)

    def _policy_actions(self, x, deterministic):
        """``self.policy.predict(x)[0]`` without SB3's per-call checks and conversions: the same
        torch operations (``_predict``), then the same clipping or unscaling of the actions."""
        import torch

        pol = self.policy
        with torch.no_grad():
            actions = pol._predict(torch.as_tensor(np.array(x)), deterministic=deterministic)
        actions = actions.cpu().numpy().reshape((-1, *pol.action_space.shape))
        if pol.squash_output:
            return pol.unscale_action(actions)
        return np.clip(actions, pol.action_space.low, pol.action_space.high)


def is_agent(name_or_path: str | Path) -> bool:
    """False for a baseline controller's name; True for anything else (a shipped agent, a run
    folder path, or a bare name that :func:`load_agent` rejects with a hint)."""
    s = os.fspath(name_or_path)
    return s in SHIPPED or is_path(s) or s not in _baselines()


def load_agent(name_or_path: str | Path, trust_pickle: bool = False):
    """A shipped agent by name or a run folder by path: :class:`TrainedAgent`, or
    :class:`~agents.sign_adaptive.SignAdaptiveAgent` for a lift of a base agent (its config
    names a ``base``). ``trust_pickle``: see :class:`TrainedAgent`."""
    config = ser.read_config(model_dir(name_or_path))
    if "base" in config:
        from agents.sign_adaptive import SignAdaptiveAgent

        agent = SignAdaptiveAgent(name_or_path, trust_pickle=trust_pickle)
        agent.make_env = _agent_make_env.__get__(agent)  # its env_kwargs: any control direction
        return agent
    return TrainedAgent(name_or_path, trust_pickle=trust_pickle)


def load_sb3(name_or_path: str | Path, n_envs: int = 1, seed: int = 0, torch_threads: int | None = 1,
             **overrides):
    """``(model, venv)``: the agent's weights in a real Stable-Baselines3 ``PPO``/``SAC`` model, and
    the SB3 ``VecEnv`` of its training (``RiserSB3VecEnv`` -> ``VecMonitor`` -> ``VecFrameStack`` ->
    ``VecNormalize`` with the frozen statistics, ``training=False``, rewards not normalised; no
    training-only energy shaping), with the training env kwargs updated by ``overrides``.

    The model is ``cls("MlpPolicy", venv, **hyperparams)`` (the run's hyperparameters, CPU) with
    ``model.policy.load_state_dict(...)`` of ``policy.safetensors``, so ``model.predict(obs)`` on
    ``venv``'s observations gives the actions of :func:`load_agent` on the raw ones (tested
    equal). Only plain PPO/SAC agents: a sign-adaptive agent (``ppo_sign``, ``sac_sign``) is not
    one SB3 model (its base, ``ppo_known``/``sac_known``, is). Its optimizer states and a SAC
    replay buffer are not shipped: ``model.learn`` continues from the weights, not the run
    (``riser-gym train --resume`` continues a run).
    """
    import torch
    from safetensors.torch import load

    from agents.train import make_vec_env, split_hyperparams

    folder = model_dir(name_or_path)
    config = ser.read_config(folder)
    if "base" in config:
        raise ValueError(f"agent {os.fspath(name_or_path)!r} is a sign-adaptive lift of {config['base']!r} (a policy "
                         f"plus a sign estimator), not one SB3 model; allowed: a PPO/SAC agent, e.g. "
                         f"load_sb3({config['base']!r}), or load_agent({os.fspath(name_or_path)!r}) for the lift")
    if ser.is_legacy(folder):
        raise ser.legacy_error(folder)
    if not (folder / ser.POLICY_FILE).exists():
        raise FileNotFoundError(f"{folder} has no {ser.POLICY_FILE}")
    if torch_threads:
        torch.set_num_threads(torch_threads)
    hp, _, _, _, _ = split_hyperparams(config["hyperparams"])
    norm_path = folder / ser.NORM_FILE
    norm_state = json.loads(norm_path.read_text()) if norm_path.exists() else None
    venv = make_vec_env(int(n_envs), {**config.get("env_kwargs", {}), **overrides},
                        int(config.get("frame_stack", 1)), None, seed, training=False, norm_state=norm_state)
    cls = ser._algo_classes()[config["algo"]]
    model = cls("MlpPolicy", venv, seed=seed, device="cpu", **hp)
    model.policy.load_state_dict(load((folder / ser.POLICY_FILE).read_bytes()), strict=True)
    model.policy.set_training_mode(False)
    return model, venv
