"""Loading trained agents: :func:`load_agent` (a :class:`~agents.policy.agent.TrainedAgent` or a
sign-adaptive lift), :func:`is_agent`, and :func:`load_sb3` (a plain Stable-Baselines3 model).
"""

from __future__ import annotations

import os
from pathlib import Path

from agents.policy import serialization as ser
from agents.policy.agent import (  # noqa: F401  (re-exported: the names callers use)
    MODELS_DIR,
    SHIPPED,
    TrainedAgent,
    _baselines,
    agent_make_env,
    is_path,
    limit_torch_threads,
    make_env,
    model_dir,
)
from agents.policy.sign_lift import SignAdaptiveAgent, resolve_ref


def is_agent(name_or_path: str | Path) -> bool:
    """False for a baseline controller's name; True for anything else (a shipped agent, a run
    folder path, or a bare name that :func:`load_agent` rejects with a hint)."""
    s = os.fspath(name_or_path)
    return s in SHIPPED or is_path(s) or s not in _baselines()


def load_agent(name_or_path: str | Path, trust_pickle: bool = False):
    """A shipped agent by name or a run folder by path: :class:`TrainedAgent`, or
    :class:`~agents.policy.sign_lift.SignAdaptiveAgent` for a lift of a base agent (its config
    names a ``base``). ``trust_pickle``: see :class:`TrainedAgent`."""
    config = ser.read_config(model_dir(name_or_path))
    if "base" in config:
        agent = SignAdaptiveAgent(name_or_path, trust_pickle=trust_pickle)
        agent.make_env = agent_make_env.__get__(agent)  # its env_kwargs: any control direction
        return agent
    return TrainedAgent(name_or_path, trust_pickle=trust_pickle)


def load_sb3(name_or_path: str | Path, n_envs: int = 1, seed: int = 0, **overrides):
    """``(model, venv)``: the agent's weights in a real Stable-Baselines3 ``PPO``/``SAC`` model, and
    the SB3 ``VecEnv`` of its training (``RiserSB3VecEnv`` -> ``VecMonitor`` -> ``VecFrameStack`` ->
    ``VecNormalize`` with the frozen statistics, ``training=False``, rewards not normalised; no
    training-only energy shaping; a privileged teacher's or an asymmetric actor-critic's with its
    ``PrivilegedObs``), with the training env kwargs updated by ``overrides``.

    The model is ``cls(policy, venv, **hyperparams)`` (the run's policy class and hyperparameters, CPU) with
    ``model.policy.load_state_dict(...)`` of ``policy.safetensors``, so ``model.predict(obs)`` on
    ``venv``'s observations gives the actions of :func:`load_agent` on the raw ones (tested
    equal). Only plain PPO/SAC agents: a sign-adaptive agent (``ppo_sign``, ``sac_sign``,
    ``sac_sign_sbx``, ``ppo_rma``) is not one SB3 model (its base, ``ppo_known``/``sac_known``,
    ``agents/models/sac_known_sbx_seed2`` or the teacher, is).
    Its optimizer states and a SAC replay buffer are not shipped: ``model.learn`` continues from the weights, not the run
    (``riser-gym train --resume`` continues a run).
    """
    from agents.policy.asymmetric import check_saved_actor_index, is_asymmetric
    from agents.policy.config import split_hyperparams
    from agents.policy.stack import make_vec_env
    from agents.policy.vec_env import privileged_layout

    folder = model_dir(name_or_path)
    config = ser.read_config(folder)
    if "base" in config:
        base = resolve_ref(folder, config["base"])
        raise ValueError(
            f"agent {os.fspath(name_or_path)!r} is a sign-adaptive agent on {base!r} (a policy "
            f"plus a sign estimator), not one SB3 model; allowed: a PPO/SAC agent, e.g. "
            f"load_sb3({base!r}), or agents.load({os.fspath(name_or_path)!r}) for the agent"
        )
    if ser.is_legacy(folder):
        raise ser.legacy_error(folder)
    if not (folder / ser.POLICY_FILE).exists():
        raise FileNotFoundError(f"{folder} has no {ser.POLICY_FILE}")
    hp, _, _, _, _ = split_hyperparams(config["hyperparams"])
    norm_path = folder / ser.NORM_FILE
    norm_state = ser.read_json(norm_path) if norm_path.exists() or norm_path.is_symlink() else None
    venv = make_vec_env(
        int(n_envs),
        {**config.get("env_kwargs", {}), **overrides},
        int(config.get("frame_stack", 1)),
        None,
        seed,
        training=False,
        norm_state=norm_state,
        privileged=bool(config.get("privileged", False)) or is_asymmetric(config),
        privileged_layout=privileged_layout(config),  # used only for a privileged input
    )
    cls = ser._algo_classes()[config["algo"]]
    policy = ser.policy_class(config["policy"])
    from agents.policy.equivariant import SignEquivariantPolicy, check_saved_flip_index

    saved = config["policy"]["kwargs"]
    if issubclass(policy, SignEquivariantPolicy):  # built with its flip_index
        check_saved_flip_index(config)
        hp["policy_kwargs"] = {**hp.get("policy_kwargs", {}), "flip_index": saved.get("flip_index")}
    if is_asymmetric(config):  # built with its actor_index
        check_saved_actor_index(config)
        hp["policy_kwargs"] = {**hp.get("policy_kwargs", {}), "actor_index": saved.get("actor_index")}
    ser.check_policy_size(config["policy"])
    model = cls(policy, venv, seed=seed, device="cpu", **hp)
    ser.load_tensors(folder / ser.POLICY_FILE, model.policy)
    model.policy.set_training_mode(False)
    return model, venv
