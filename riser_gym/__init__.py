"""riser-gym: a Gymnasium benchmark of boundary control of a 3-D nonlinear riser-vessel system.

``import riser_gym`` registers ``RiserVessel-v0`` (and its vector entry point)::

    import gymnasium as gym
    import riser_gym

    env = gym.make("RiserVessel-v0", scenario="paper")
    venv = gym.make_vec("RiserVessel-v0", num_envs=256)

The env imports neither ``baselines`` nor ``agents``: your own controller is run on the benchmark's
scenarios beside the shipped ones by ``agents.evaluate`` (``pip install -e ".[rl]"``).
"""

from riser_gym.errors import InvalidArgument, MissingExtra
from riser_gym.params import (
    ActuatorParams,
    FaultSchedule,
    LoadParams,
    NumericsParams,
    RiserParams,
    TaskSettings,
)
from riser_gym.registration import ENV_ID, register_envs
from riser_gym.scenarios import SCENARIOS, build_config
from riser_gym.simulator import SimulationDiverged, Simulator

__version__ = "0.1.0"

__all__ = [
    "ENV_ID",
    "SCENARIOS",
    "ActuatorParams",
    "FaultSchedule",
    "InvalidArgument",
    "MissingExtra",
    "LoadParams",
    "NumericsParams",
    "RiserParams",
    "SimulationDiverged",
    "Simulator",
    "TaskSettings",
    "build_config",
    "register_envs",
]

register_envs()


def __getattr__(name):
    if name == "evaluate":  # moved up, out of the env: riser_gym imports no agents
        raise AttributeError(
            "riser_gym.evaluate moved to agents.evaluate (the benchmark harness is above the env): "
            "import agents; agents.evaluate(policy, ...)"
        )
    raise AttributeError(f"module 'riser_gym' has no attribute {name!r}")
