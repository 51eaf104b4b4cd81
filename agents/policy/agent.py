"""A trained PPO/SAC agent behind the same ``predict``/``reset`` interface as the baselines.

A run folder (``agents/models/<name>`` or a ``riser-gym train`` output) holds ``policy.safetensors``,
``normalization.json`` and ``config.json`` (:mod:`agents.policy.serialization`). :class:`TrainedAgent`
rebuilds the observation pipeline of training (frame stacking, frozen normalisation) for plain
single-env or batched observations.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from agents.policy import serialization as ser
from agents.policy.config import library_of
from riser_gym.policy import BatchedPolicy

MODELS_DIR = Path(__file__).resolve().parent.parent / "models"
# ppo_known, sac_known: trained with omega = +1 known; ppo_sign, sac_sign: those lifted to any sign
# by a learned sign estimator (agents/policy/sign_lift.py); sac_sign_sbx: the same lift of a known-direction
# SAC trained with SBX; ppo_lstm (RecurrentPPO, needs sb3-contrib)
# and ppo_student (distilled from a privileged teacher, agents/training/distill.py): end to end; ppo_rma: a
# privileged teacher run on a learned sign estimate in omega's place (RMA's second phase)
SHIPPED = (
    "ppo",
    "sac",
    "ppo_known",
    "sac_known",
    "ppo_sign",
    "sac_sign",
    "sac_sign_sbx",
    "ppo_lstm",
    "ppo_student",
    "ppo_rma",
    "ppo_rma_fast",
)


def agent_name(config: dict, kind: str = "") -> str:
    """An agent's name from its run's ``config.json``: the algorithm, ``kind`` (``"_sign"``) and the
    learning library where it is not SB3 (``sac_sign_sbx``)."""
    library = library_of(config.get("hyperparams") or {})
    return f"{config['algo']}{kind}" + ("" if library == "sb3" else f"_{library}")


def is_path(name_or_path: str | Path) -> bool:
    """Whether ``name_or_path`` is written as a path (a separator, or a leading '.' or '~')."""
    s = os.fspath(name_or_path)
    return os.sep in s or "/" in s or (os.altsep is not None and os.altsep in s) or s.startswith((".", "~"))


def _baselines() -> set[str]:
    from baselines.controllers import BASELINE_NAMES

    return set(BASELINE_NAMES)


def model_dir(name_or_path: str | Path) -> Path:
    """The folder of a shipped agent's name, or of a run folder given as a path."""
    import difflib

    if not isinstance(name_or_path, (str, os.PathLike)):
        raise TypeError(
            f"agent {name_or_path!r} is a {type(name_or_path).__name__}; allowed: a shipped agent's "
            f"name ({', '.join(SHIPPED)}) or a run folder's path"
        )
    s = os.fspath(name_or_path)
    if s in SHIPPED:
        return MODELS_DIR / s
    if is_path(s):
        p = Path(s).expanduser()
        if not p.is_dir():
            raise ValueError(f"agent {s!r}: no such run folder (relative to {Path.cwd()})")
        return p
    if s and (MODELS_DIR / s).is_dir():  # a seed or base folder of a shipped agent
        hint = f"the folder {s!r} of agents/models loads by its path: {str(MODELS_DIR / s)!r}"
    elif s and Path(s).is_dir():
        hint = f"to load the run folder {s!r} here, pass it as a path: ./{s}"
    else:
        close = difflib.get_close_matches(s.lower(), SHIPPED, n=1)
        hint = (
            f"did you mean {close[0]!r}? " if close else ""
        ) + "to load a run folder, pass its path (e.g. ./runs/ppo)"
    raise ValueError(f"agent {s!r} is not a shipped model (allowed: {list(SHIPPED)}); {hint}")


def make_env(env_kwargs: dict, **overrides):
    """``gym.make("RiserVessel-v0", **{**env_kwargs, **overrides})``."""
    import gymnasium as gym

    import riser_gym  # noqa: F401  (registers the env)

    return gym.make("RiserVessel-v0", **{**env_kwargs, **overrides})


def agent_make_env(self, **overrides):
    """The plain env this agent was trained on: ``gym.make("RiserVessel-v0", **{**self.env_kwargs,
    **overrides})`` (e.g. ``scenario="sign_flip"``, ``episode_seconds=30``). The frame stack and
    the frozen observation normalisation are inside the agent, so the env has no wrappers."""
    return make_env(self.env_kwargs, **overrides)


class TrainedAgent(BatchedPolicy):
    """A saved PPO/SAC policy with its frame stack and observation normalisation.

    ``trust_pickle=True`` also loads a legacy pickle-based folder (model.zip, vecnormalize.pkl):
    unpickling can run code from that folder.
    """

    def __init__(self, run: str | Path, trust_pickle: bool = False):
        self.run = model_dir(run)
        self.config = ser.read_config(self.run)
        if ser.is_legacy(self.run):
            model, self.norm = ser.load_legacy(self.run, trust_pickle=trust_pickle, config=self.config)
            self.policy = model.policy
            self.policy.set_training_mode(False)
        else:
            self.policy, self.norm = ser.load_policy(self.run, self.config)
        from agents.policy.asymmetric import is_asymmetric
        from agents.policy.vec_env import plain_size

        self.n_stack = int(self.config.get("frame_stack", 1))
        self.frame_dim = int(self.policy.observation_space.shape[0]) // self.n_stack
        # an asymmetric actor-critic acts on the plain observation: its privileged entries,
        # which only the critic reads, are zeros here (agents.policy.asymmetric)
        self.obs_dim = plain_size(self.frame_dim) if is_asymmetric(self.config) else self.frame_dim
        self.env_kwargs = dict(self.config.get("env_kwargs", {}))
        self.name = agent_name(self.config)  # "sac_sbx" for an SBX run
        self.recurrent = self.config["algo"] == "ppo_lstm"  # LSTM state per env, reset at episode starts
        self.reset()

    make_env = agent_make_env
    obs_dtype = np.float32

    def _check(self, batch):
        if batch.shape[1] != self.obs_dim:
            raise ValueError(
                f"observation has {batch.shape[1]} values; this agent was trained on "
                f"{self.obs_dim} (env kwargs {self.env_kwargs})"
            )

    def _begin(self, n: int):
        self._stack = np.zeros((n, self.frame_dim * self.n_stack), np.float32)
        self._lstm = None

    def _act(self, batch, start, deterministic):
        self._stack[start] = 0.0
        d, last = self.frame_dim, self._stack.shape[1] - self.frame_dim
        self._stack[:, :-d] = self._stack[:, d:]  # the newest frame's privileged tail stays 0
        self._stack[:, last : last + self.obs_dim] = batch
        x = self.norm.normalize_obs(self._stack.copy()) if self.norm is not None else self._stack
        if self.recurrent:
            actions, self._lstm = self.policy.predict(
                np.array(x),
                state=self._lstm,
                episode_start=np.asarray(start, bool),
                deterministic=deterministic,
            )
            return actions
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


def limit_torch_threads(n: int = 1) -> None:
    """Run torch on ``n`` threads (the benchmark's workers, training and the CLI call it: the
    agents' small MLPs only lose by more threads, and the results depend on the thread count)."""
    import torch

    torch.set_num_threads(n)
