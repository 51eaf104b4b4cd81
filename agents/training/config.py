"""A run's configuration checked before anything is written: the YAMLs of ``agents/configs`` (read
with ``yaml.safe_load``), the algorithm a YAML trains, riser-gym's own keys (``omega_curriculum``,
``wall_budget_s``, ``init_log_std``, the own PPO policies), ``init_from``, and what a run folder
holds (:data:`RUN_OUTPUTS`, deleted first by ``force``)."""

from __future__ import annotations

import inspect
import math
from pathlib import Path

import numpy as np
import yaml

from agents.policy import serialization as ser
from agents.policy.config import (
    ALGOS,
    ASYMMETRIC,
    EQUIVARIANT,
    OWN_PPO_POLICIES,
    RUN_KEYS,
    ZOO_KEYS,
    algo_class,
    privileged_input,
)
from riser_gym.registration import ENV_ID

CONFIG_DIR = Path(__file__).resolve().parent.parent / "configs"


def algo_of(algo: str | None, hp: dict) -> str:
    """The algorithm a YAML trains: ``ppo_lstm`` when its policy is ``MlpLstmPolicy``, ``sac`` for
    ``library: sbx`` without ``algo``, else ``algo`` (default ``ppo``)."""
    policy = hp.get("policy", "MlpPolicy")
    if policy == "MlpLstmPolicy":
        if algo not in (None, "ppo", "ppo_lstm"):
            raise ValueError(f"algo={algo!r} with policy 'MlpLstmPolicy'; allowed: 'ppo' or 'ppo_lstm'")
        return "ppo_lstm"
    if policy in OWN_PPO_POLICIES:
        if algo not in (None, "ppo"):
            raise ValueError(f"algo={algo!r} with policy {policy!r}; allowed: 'ppo'")
        return "ppo"
    if policy != "MlpPolicy":
        allowed = ", ".join(repr(p) for p in ("MlpPolicy", "MlpLstmPolicy", *OWN_PPO_POLICIES))
        raise ValueError(f"policy={policy!r} is not supported; allowed: {allowed}")
    if algo == "ppo_lstm":
        raise ValueError("algo='ppo_lstm' needs policy: 'MlpLstmPolicy' in its YAML")
    if algo is None and hp.get("library") == "sbx":  # SBX trains SAC only
        return "sac"
    return algo or "ppo"


def check_own_policy(hp_raw: dict, env_kwargs: dict) -> None:
    """Refuse the equivariant policy where its symmetry does not hold (no past actions in the
    observation to flip, a fixed direction), the asymmetric one with a privileged actor, and
    either without Gaussian actions."""
    policy = hp_raw.get("policy")
    if policy not in OWN_PPO_POLICIES:
        return
    privileged, acts = bool(hp_raw.get("privileged", False)), env_kwargs.get("include_action")
    if policy == EQUIVARIANT and (privileged or not acts):
        raise ValueError(
            f"policy {EQUIVARIANT!r} with include_action={acts!r}, privileged={privileged!r}; "
            "allowed: include_action=True, privileged=False (it flips the past actions in the "
            "observation)"
        )
    if policy == EQUIVARIANT and env_kwargs.get("omega") is not None:
        raise ValueError(
            f"policy {EQUIVARIANT!r} with omega={env_kwargs['omega']!r}; allowed: omega unset (the "
            "symmetry is that of a direction drawn at random)"
        )
    if policy == ASYMMETRIC and privileged:
        raise ValueError(
            f"policy {ASYMMETRIC!r} with privileged=True; allowed: privileged unset (its critic "
            "gets the privileged observation by itself, its actor never does)"
        )
    if hp_raw.get("use_sde"):
        raise ValueError(f"policy {policy!r} with use_sde=True; allowed: False (Gaussian actions)")


def check_omega_curriculum(hp_raw: dict, env_kwargs: dict) -> tuple[float, float, float] | None:
    """The YAML's ``omega_curriculum: [p_start, p_end, fraction]`` (None: unset), refused unless
    both probabilities are in [0, 1], the fraction in (0, 1] and the training env draws omega."""
    from riser_gym.scenarios import build_config

    v = hp_raw.get("omega_curriculum")
    if v is None:
        return None
    ok = isinstance(v, (list, tuple)) and len(v) == 3
    ok = ok and all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in v)
    if not ok or not (0 <= v[0] <= 1 and 0 <= v[1] <= 1 and 0 < v[2] <= 1):
        raise ValueError(
            f"omega_curriculum={v!r}; allowed: [p_start, p_end, fraction], the probability that a "
            "drawn sign is -1 going linearly from p_start to p_end (both in [0, 1]) over the "
            "first fraction (in (0, 1]) of the run's steps"
        )
    if build_config(**env_kwargs).actuators.omega is not None:
        raise ValueError(
            f"omega_curriculum={v!r} with a fixed omega in env_kwargs={env_kwargs!r}; allowed: an "
            "env that draws omega at reset (e.g. scenario 'paper', omega unset)"
        )
    return float(v[0]), float(v[1]), float(v[2])


def curriculum_prob(curriculum: tuple[float, float, float], t: int, total: int) -> float:
    """P(omega_d = -1) of ``omega_curriculum`` after ``t`` of ``total`` steps."""
    p0, p1, frac = curriculum
    return p0 + (p1 - p0) * min(1.0, t / (frac * total))


def set_omega_negative_prob(venv, p: float) -> None:
    """Make the episodes that the batched env under the SB3 ``venv`` draws from now on have
    P(omega_d = -1) = ``p`` (the running episodes keep theirs)."""
    import dataclasses

    vec = venv.unwrapped.venv  # RiserSB3VecEnv -> RiserVesselVectorEnv
    act = vec.config.actuators.replace(omega_negative_prob=float(p))
    vec.config = dataclasses.replace(vec.config, actuators=act)


def checked_budget(budget_s) -> float | None:
    """``budget_s`` as seconds (None: no wall budget); refused unless finite and > 0."""
    if budget_s is None:
        return None
    budget_s = float(budget_s)
    if not (np.isfinite(budget_s) and budget_s > 0):
        raise ValueError(f"budget_s={budget_s!r}; allowed: a number of seconds > 0")
    return budget_s


def checked_shaping(coef) -> float:
    """The energy-shaping coefficient (``energy_shaping`` of the YAML, else of
    ``agents/configs/env.yml``); refused unless a finite number >= 0."""
    try:
        coef = float(coef)
    except (TypeError, ValueError):
        coef = math.nan
    if not (np.isfinite(coef) and coef >= 0):
        raise ValueError(f"energy_shaping={coef!r}; allowed: a finite number >= 0 (0: no shaping)")
    return coef


def check_stack(hp_raw: dict) -> str:
    """The YAML's ``stack`` (:data:`agents.policy.stack.STACKS`; ``sb3`` unless given)."""
    from agents.policy.stack import STACKS

    stack = hp_raw.get("stack", "sb3")
    if stack not in STACKS:
        raise ValueError(f"stack={stack!r}; allowed: {', '.join(map(repr, STACKS))}")
    return stack


def check_hyperparams(algo: str, hp_raw: dict, path) -> None:
    """Refuse a YAML key that ``algo``'s constructor does not take (a SAC YAML run as PPO, a typo)."""

    accepted = set(inspect.signature(algo_class(algo).__init__).parameters)
    zoo = set(ZOO_KEYS)
    bad = sorted(k for k in hp_raw if k not in accepted | zoo | set(RUN_KEYS))
    if bad:
        others = [
            a
            for a in ALGOS
            if a != algo and all(k in inspect.signature(algo_class(a).__init__).parameters for k in bad)
        ]
        hint = f"; it looks like a {others[0]} YAML: pass --algo {others[0]}" if others else ""
        public = sorted(k for k in accepted - {"self", "policy", "env"} if not k.startswith("_"))
        raise ValueError(
            f"{path}: {bad} are not {algo} hyperparameters; allowed: {public} "
            f"and {sorted(zoo | set(RUN_KEYS))}{hint}"
        )


def load_hyperparams(algo: str, path: str | Path | None = None) -> dict:
    """The rl-zoo3 hyperparameters of ``algo`` for RiserVessel-v0."""
    path = Path(path) if path else CONFIG_DIR / f"{algo}.yml"
    with open(path) as f:
        conf = yaml.safe_load(f)
    if ENV_ID not in conf:
        raise ValueError(f"{path} has no {ENV_ID!r} section; found {sorted(conf)}")
    return dict(conf[ENV_ID])


def load_env_kwargs(path: str | Path | None = None) -> dict:
    path = Path(path) if path else CONFIG_DIR / "env.yml"
    with open(path) as f:
        return dict(yaml.safe_load(f).get("env_kwargs", {}))


def load_training_options(path: str | Path | None = None) -> dict:
    path = Path(path) if path else CONFIG_DIR / "env.yml"
    with open(path) as f:
        return dict(yaml.safe_load(f).get("training", {}))


def check_init_from(folder, algo: str, hp_raw: dict, env_kwargs: dict) -> dict:
    """What a new run started from the saved agent ``folder`` records (``config.json["init_from"]``),
    after checking that the agent's weights fit the run: the same algorithm, policy, network
    (``policy_kwargs``), frame stack, observation settings and normalisation."""
    from agents.policy.vec_env import PRIVILEGED_LAYOUT, privileged_layout

    folder = Path(folder)
    if not (folder / ser.CONFIG_FILE).is_file() or not (folder / ser.POLICY_FILE).is_file():
        raise ValueError(
            f"init_from={str(folder)!r} holds no {ser.POLICY_FILE} and {ser.CONFIG_FILE}; allowed: a run "
            "folder of riser-gym train (its final agent) or its best/"
        )
    src = ser.read_config(folder)
    if src.get("recipe") or "hyperparams" not in src:
        raise ValueError(
            f"init_from={str(folder)!r} is not a riser-gym train run (a student or sign agent); "
            "allowed: a run folder of riser-gym train or its best/"
        )
    theirs = src["hyperparams"]
    given = {
        "algo": (algo, src["algo"]),
        "policy": (hp_raw.get("policy", "MlpPolicy"), theirs.get("policy", "MlpPolicy")),
        "policy_kwargs": (hp_raw.get("policy_kwargs"), theirs.get("policy_kwargs")),
        "frame_stack": (hp_raw.get("frame_stack", 1), theirs.get("frame_stack", 1)),
        "normalize": (hp_raw.get("normalize"), theirs.get("normalize")),
        "privileged": (bool(hp_raw.get("privileged", False)), bool(src.get("privileged", False))),
        "privileged_features": (
            PRIVILEGED_LAYOUT if privileged_input(hp_raw) else None,
            privileged_layout(src) if privileged_input(theirs) else None,
        ),
        "include_action": (
            bool(env_kwargs.get("include_action")),
            bool(src["env_kwargs"].get("include_action")),
        ),
    }
    for name, (mine, its) in given.items():
        if mine != its:
            raise ValueError(
                f"init_from={str(folder)!r}: its {name} is {its!r}, this run's {mine!r}; allowed: an "
                "agent whose weights fit this run (the same algorithm, policy, network, frame stack, "
                "observation and normalisation)"
            )
    return {
        "run": str(folder),
        "timesteps": int(src["timesteps"]),
        "train_time_s": float(src.get("train_time_s", src["wall_time_s"])),
        "env_kwargs": src["env_kwargs"],
    }


def check_init_log_std(algo: str, hp_raw: dict, init_from) -> None:
    """Refuse ``init_log_std`` (None: unset) without ``init_from``, outside [-5, 1], or for a policy
    without a state-independent log std (SAC, gSDE)."""
    v = hp_raw.get("init_log_std")
    if v is None:
        return
    if init_from is None:
        raise ValueError(
            f"init_log_std={v!r} without init_from; allowed: init_log_std only in a run started "
            "with --init-from (it resets the loaded agent's action noise)"
        )
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not -5.0 <= float(v) <= 1.0:
        raise ValueError(f"init_log_std={v!r}; allowed: a number in [-5, 1] (log of the action std)")
    if algo == "sac" or hp_raw.get("use_sde"):
        raise ValueError(
            f"init_log_std={v!r} with algo={algo!r}, use_sde={bool(hp_raw.get('use_sde'))!r}; "
            "allowed: a PPO policy without gSDE (a state-independent log std)"
        )


# what a run writes (deleted first by force=True); legacy pickles too
RUN_OUTPUTS = (
    ser.POLICY_FILE,
    ser.NORM_FILE,
    ser.CONFIG_FILE,
    ser.STATE_FILE,
    ser.BUFFER_FILE,
    ser.SBX_STATE_FILE,
    "best",
    "checkpoints",
    "monitor.csv",
    "evaluations.npz",
    "curve.png",
    "model.zip",
    "vecnormalize.pkl",
    ".*.tmp-*",
    ".*.old-*",
    ".*.tmp",
    ".buffer.*",
)


DEFAULTS = {"eval_freq": 50_000, "eval_episodes": 2, "checkpoint_freq": 200_000}


# new runs evaluate the same episodes every time (eval env reseeded); runs without the key did not
EVAL_RESEED = True
