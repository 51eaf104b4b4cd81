"""What a run's hyperparameters mean: the algorithms, the rl-zoo3 keys and riser-gym's own, the
``policy_kwargs`` string parsed without running code, schedules and the split into the algorithm's
keyword arguments. Read by training and by loading alike (a saved ``config.json`` holds them)."""

from __future__ import annotations

import ast
import importlib

import numpy as np

from agents.policy.serialization import ACTIVATIONS, activation
from riser_gym.errors import MissingExtra

# algorithm name -> (module, class); ppo_lstm needs sb3-contrib
ALGOS = {
    "ppo": ("stable_baselines3", "PPO"),
    "sac": ("stable_baselines3", "SAC"),
    "ppo_lstm": ("sb3_contrib", "RecurrentPPO"),
}


# rl-zoo3's YAML keys that are not algorithm hyperparameters
ZOO_KEYS = ("n_envs", "n_timesteps", "policy", "normalize", "frame_stack")


# YAML keys of riser-gym train that are not rl-zoo3 / SB3 keys
RUN_KEYS = (
    "wall_budget_s",
    "privileged",
    "init_log_std",
    "omega_curriculum",
    "library",
    "stack",
    "energy_shaping",
)


EQUIVARIANT = "SignEquivariantPolicy"  # agents.policy.equivariant's policy, by its YAML name


ASYMMETRIC = "AsymmetricActorCriticPolicy"  # agents.policy.asymmetric's policy, by its YAML name


OWN_PPO_POLICIES = (EQUIVARIANT, ASYMMETRIC)


def algo_class(algo: str):
    """The SB3 (or sb3-contrib) class of ``algo``."""
    if algo not in ALGOS:
        raise ValueError(f"algo={algo!r} is unknown; allowed: {sorted(ALGOS)}")
    module, name = ALGOS[algo]
    try:
        return getattr(importlib.import_module(module), name)
    except ImportError:
        raise MissingExtra(f"algo={algo!r} needs {module}: pip install sb3-contrib") from None


def privileged_input(hp_raw: dict) -> bool:
    """Whether a run's networks get :class:`agents.policy.vec_env.PrivilegedObs`: a teacher's
    (``privileged: true``) or an asymmetric actor-critic's critic."""
    return bool(hp_raw.get("privileged", False)) or hp_raw.get("policy") == ASYMMETRIC


# names a policy_kwargs string may use: torch.nn activations, as nn.X, th.nn.X or torch.nn.X
_ALLOWED_NAMES = {
    f"{prefix}{name}": name for prefix in ("nn.", "th.nn.", "torch.nn.") for name in ACTIVATIONS
}


def _dotted(node) -> str | None:
    if isinstance(node, ast.Name):
        return node.id
    if isinstance(node, ast.Attribute):
        base = _dotted(node.value)
        return None if base is None else f"{base}.{node.attr}"
    return None


def _literal(node, key: str, text: str):
    """Evaluate an rl-zoo3 policy_kwargs expression node without running code."""

    def refuse(what: str):
        return ValueError(
            f"{key}={text!r}: {what} is not allowed; allowed: literals (numbers, strings, True/False/None), "
            f"lists, tuples, dicts, dict(key=value, ...) and the names {sorted(_ALLOWED_NAMES)}"
        )

    if isinstance(node, ast.Constant):
        if isinstance(node.value, (int, float, str, bool, type(None))):
            return node.value
        raise refuse(f"the constant {node.value!r}")
    if isinstance(node, ast.UnaryOp) and isinstance(node.op, (ast.USub, ast.UAdd)):
        v = _literal(node.operand, key, text)
        if isinstance(v, (int, float)) and not isinstance(v, bool):
            return -v if isinstance(node.op, ast.USub) else v
        raise refuse("a sign before a non-number")
    if isinstance(node, ast.List):
        return [_literal(e, key, text) for e in node.elts]
    if isinstance(node, ast.Tuple):
        return tuple(_literal(e, key, text) for e in node.elts)
    if isinstance(node, ast.Dict):
        if any(k is None for k in node.keys):
            raise refuse("** unpacking")
        return {_literal(k, key, text): _literal(v, key, text) for k, v in zip(node.keys, node.values)}
    if isinstance(node, ast.Call):
        if (
            not (isinstance(node.func, ast.Name) and node.func.id == "dict")
            or node.args
            or any(k.arg is None for k in node.keywords)
        ):
            raise refuse(f"the call {ast.unparse(node)!r}")
        return {k.arg: _literal(k.value, key, text) for k in node.keywords}
    name = _dotted(node)
    if name in _ALLOWED_NAMES:
        return activation(_ALLOWED_NAMES[name])
    raise refuse(repr(ast.unparse(node)))


def parse_policy_kwargs(s, key: str = "policy_kwargs") -> dict:
    """An rl-zoo3 ``policy_kwargs`` string (e.g. ``"dict(net_arch=[64, 64], activation_fn=nn.Tanh)"``)
    as a dict, parsed with :mod:`ast`: nothing in it is executed."""
    if not isinstance(s, str):
        return s or {}
    try:
        tree = ast.parse(s, mode="eval")
    except SyntaxError as e:
        raise ValueError(f"{key}={s!r} is not a Python expression ({e.msg})") from None
    value = _literal(tree.body, key, s)
    if not isinstance(value, dict):
        raise ValueError(f"{key}={s!r} is a {type(value).__name__}; allowed: a dict")
    return value


# keys that may be rl-zoo3's linear schedule "lin_<start>" (start at progress 1, 0 at the end)
SCHEDULE_KEYS = ("learning_rate", "clip_range")


def _schedule(key: str, value):
    """A number, or for ``"lin_<start>"`` SB3's :class:`LinearSchedule` from start to 0 over the
    run's total steps (a resumed run continues it: progress is steps done / the run's total)."""
    from stable_baselines3.common.utils import LinearSchedule

    linear = isinstance(value, str) and value.startswith("lin_")
    text = value[4:] if linear else value
    try:
        start = float(text)
    except (TypeError, ValueError):
        start = None
    if isinstance(value, bool) or start is None or not (np.isfinite(start) and start > 0):
        raise ValueError(
            f"{key}={value!r}; allowed: a number > 0 or 'lin_<number > 0>' (linear from it to 0)"
        )
    return LinearSchedule(start, 0.0, 1.0) if linear else start


#: how many envs a run may ask for, and why
ENVS_RULE = "1 MiB each within half the machine's memory (the envs of a run share one batched simulator)"


def max_envs() -> int:
    """The most envs (``n_envs``) a run may have: :data:`ENVS_RULE` (``os.sysconf`` physical memory)."""
    from agents.policy.limits import max_items

    return max_items(1 << 20)


def _yaml_literal(key: str, text: str):
    """A Python literal in a YAML string (``ast.literal_eval``: no code runs), at most 1000
    characters; anything else is a one-line ValueError naming ``key``."""
    if len(text) > 1000:
        raise ValueError(
            f"{key}={text[:40]!r}... has {len(text)} characters; allowed: a literal of at most 1000"
        )
    try:
        return ast.literal_eval(text)
    except (ValueError, SyntaxError, TypeError, MemoryError, RecursionError) as e:
        raise ValueError(
            f"{key}={text!r} is not a Python literal ({type(e).__name__}); allowed: true, false or a dict "
            "literal, e.g. \"{'norm_reward': False}\""
        ) from None


def split_hyperparams(hp: dict):
    """(algo kwargs, n_envs, n_timesteps, normalize kwargs or None, frame_stack)."""
    hp = {k: v for k, v in hp.items() if k not in RUN_KEYS}
    from agents.policy.limits import check_count

    n_envs = check_count("n_envs", hp.pop("n_envs", 1), 1, max_envs(), ENVS_RULE)
    try:
        n_timesteps = int(float(hp.pop("n_timesteps", 1e5)))
    except (TypeError, ValueError, OverflowError):
        raise ValueError("n_timesteps is not a number; allowed: a whole number >= 1") from None
    check_count("n_timesteps", n_timesteps, 1, 10**12, "more would take centuries at ~1e5 steps/s")
    hp.pop("policy", None)
    norm = hp.pop("normalize", False)
    if isinstance(norm, str):
        norm = _yaml_literal("normalize", norm)
    if norm is None:
        norm = False
    if not isinstance(norm, (bool, dict)):
        raise ValueError(
            f"normalize={norm!r} is invalid; allowed: true, false or a dict of VecNormalize settings, "
            "e.g. \"{'norm_reward': False}\""
        )
    if norm is True:
        norm = {}
    frame_stack = int(hp.pop("frame_stack", 1) or 1)
    if "policy_kwargs" in hp:
        hp["policy_kwargs"] = parse_policy_kwargs(hp["policy_kwargs"])
    for k in SCHEDULE_KEYS:
        if k in hp:
            hp[k] = _schedule(k, hp[k])
    for k in ("buffer_size", "batch_size", "n_steps", "learning_starts"):
        if k in hp and isinstance(hp[k], str):
            hp[k] = float(hp[k])
    for k in (
        "buffer_size",
        "batch_size",
        "n_steps",
        "learning_starts",
        "n_epochs",
        "train_freq",
        "gradient_steps",
    ):
        if k in hp and not isinstance(hp[k], (list, tuple)):
            hp[k] = int(hp[k])
    return hp, n_envs, n_timesteps, (norm if norm is not False else None), frame_stack


def library_of(hp_raw: dict) -> str:
    """The YAML's ``library`` ("sb3" unless given)."""
    return hp_raw.get("library", "sb3")
