"""The benchmark's controllers: the default list, display names, and the one place that turns a
controller name into the policy of an episode (:func:`policy_for`), with the nominal plant a
design sees (:func:`nominal_kwargs`).

A name is a baseline (:data:`BASELINES`), a shipped agent (:data:`agents.policy.agent.SHIPPED`), a
run folder given as a path, or ``module:attr`` (the user's own controller, imported).
"""

from __future__ import annotations

import difflib
import functools
from pathlib import Path

from agents.policy.agent import SHIPPED
from baselines.controllers import BASELINE_NAMES as BASELINES

#: what ``riser-gym benchmark`` runs by default: the baselines, then the shipped agents
DEFAULT_CONTROLLERS = (
    "zero",
    "pd",
    "ftc",
    "ftc-realistic",
    "ppo",
    "sac",
    "ppo_sign",
    "sac_sign",
    "sac_sign_sbx",
    "ppo_known",
    "sac_known",
    "ppo_lstm",
    "ppo_student",
    "ppo_rma",
    "ppo_rma_fast",
)
LABELS = {
    "zero": "ZeroControl",
    "pd": "BoundaryPD",
    "ftc": "AdaptiveFTC (tuned)",
    "ftc-realistic": "AdaptiveFTC (re-tuned, realistic riser)",
    "ppo": "PPO",
    "sac": "SAC",
    "ppo_sign": "PPO + learned sign estimator",
    "sac_sign": "SAC + learned sign estimator",
    "sac_sign_sbx": "SAC (SBX) + learned sign estimator",
    "ppo_known": "PPO, omega=+1 known (ablation)",
    "sac_known": "SAC, omega=+1 known (ablation)",
    "ppo_lstm": "RecurrentPPO (LSTM)",
    "ppo_student": "PPO student of a privileged teacher",
    "ppo_rma": "Privileged PPO teacher on a learned sign estimate (RMA)",
    "ppo_rma_fast": "RMA, massively parallel teacher (1024 envs)",
}


def nominal_kwargs(kw: dict) -> dict:
    """The env keywords of the plant a design knows for the episode env ``kw``: the scenario without
    its plant modifiers (``~exact``, ``~morison``, ``~realistic``, ``~rand``) and without the
    held-out tension ``T``, vessel mass ``M`` and randomisation: held-out physics stays unknown."""
    from riser_gym.scenarios import split_scenario

    nominal = {k: v for k, v in kw.items() if k not in ("T", "M", "randomize")}
    nominal["scenario"] = split_scenario(kw["scenario"])[0]
    return nominal


def nominal_plant(kw: dict):
    """:class:`baselines.controllers.PlantInfo` of :func:`nominal_kwargs` (``kw``)."""
    import gymnasium as gym

    import riser_gym  # noqa: F401  (registers the env)
    from baselines.controllers import PlantInfo

    return PlantInfo.from_env(gym.make("RiserVessel-v0", **nominal_kwargs(kw)))


#: the observation keywords of a trained agent's env that the benchmark's env takes over for it
#: (they add observation values and leave the plant as it is)
AGENT_OBSERVATION_KWARGS = ("observe_limits",)


@functools.cache
def observation_kwargs(controller: str) -> dict:
    """The :data:`AGENT_OBSERVATION_KWARGS` a trained agent was trained with (``{}`` for a
    baseline, an import path or an agent without them)."""
    from agents.policy import serialization as ser
    from agents.policy.agent import is_path, model_dir
    from riser_gym.policy import is_import_path

    if controller in BASELINES or is_import_path(controller):
        return {}
    if controller not in SHIPPED and not (is_path(controller) and Path(controller).expanduser().is_dir()):
        return {}  # a label of the user's policy object (``run_batch(jobs, policy=...)``)
    ekw = ser.read_config(model_dir(controller)).get("env_kwargs", {})
    return {k: ekw[k] for k in AGENT_OBSERVATION_KWARGS if ekw.get(k)}


@functools.cache
def trained_agent(name: str):
    """A trained agent, loaded once per process (one torch thread: small MLPs only lose by more),
    with fixed-order inference (:mod:`agents.policy.fixed_order`: its action for an observation
    does not depend on the batch it came in, so batched and one-episode rows are equal)."""
    from agents.policy.fixed_order import FixedOrderPolicy
    from agents.policy.loading import limit_torch_threads, load_agent

    limit_torch_threads()
    return FixedOrderPolicy(load_agent(name))


def policy_for(name: str, env, kw: dict, policy=None):
    """The policy of one episode of controller ``name`` on ``env`` (made from keywords ``kw``).

    ``policy`` (a controller or a factory, :mod:`riser_gym.policy`) replaces the one ``name``
    names; a ``module:attr`` name is imported (once per process). A baseline or a factory is built
    per episode for the nominal plant (:func:`nominal_plant`); a trained agent is loaded once per
    process."""
    from baselines.controllers import make_controller
    from riser_gym.policy import import_object, is_import_path, make_policy

    if policy is None and is_import_path(name):
        policy = import_object(name)
    if policy is not None:
        return make_policy(policy, lambda: nominal_plant(kw), what=repr(name))
    if name in BASELINES:
        ctrl = make_controller(name, env)
        ctrl.plant = nominal_plant(kw)
        return ctrl
    return trained_agent(name)


def unknown_name_hint(name: str) -> str:
    """``; did you mean 'x'?`` for a near miss among the baselines and shipped agents, else ''."""
    close = difflib.get_close_matches(name, [*BASELINES, *SHIPPED], n=1, cutoff=0.75)
    return f"; did you mean {close[0]!r}?" if close else ""


@functools.cache
def import_label(path: str) -> str:
    """The label of a controller given by import path: its ``name``, else the path; a name that
    reads as a shipped controller's (``PPO``) gets the path too (``PPO (mypkg.mod:model)``)."""
    from riser_gym.policy import label_of, load_controller

    name = label_of(load_controller(path), path)
    taken = {n.casefold() for n in (*LABELS, *LABELS.values())}
    return f"{name} ({path})" if name != path and name.casefold() in taken else name


def label(controller: str, labels: dict | None = None) -> str:
    """Display name: ``labels``, else a checked import path's (its ``name`` or the path), else LABELS."""
    from riser_gym.policy import is_import_path

    if labels and labels.get(controller):
        return labels[controller]
    return import_label(controller) if is_import_path(controller) else LABELS.get(controller, controller)
