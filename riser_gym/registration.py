"""Registration of ``RiserVessel-v0`` (single and vector entry points)."""

from __future__ import annotations

import gymnasium as gym

ENV_ID = "RiserVessel-v0"


def make_env(**kwargs) -> gym.Env:
    """Entry point: the env, which truncates its episodes itself after ``episode_seconds``.

    The registered spec has ``max_episode_steps=None`` because the length depends on the
    keyword arguments (``episode_seconds / control_period`` steps); a made env's ``spec`` reports
    it. ``gym.make(..., max_episode_steps=K)`` adds Gymnasium's ``TimeLimit``, which can only
    end episodes earlier; pass ``episode_seconds`` for longer ones.
    """
    from riser_gym.env import RiserVesselEnv

    return RiserVesselEnv(**kwargs)


def register_envs() -> None:
    if ENV_ID in gym.registry:
        return
    gym.register(
        id=ENV_ID,
        entry_point="riser_gym.registration:make_env",
        vector_entry_point="riser_gym.vector:RiserVesselVectorEnv",
    )
