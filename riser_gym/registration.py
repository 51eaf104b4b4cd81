"""Registration of ``RiserVessel-v0`` (single and vector entry points)."""

from __future__ import annotations

import gymnasium as gym

ENV_ID = "RiserVessel-v0"


def make_env(**kwargs) -> gym.Env:
    """Entry point: the env inside a ``TimeLimit`` of ``episode_seconds / control_period`` steps."""
    from riser_gym.env import RiserVesselEnv

    env = RiserVesselEnv(**kwargs)
    return gym.wrappers.TimeLimit(env, env.config.max_episode_steps)


def register_envs() -> None:
    if ENV_ID in gym.registry:
        return
    gym.register(
        id=ENV_ID,
        entry_point="riser_gym.registration:make_env",
        vector_entry_point="riser_gym.vector:RiserVesselVectorEnv",
    )
