"""riser-gym: a Gymnasium benchmark of boundary control of a 3-D nonlinear riser-vessel system.

``import riser_gym`` registers ``RiserVessel-v0`` (and its vector entry point)::

    import gymnasium as gym
    import riser_gym

    env = gym.make("RiserVessel-v0", scenario="paper")
    venv = gym.make_vec("RiserVessel-v0", num_envs=256)

``riser_gym.evaluate(policy, scenarios=..., seeds=..., compare=("zero", "ftc"))`` runs your own
controller on the benchmark's scenarios beside the shipped ones (:mod:`agents.evaluation`).
"""

from riser_gym.params import (
    ActuatorParams,
    FaultSchedule,
    InvalidArgument,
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
    "LoadParams",
    "NumericsParams",
    "RiserParams",
    "SimulationDiverged",
    "Simulator",
    "TaskSettings",
    "build_config",
    "evaluate",
    "register_envs",
]

register_envs()


def __getattr__(name):
    # riser_gym.evaluate (agents.evaluation.evaluate), imported on first use: the benchmark and
    # the agents behind it stay out of `import riser_gym`
    if name == "evaluate":
        from agents.evaluation import evaluate

        return evaluate
    raise AttributeError(f"module 'riser_gym' has no attribute {name!r}")
