"""Trained PPO/SAC agents for ``RiserVessel-v0`` (needs the ``[rl]`` extra), the standard way.

Shipped agents (``agents/models/<name>``, each with a ``MODEL_CARD.md``): ``ppo``, ``sac``
(trained on the ``paper`` scenario, control direction drawn per episode), ``ppo_known``,
``sac_known`` (direction omega = +1 known), ``ppo_sign``, ``sac_sign`` (those lifted to any
direction by a learned sign estimator), ``sac_sign_sbx`` (the same lift of a known-direction SAC
trained with SBX), ``ppo_lstm`` (RecurrentPPO, needs sb3-contrib) and
``ppo_student`` (distilled from a teacher that saw omega in training; ``agents/training/distill.py``) and
``ppo_rma`` (a teacher that saw omega in training, run on a learned estimate of it). A run
folder of ``riser-gym train`` loads by path (``"./runs/ppo"``). Nothing in a folder runs code when it is loaded (safetensors + JSON).

One line, the recommended route::

    import agents

    policy = agents.load("ppo_sign")            # predict(obs, state, episode_start, deterministic) / reset()
    env = policy.make_env(episode_seconds=30)   # the env it was trained on, with your overrides
    obs, info = env.reset(seed=0)
    action, _ = policy.predict(obs)

Every shipped agent was trained with ``include_action=True`` (the last action appended to the
observation: 15 values) and frozen observation normalisation; their memory is an 8-frame stack
(``ppo_student``: 16 frames, ``ppo_lstm``: an LSTM). The policy object
keeps the frame stack and the normalisation itself, so its env is the plain env with the training
keyword arguments (``policy.env_kwargs``); ``make_env`` builds it.

Plain Stable-Baselines3, for SB3 code (``model.predict``, callbacks, ``model.learn`` to fine-tune)::

    model, venv = agents.load_sb3("ppo")        # stable_baselines3.PPO, and its VecEnv
    obs = venv.reset()                          # stacked and normalised, as in training
    action, _ = model.predict(obs, deterministic=True)

``venv`` has the training wrappers (``VecFrameStack`` + ``VecNormalize`` with the frozen
statistics); on the same episode the actions equal ``agents.load("ppo").predict``'s. The old
``PPO.load("agents/models/ppo/model.zip")`` is gone: models are no longer pickles.
"""

from __future__ import annotations

import importlib
import importlib.abc
import importlib.util
import sys
import warnings

__all__ = ["evaluate", "load", "load_sb3"]

#: module paths of earlier releases -> their home now (a thin alias with a DeprecationWarning)
MOVED = {
    "agents.serialization": "agents.policy.serialization",
    "agents.trained": "agents.policy.agent",
    "agents.policies": "agents.policy.loading",
    "agents.equivariant": "agents.policy.equivariant",
    "agents.asymmetric": "agents.policy.asymmetric",
    "agents.vec_adapter": "agents.policy.vec_env",
    "agents.sign_adaptive": "agents.policy.sign_lift",
    "agents.sbx_sac": "agents.training.sbx",
    "agents.train": "agents.training.train",
    "agents.distill": "agents.training.distill",
    "agents.benchmark": "agents.bench.benchmark",
    "agents.benchmark_figures": "agents.bench.figures",
    "agents.jobs": "agents.bench.jobs",
    "agents.labels": "agents.bench.registry",
    "agents.tables": "agents.bench.tables",
    "agents.statistics": "agents.bench.statistics",
    "agents.events": "agents.bench.events",
    "agents.ray_backend": "agents.bench.ray_backend",
    "agents.evaluation": "agents.bench.evaluation",
    "agents.sweep": "agents.studies.sweep",
    "agents.multiseed": "agents.studies.multiseed",
    "agents.seed_spread": "agents.studies.seed_spread",
    "agents.dataset": "agents.studies.dataset",
}


class _MovedModules(importlib.abc.MetaPathFinder, importlib.abc.Loader):
    """``import agents.benchmark`` gives ``agents.bench.benchmark`` itself, with a DeprecationWarning
    naming the new home (CHANGELOG.md lists every move)."""

    def find_spec(self, name, path=None, target=None):
        return importlib.util.spec_from_loader(name, self) if name in MOVED else None

    def create_module(self, spec):
        warnings.warn(
            f"{spec.name} moved to {MOVED[spec.name]}; import it from there", DeprecationWarning, stacklevel=2
        )
        return importlib.import_module(MOVED[spec.name])

    def exec_module(self, module) -> None:
        pass


if not any(isinstance(f, _MovedModules) for f in sys.meta_path):
    sys.meta_path.append(_MovedModules())


def load(name_or_path, trust_pickle: bool = False):
    """A trained agent with ``predict``/``reset`` (as the baselines) and ``make_env(**overrides)``.

    ``name_or_path``: a shipped name (:data:`agents.policy.loading.SHIPPED`; always the shipped model) or a run folder
    written as a path (``./my_run``, ``runs/ppo``). Returns an :class:`agents.policy.loading.TrainedAgent`
    or, for a sign-adaptive lift, an :class:`agents.policy.sign_lift.SignAdaptiveAgent`. Its
    ``predict`` takes the raw observation of the env (one, shape (15,), or a batch (n, 15)) and
    does the frame stacking and the frozen normalisation of training itself;
    ``make_env(**overrides)`` is ``gym.make("RiserVessel-v0", **{**policy.env_kwargs, **overrides})``,
    the plain env it was trained on (no wrappers needed). ``trust_pickle=True`` also loads a legacy
    pickle folder (``model.zip``): unpickling can run code from it.
    """
    from agents.policy.loading import load_agent

    return load_agent(name_or_path, trust_pickle=trust_pickle)


def evaluate(policy, **kwargs):
    """Your controller on the benchmark's scenarios beside the shipped ones: see
    :func:`agents.bench.evaluation.evaluate` (the same arguments)."""
    from agents.bench.evaluation import evaluate as _evaluate

    return _evaluate(policy, **kwargs)


def load_sb3(name_or_path, n_envs: int = 1, seed: int = 0, **env_overrides):
    """``(model, venv)``: a real ``stable_baselines3`` ``PPO``/``SAC`` with the agent's weights and
    the SB3 ``VecEnv`` of its training (``n_envs`` envs, frame stack and frozen normalisation;
    ``env_overrides`` update the training env kwargs, e.g. ``episode_seconds=30``).
    ``model.predict(obs)`` takes ``venv``'s observations. See :func:`agents.policy.loading.load_sb3`."""
    from agents.policy.loading import load_sb3 as _load_sb3

    return _load_sb3(name_or_path, n_envs=n_envs, seed=seed, **env_overrides)
