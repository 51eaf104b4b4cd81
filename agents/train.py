"""Train PPO or SAC (Stable-Baselines3) on the batched ``RiserVessel-v0``.

Hyperparameters come from an rl-zoo3-format YAML (``agents/configs/{ppo,sac}.yml``; its
``policy_kwargs`` string is parsed, not evaluated); the env keyword arguments from
``agents/configs/env.yml`` (or ``--set``). The run folder gets the final agent in the safe format
of :mod:`agents.serialization` (``policy.safetensors``, ``normalization.json``, ``config.json``:
everything needed to rebuild the run, with the wall time and the machine) with its resume state
(``training_state.pt``, for SAC ``replay_buffer.npz``), ``best/`` (the agent at the best periodic
evaluation, on eval seeds disjoint from the benchmark's), ``checkpoints/step_<N>/`` (resumable
states), ``evaluations.npz``, ``monitor.csv`` and ``curve.png``. Ctrl-C saves a complete run.

    riser-gym train --algo ppo --scenario paper --timesteps 2e6 --out runs/ppo
    riser-gym train --algo sac --resume runs/sac   # continue a run (interrupted, killed or finished)
    riser-gym train --config agents/configs/ppo_lstm.yml --out runs/ppo_lstm   # sb3-contrib RecurrentPPO

Algorithms (:data:`ALGOS`): ``ppo`` and ``sac`` (SB3), ``ppo_lstm`` (sb3-contrib RecurrentPPO,
selected by ``policy: 'MlpLstmPolicy'`` in the YAML). Besides the rl-zoo3 keys, a YAML may set
``wall_budget_s`` (stop after that many seconds of training, periodic evaluations not counted;
the run is saved and resumable with a larger budget), ``init_log_std`` (with ``--init-from``:
the loaded agent's log std set to this value, an exploration reset) and ``privileged: true``
(the observation gets omega and the fault state, :class:`agents.vec_adapter.PrivilegedObs`, in the layout recorded
as ``config.json["privileged_features"]``: a teacher for :mod:`agents.distill` or
``riser-gym train-sign``, not an agent for the plain env) and ``omega_curriculum: [p_start,
p_end, fraction]`` (the training episodes draw each sign -1 with a probability going linearly
from p_start to p_end over the first fraction of the run's steps, the evaluations with the
env's own; env keyword ``omega_negative_prob``). ``learning_rate`` and ``clip_range`` may
be rl-zoo3's ``lin_<start>``: linear from start to 0 over the run's total steps (``--timesteps``).
``policy: 'SignEquivariantPolicy'`` (PPO, ``include_action``, not privileged) trains
:class:`agents.equivariant.SignEquivariantPolicy`, equivariant to the sign of each control
direction by construction; ``policy: 'AsymmetricActorCriticPolicy'`` (PPO, not privileged) trains
:class:`agents.asymmetric.AsymmetricActorCriticPolicy`, whose critic alone sees the privileged
observation (an agent for the plain env). ``library: 'sbx'`` (SAC, no gSDE; optional extra
``sbx``) trains with SBX's JAX SAC and saves the SB3 torch policy (:mod:`agents.sbx_sac`).
"""

from __future__ import annotations

import ast
import csv
import io
import json
import os
import platform
import shlex
import signal
import sys
import threading
import time
from pathlib import Path

import numpy as np
import yaml

from agents import sbx_sac
from agents import serialization as ser
from agents.serialization import ACTIVATIONS, activation
from riser_gym.files import append_line, atomic_write, prepare_out_dir, save_figure
from riser_gym.params import MissingExtra

CONFIG_DIR = Path(__file__).resolve().parent / "configs"
ENV_ID = "RiserVessel-v0"


# algorithm name -> (module, class); ppo_lstm needs sb3-contrib
ALGOS = {
    "ppo": ("stable_baselines3", "PPO"),
    "sac": ("stable_baselines3", "SAC"),
    "ppo_lstm": ("sb3_contrib", "RecurrentPPO"),
}
# rl-zoo3's YAML keys that are not algorithm hyperparameters
ZOO_KEYS = ("n_envs", "n_timesteps", "policy", "normalize", "frame_stack")
# YAML keys of riser-gym train that are not rl-zoo3 / SB3 keys
RUN_KEYS = ("wall_budget_s", "privileged", "init_log_std", "omega_curriculum", "library")
EQUIVARIANT = "SignEquivariantPolicy"  # agents.equivariant's policy, by its YAML name
ASYMMETRIC = "AsymmetricActorCriticPolicy"  # agents.asymmetric's policy, by its YAML name
OWN_PPO_POLICIES = (EQUIVARIANT, ASYMMETRIC)


def algo_class(algo: str):
    """The SB3 (or sb3-contrib) class of ``algo``."""
    import importlib

    if algo not in ALGOS:
        raise ValueError(f"algo={algo!r} is unknown; allowed: {sorted(ALGOS)}")
    module, name = ALGOS[algo]
    try:
        return getattr(importlib.import_module(module), name)
    except ImportError:
        raise MissingExtra(f"algo={algo!r} needs {module}: pip install sb3-contrib") from None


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


def _check_own_policy(hp_raw: dict, env_kwargs: dict) -> None:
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


def privileged_input(hp_raw: dict) -> bool:
    """Whether a run's networks get :class:`agents.vec_adapter.PrivilegedObs`: a teacher's
    (``privileged: true``) or an asymmetric actor-critic's critic."""
    return bool(hp_raw.get("privileged", False)) or hp_raw.get("policy") == ASYMMETRIC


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


def _checked_budget(budget_s) -> float | None:
    """``budget_s`` as seconds (None: no wall budget); refused unless finite and > 0."""
    if budget_s is None:
        return None
    budget_s = float(budget_s)
    if not (np.isfinite(budget_s) and budget_s > 0):
        raise ValueError(f"budget_s={budget_s!r}; allowed: a number of seconds > 0")
    return budget_s


def check_hyperparams(algo: str, hp_raw: dict, path) -> None:
    """Refuse a YAML key that ``algo``'s constructor does not take (a SAC YAML run as PPO, a typo)."""
    import inspect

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


def _parse_policy_kwargs(s, key: str = "policy_kwargs") -> dict:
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


def split_hyperparams(hp: dict):
    """(algo kwargs, n_envs, n_timesteps, normalize kwargs or None, frame_stack)."""
    hp = {k: v for k, v in hp.items() if k not in RUN_KEYS}
    n_envs = int(hp.pop("n_envs", 1))
    n_timesteps = int(float(hp.pop("n_timesteps", 1e5)))
    hp.pop("policy", None)
    norm = hp.pop("normalize", False)
    if isinstance(norm, str):
        norm = ast.literal_eval(norm)
    if norm is True:
        norm = {}
    frame_stack = int(hp.pop("frame_stack", 1) or 1)
    if "policy_kwargs" in hp:
        hp["policy_kwargs"] = _parse_policy_kwargs(hp["policy_kwargs"])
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


class TrainingInterrupted(KeyboardInterrupt):
    """Training was interrupted (Ctrl-C); the run was saved and can be resumed."""

    def __init__(self, run: Path, timesteps: int, total: int):
        super().__init__(f"interrupted at step {timesteps} of {total}; saved {run}")
        self.run, self.timesteps, self.total = run, timesteps, total

    def resume_command(self) -> str:
        """The command that continues the run (past its total when it has all its steps: a
        Ctrl-C in the last update)."""
        more = f" --timesteps {2 * self.total}" if self.timesteps >= self.total else ""
        return f"riser-gym train --resume {shlex.quote(str(self.run))}{more}"


class _MonitorWriter:
    """VecMonitor's results writer, appending: a new file gets the header, an existing one is
    continued (never rewritten); each row goes through :func:`riser_gym.files.append_line`."""

    def __init__(self, path: Path, t_start: float):
        self.path = Path(path)
        if not self.path.exists() or self.path.stat().st_size == 0:
            append_line(self.path, "#" + json.dumps({"t_start": t_start, "env_id": ENV_ID}))
            append_line(self.path, "r,l,t")

    def write_row(self, epinfo: dict) -> None:
        buf = io.StringIO()
        csv.DictWriter(buf, fieldnames=("r", "l", "t"), lineterminator="\n").writerow(
            {k: epinfo[k] for k in ("r", "l", "t")}
        )
        append_line(self.path, buf.getvalue())

    def close(self) -> None:
        pass


def _monitor_t_start(path: Path) -> float | None:
    try:
        with open(path) as f:
            first = f.readline()
        return float(json.loads(first[1:])["t_start"]) if first.startswith("#") else None
    except (OSError, ValueError, KeyError, TypeError):
        return None


def check_init_from(folder, algo: str, hp_raw: dict, env_kwargs: dict) -> dict:
    """What a new run started from the saved agent ``folder`` records (``config.json["init_from"]``),
    after checking that the agent's weights fit the run: the same algorithm, policy, network
    (``policy_kwargs``), frame stack, observation settings and normalisation."""
    from agents.vec_adapter import PRIVILEGED_LAYOUT, privileged_layout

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


def _check_init_log_std(algo: str, hp_raw: dict, init_from) -> None:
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


def load_init_weights(model, folder, log_std: float | None = None) -> None:
    """Set ``model``'s policy parameters from the saved agent ``folder`` (its observation and action
    spaces must be the model's); ``log_std`` (the config's ``init_log_std``), if given, then sets
    every entry of the policy's state-independent log std."""
    import torch
    from safetensors.torch import load

    folder = Path(folder)
    src = ser.read_config(folder)["policy"]
    mine = ser.policy_spec(model)
    for key in ("observation_space", "action_space", "policy_class"):
        if mine[key] != src[key]:
            raise ValueError(
                f"init_from={str(folder)!r}: its {key} {src[key]!r} differs from this run's {mine[key]!r}"
            )
    model.policy.load_state_dict(load((folder / ser.POLICY_FILE).read_bytes()), strict=True)
    if log_std is not None:
        if not isinstance(getattr(model.policy, "log_std", None), torch.nn.Parameter):
            raise ValueError(
                f"init_log_std={log_std!r}: the policy of {str(folder)!r} has no state-independent "
                "log std; allowed: a Gaussian policy without gSDE"
            )
        with torch.no_grad():
            model.policy.log_std.fill_(float(log_std))


def make_vec_env(
    n_envs: int,
    env_kwargs: dict,
    frame_stack: int,
    norm: dict | None,
    seed: int,
    monitor_file: str | Path | None = None,
    training: bool = True,
    norm_state: dict | None = None,
    energy_shaping: float = 0.0,
    gamma: float = 0.99,
    privileged: bool = False,
    privileged_layout: int | None = None,
):
    """The SB3 training stack: batched env -> [PrivilegedObs] -> VecMonitor -> VecFrameStack ->
    VecNormalize.

    VecMonitor records the env's own reward; shaping (training only) is applied below it. An
    existing ``monitor_file`` is appended to (its clock continues). ``norm_state``: saved
    normalisation (``normalization.json``) to continue from.
    """
    from stable_baselines3.common.vec_env import VecFrameStack, VecMonitor, VecNormalize

    from agents.vec_adapter import PRIVILEGED_LAYOUT, EnergyShaping, PrivilegedObs, RiserSB3VecEnv

    venv = RiserSB3VecEnv(n_envs, **env_kwargs)
    venv.seed(seed)
    if privileged:
        venv = PrivilegedObs(venv, layout=privileged_layout or PRIVILEGED_LAYOUT)
    venv = VecMonitor(venv)  # the env's own reward
    if monitor_file is not None:
        venv.t_start = _monitor_t_start(Path(monitor_file)) or venv.t_start
        venv.results_writer = _MonitorWriter(Path(monitor_file), venv.t_start)
    if energy_shaping:  # the eval env gets it too (coef 0) so wrapper stacks match for syncing
        venv = EnergyShaping(venv, energy_shaping if training else 0.0, gamma)
    if frame_stack > 1:
        venv = VecFrameStack(venv, frame_stack)
    if norm_state is not None:
        venv = ser.vecnormalize_from_json(venv, norm_state, training=training)
    elif norm is not None:
        venv = VecNormalize(venv, training=training, **norm)
    if not training and isinstance(venv, VecNormalize):
        venv.norm_reward = False
    return venv


def machine_info() -> dict:
    """The machine a run was trained on, as measured (not claimed)."""
    import stable_baselines3
    import torch

    return {
        "cpu_count": os.cpu_count(),
        "platform": platform.platform(),
        "python": platform.python_version(),
        "torch": torch.__version__,
        "stable_baselines3": stable_baselines3.__version__,
        "torch_threads": torch.get_num_threads(),
    }


# the options of ``riser-gym train`` that set train()'s arguments of these names
CLI_OPTIONS = {"algo": "--algo", "n_envs": "--n-envs", "env_kwargs": "--scenario and --set", "seed": "--seed"}


def _same(name: str, given, saved, run: Path) -> None:
    if given is not None and given != saved:
        cli = f" (riser-gym train: {CLI_OPTIONS[name]})" if name in CLI_OPTIONS else ""
        raise ValueError(
            f"{name}={given!r} differs from the run's {saved!r} ({run}/config.json); a resumed "
            f"run keeps its settings: leave {name} out{cli}"
        )


def _evaluation_history(out: Path, upto: int) -> dict | None:
    """The run's evaluations.npz as lists, without evaluations after step ``upto`` (those of a
    state that was lost, e.g. after SIGKILL), and the best mean return of all of them."""
    ev = out / "evaluations.npz"
    if not ev.exists():
        return None
    with np.load(ev, allow_pickle=False) as d:
        ts, res, lens = d["timesteps"], d["results"], d["ep_lengths"]
        times = d["train_time_s"] if "train_time_s" in d else None
    keep = ts <= upto
    times = times[keep].tolist() if times is not None and len(times) == len(ts) else []
    return {
        "timesteps": ts[keep].tolist(),
        "results": res[keep].tolist(),
        "ep_lengths": lens[keep].tolist(),
        "train_time_s": times,
        "best": float(res.mean(axis=1).max()) if len(ts) else -np.inf,
    }


def train(
    algo: str | None = None,
    out: str | Path = "runs/ppo",
    timesteps: float | None = None,
    seed: int | None = None,
    config: str | None = None,
    env_kwargs: dict | None = None,
    n_envs: int | None = None,
    eval_freq: int | None = None,
    eval_episodes: int | None = None,
    checkpoint_freq: int | None = None,
    tensorboard: str | None = None,
    resume: bool = False,
    force: bool = False,
    progress: bool = True,
    verbose: int = 0,
    device: str = "cpu",
    energy_shaping: float | None = None,
    budget_s: float | None = None,
    init_from: str | Path | None = None,
) -> Path:
    """Train and save a model; returns the run folder.

    ``timesteps`` is the run's total budget (default: the YAML's ``n_timesteps``). ``budget_s``
    (default: the YAML's ``wall_budget_s``, else none) stops training once the run's training time
    (wall time without the periodic evaluations, summed over resumes) reaches it; whichever of
    the two budgets is reached first ends the run (``config.json["stopped_by"]``). A folder that
    holds files is refused unless ``resume`` or ``force`` (deletes the run's outputs first).
    ``resume`` continues the latest state of the run in ``out`` (top level or checkpoints/,
    whichever has the most steps) up to ``timesteps`` (default: the run's budget), with the run's
    own settings (algo, hyperparameters, env, n_envs, seed, evaluation); the episode log and
    the evaluations are continued. ``init_from`` (a new run only) starts the policy and the
    normalisation statistics from a saved agent of the same algorithm, policy and observation
    (:func:`check_init_from`; a fresh optimizer; the config's ``init_log_std``, if set, then resets
    the action noise); ``config.json["init_from"]`` records it, and that
    agent's steps and training time are added to this run's in the reports
    (:func:`agents.multiseed.curve`). Ctrl-C saves the run and raises :class:`TrainingInterrupted`.
    Writes ``policy.safetensors``, ``normalization.json``, ``config.json`` and the resume state
    (:mod:`agents.serialization`), ``best/``, ``checkpoints/step_<N>/``, ``monitor.csv``,
    ``evaluations.npz`` and ``curve.png``.
    """
    import torch
    from stable_baselines3.common.callbacks import BaseCallback, CallbackList, EvalCallback

    out = Path(out)
    prev, state_dir, done = {}, None, 0
    if resume:
        if not out.exists():
            raise ValueError(f"resume: {out} does not exist; allowed: the folder of a run to continue")
        if out.is_dir() and ser.is_legacy(out):
            raise ser.legacy_error(out)
        found = ser.latest_state(out) if out.is_dir() else None
        if found is None:
            raise ValueError(
                f"resume: {out} holds no saved run state (policy.safetensors, training_state.pt, "
                "config.json at the top level or in checkpoints/); start it again with --force"
            )
        done, state_dir = found
        if state_dir != out:
            print(
                f"resuming from {state_dir} ({done} steps): {out} itself holds no complete run state",
                file=sys.stderr,
            )
        prev = ser.read_config(state_dir)
        _same("algo", algo, prev["algo"], out)
        _same("n_envs", n_envs, prev["n_envs"], out)
        _same("env_kwargs", env_kwargs, prev["env_kwargs"], out)
        _same("seed", seed, prev["seed"], out)
        _same("energy_shaping", energy_shaping, prev["energy_shaping"], out)
        if config is not None:
            raise ValueError(
                f"config={config!r}: a resumed run keeps the hyperparameters of {out}/config.json; "
                "leave config out (riser-gym train: --config)"
            )
        algo, hp_raw, n_envs, ekw = (
            prev["algo"],
            prev["hyperparams"],
            int(prev["n_envs"]),
            dict(prev["env_kwargs"]),
        )
        seed, energy_shaping = int(prev["seed"]), float(prev["energy_shaping"])
        budget_s = _checked_budget(prev.get("wall_budget_s") if budget_s is None else budget_s)
        total = int(float(timesteps)) if timesteps is not None else int(prev.get("target_timesteps", done))
        if total <= done:
            raise ValueError(
                f"timesteps={total}: the run in {out} already has {done} steps; pass a larger "
                "--timesteps (the run's total) to train on"
            )
        settings = {k: prev.get(k, v) for k, v in DEFAULTS.items()}
        settings["eval_reseed"] = bool(prev.get("eval_reseed", False))
        for k, v in (("eval_freq", eval_freq), ("checkpoint_freq", checkpoint_freq)):
            settings[k] = v if v is not None else settings[k]
        _same("eval_episodes", eval_episodes, settings["eval_episodes"], out)
        if init_from is not None:
            raise ValueError(
                f"init_from={str(init_from)!r}: a resumed run continues its own parameters; leave "
                "init_from out (riser-gym train: --init-from)"
            )
        init = prev.get("init_from")
        curriculum = check_omega_curriculum(hp_raw, ekw)
        prepare_out_dir(out, resume=True)
    else:
        if algo is not None and algo not in ALGOS:
            raise ValueError(f"algo={algo!r} is unknown; allowed: {sorted(ALGOS)}")
        hp_raw = load_hyperparams(algo or "ppo", config)
        algo = algo_of(algo, hp_raw)
        sbx_sac.check(algo, hp_raw)  # SBX's keys and values; SB3's:
        if sbx_sac.library_of(hp_raw) == "sb3":
            check_hyperparams(algo, hp_raw, config or CONFIG_DIR / f"{algo}.yml")
        elif init_from is not None:
            raise ValueError(
                f"init_from={str(init_from)!r} with library='sbx' in the config; allowed: leave init_from "
                "out, or train with library 'sb3' (an SBX run may be the agent started from)"
            )
        ekw = load_env_kwargs() if env_kwargs is None else dict(env_kwargs)
        _check_own_policy(hp_raw, ekw)  # before --force deletes anything
        curriculum = check_omega_curriculum(hp_raw, ekw)
        if budget_s is None:
            budget_s = hp_raw.get("wall_budget_s")
        budget_s = _checked_budget(budget_s)  # before --force deletes anything
        _check_init_log_std(algo, hp_raw, init_from)
        init = check_init_from(init_from, algo, hp_raw, ekw) if init_from is not None else None
        prepare_out_dir(out, force=force, outputs=RUN_OUTPUTS)
        seed = 0 if seed is None else int(seed)
        if energy_shaping is None:
            energy_shaping = float(load_training_options().get("energy_shaping", 0.0))
        settings = {
            "eval_freq": eval_freq,
            "eval_episodes": eval_episodes,
            "checkpoint_freq": checkpoint_freq,
        }
        settings = {k: DEFAULTS[k] if v is None else int(v) for k, v in settings.items()}
        settings["eval_reseed"] = EVAL_RESEED
    t_prev_train = float(prev.get("train_time_s", prev.get("wall_time_s", 0.0)))
    if budget_s is not None and t_prev_train >= budget_s:
        raise ValueError(
            f"budget_s={budget_s:g}: the run in {out} already trained {t_prev_train:.1f} s; pass a "
            "larger budget to train on"
        )
    privileged = bool(hp_raw.get("privileged", False))
    wrapped = privileged_input(hp_raw)
    from agents.vec_adapter import PRIVILEGED_LAYOUT, privileged_layout

    layout = (privileged_layout(prev) if resume else PRIVILEGED_LAYOUT) if wrapped else None
    hp, cfg_envs, cfg_steps, norm, frame_stack = split_hyperparams(hp_raw)
    n_envs = n_envs or cfg_envs
    if not resume:
        total = int(float(timesteps)) if timesteps is not None else cfg_steps
    torch.set_num_threads(1)
    torch.manual_seed(seed)
    run_seed = seed + done  # a resumed run does not replay the episodes of its start
    is_sac = algo == "sac"  # the off-policy one: a replay buffer to save
    norm_state = None
    if state_dir is not None and (state_dir / ser.NORM_FILE).exists():
        norm_state = json.loads((state_dir / ser.NORM_FILE).read_text())
    elif init_from is not None and norm is not None:
        norm_state = json.loads((Path(init_from) / ser.NORM_FILE).read_text())
    venv = make_vec_env(
        n_envs,
        ekw,
        frame_stack,
        norm,
        run_seed,
        monitor_file=out / "monitor.csv",
        norm_state=norm_state,
        energy_shaping=energy_shaping,
        gamma=float(hp.get("gamma", 0.99)),
        privileged=wrapped,
        privileged_layout=layout,
    )
    eval_env = make_vec_env(
        1,
        ekw,
        frame_stack,
        norm,
        seed + 10_000,
        training=False,
        energy_shaping=energy_shaping,
        privileged=wrapped,
        privileged_layout=layout,
    )
    if curriculum is not None:  # the training episodes only; the evaluations keep the env's draw
        set_omega_negative_prob(venv, curriculum_prob(curriculum, done, total))
    cls = algo_class(algo)
    policy = hp_raw.get("policy", "MlpPolicy")
    if policy == EQUIVARIANT:
        from agents.equivariant import SignEquivariantPolicy as policy
        from agents.equivariant import flip_index, pin_action_means

        flips = flip_index(venv.observation_space.shape[0] // frame_stack, frame_stack)
        hp["policy_kwargs"] = {**hp.get("policy_kwargs", {}), "flip_index": flips}
        if ser.find_vecnormalize(venv) is not None:  # the normalisation commutes with the flips
            pin_action_means(ser.find_vecnormalize(venv), flips)  # (evaluations sync from it)
    elif policy == ASYMMETRIC:
        from agents.asymmetric import AsymmetricActorCriticPolicy as policy
        from agents.asymmetric import actor_index

        index = actor_index(venv.observation_space.shape[0] // frame_stack, frame_stack)
        hp["policy_kwargs"] = {**hp.get("policy_kwargs", {}), "actor_index": index}
    if sbx_sac.library_of(hp_raw) == "sbx":
        model = sbx_sac.make_model(venv, run_seed, verbose, tensorboard, **hp)
    else:
        model = cls(
            policy,
            venv,
            seed=run_seed,
            verbose=verbose,
            device=device,
            tensorboard_log=tensorboard,
            **hp,
        )
    if state_dir is not None:
        ser.load_run_state(model, state_dir, prev)
    elif init_from is not None:
        load_init_weights(model, init_from, hp_raw.get("init_log_std"))
    vn = ser.find_vecnormalize(venv)
    t_prev = float(prev.get("wall_time_s", 0.0))
    t0 = time.time()
    clock = {"eval": 0.0, "stopped_by": "timesteps"}

    def train_time() -> float:
        return t_prev_train + time.time() - t0 - clock["eval"]

    def meta(interrupted: bool = False, **extra) -> dict:
        return {
            "algo": algo,
            "env_id": ENV_ID,
            "env_kwargs": ekw,
            "hyperparams": hp_raw,
            "n_envs": n_envs,
            "frame_stack": frame_stack,
            "normalize": norm,
            "seed": seed,
            "energy_shaping": energy_shaping,
            "target_timesteps": total,
            **settings,
            "timesteps": int(model.num_timesteps),
            "interrupted": interrupted,
            "wall_budget_s": budget_s,
            "privileged": privileged,
            **({"privileged_features": layout} if wrapped else {}),
            **({"init_from": init} if init else {}),
            "stopped_by": clock["stopped_by"],
            "wall_time_s": round(t_prev + time.time() - t0, 1),
            "train_time_s": round(train_time(), 1),
            "machine": machine_info(),
            **extra,
        }

    def checkpoint() -> None:
        dest = out / "checkpoints" / f"step_{model.num_timesteps}"
        ser.write_folder(dest, lambda tmp: ser.save_run_state(tmp, model, vn, meta(), replay_buffer=is_sac))
        ser.prune_replay_buffers(out, keep=dest)

    class SaveBest(BaseCallback):
        """On a new best evaluation: the model and its normalisation to out/best (one folder swap),
        with the training time at that evaluation's start (as in evaluations.npz)."""

        def _on_step(self) -> bool:
            step, t = int(self.model.num_timesteps), clock["at_eval"]
            ser.write_folder(
                out / "best",
                lambda tmp: ser.save_agent(tmp, self.model, vn, meta(best_step=step, train_time_s=t)),
            )
            return True

    class Checkpoints(BaseCallback):
        def __init__(self, every: int):
            super().__init__()
            self.every = every

        def _on_step(self) -> bool:
            if self.n_calls % self.every == 0:
                checkpoint()
            return True

    class WallBudget(BaseCallback):
        """Stops training once the training time reaches ``budget_s``."""

        def _on_step(self) -> bool:
            if train_time() >= budget_s:
                clock["stopped_by"] = "wall_budget_s"
                return False
            return True

    class OmegaCurriculum(BaseCallback):
        """Sets P(omega_d = -1) of the training episodes before each rollout (``omega_curriculum``)."""

        def _on_rollout_start(self) -> None:
            set_omega_negative_prob(venv, curriculum_prob(curriculum, self.model.num_timesteps, total))

        def _on_step(self) -> bool:
            return True

    class Evaluation(EvalCallback):
        """EvalCallback continuing the run's evaluations; evaluations.npz (with the training time
        of each evaluation, ``train_time_s``) is replaced atomically. With ``eval_reseed`` every
        evaluation runs the same episodes (eval env reseeded with seed + 10000)."""

        def _on_step(self) -> bool:
            n = len(self.evaluations_timesteps)
            if settings["eval_reseed"] and self.eval_freq > 0 and self.n_calls % self.eval_freq == 0:
                self.eval_env.seed(seed + 10_000)
            t_train, t_eval = train_time(), time.time()
            clock["at_eval"] = round(t_train, 2)  # SaveBest's, called in super()._on_step()
            path, self.log_path = (
                self.log_path,
                io.BytesIO(),
            )  # EvalCallback's np.savez: discarded, written below
            try:
                cont = super()._on_step()
            finally:
                self.log_path = path
            if len(self.evaluations_timesteps) > n:
                self.train_times.append(clock["at_eval"])
                buf = io.BytesIO()
                np.savez(
                    buf,
                    timesteps=self.evaluations_timesteps,
                    results=self.evaluations_results,
                    ep_lengths=self.evaluations_length,
                    train_time_s=np.array(self.train_times[-len(self.evaluations_timesteps) :]),
                )
                atomic_write(out / "evaluations.npz", buf.getvalue())
            clock["eval"] += time.time() - t_eval
            return cont

    evaluation = Evaluation(
        eval_env,
        n_eval_episodes=settings["eval_episodes"],
        eval_freq=max(1, settings["eval_freq"] // n_envs),
        log_path=str(out),
        callback_on_new_best=SaveBest(),
        deterministic=True,
        verbose=0,
    )
    evaluation.train_times = []
    history = _evaluation_history(out, done) if resume else None
    if history and history["timesteps"]:  # a resumed run keeps its evaluations and its best so far
        evaluation.evaluations_timesteps = history["timesteps"]
        evaluation.evaluations_results = history["results"]
        evaluation.evaluations_length = history["ep_lengths"]
        evaluation.best_mean_reward = history["best"]
        evaluation.train_times = list(history.get("train_time_s", []))
    callbacks = [evaluation] if settings["eval_freq"] else []
    if budget_s is not None:
        callbacks.append(WallBudget())
    if curriculum is not None:
        callbacks.append(OmegaCurriculum())
    if settings["checkpoint_freq"]:
        callbacks.append(Checkpoints(max(1, settings["checkpoint_freq"] // n_envs)))
    from stable_baselines3.common.on_policy_algorithm import OnPolicyAlgorithm

    rollout = model.n_steps * n_envs if isinstance(model, OnPolicyAlgorithm) else 0
    if rollout and (total - done) % rollout:
        end = done + -(-(total - done) // rollout) * rollout
        print(
            f"timesteps={total}: {algo} trains in whole rollouts of n_envs x n_steps = {rollout} steps, "
            f"so this run ends at {end} steps (unless a wall budget stops it first)",
            file=sys.stderr,
        )
    interrupted = False
    try:
        model.learn(
            total - done,
            callback=CallbackList(callbacks),
            progress_bar=progress,
            reset_num_timesteps=not resume,
            tb_log_name=algo,
        )
    except KeyboardInterrupt:
        interrupted = True
    main = threading.current_thread() is threading.main_thread()
    handler = signal.signal(signal.SIGINT, signal.SIG_IGN) if main else None  # a second Ctrl-C: save anyway
    try:
        ser.save_run_state(out, model, vn, meta(interrupted), replay_buffer=is_sac)
        ser.prune_replay_buffers(out, keep=out)
        plot_curve(out)
    finally:
        if main:
            signal.signal(signal.SIGINT, handler)
        venv.close()
        eval_env.close()
    if interrupted:
        raise TrainingInterrupted(out, int(model.num_timesteps), total)
    return out


def export_model(run: str | Path, dest: str | Path, which: str = "best") -> Path:
    """Copy a run's agent (``which``: "best" evaluation or "final") into a new folder ``dest``.

    ``dest`` gets policy.safetensors, normalization.json, config.json (plus ``selected``),
    curve.png, evaluations.npz and monitor.csv: what the shipped models in agents/models hold.
    """
    run, dest = Path(run), Path(dest)
    if which not in ("best", "final"):
        raise ValueError(f"which={which!r} is unknown; allowed: 'best', 'final'")
    src = run / "best" if which == "best" else run
    meta = ser.read_config(src)
    for k in ("training_state", "interrupted"):
        meta.pop(k, None)
    if which == "best":
        meta["selected"] = (
            f"best of the periodic deterministic evaluations (eval env seed {meta['seed'] + 10_000}, "
            f"disjoint from the benchmark's seeds), at step {meta['best_step']} of "
            f"{ser.read_config(run)['timesteps']}"
        )
    else:
        meta["selected"] = "final model"

    def fill(tmp: Path) -> None:
        for f in (ser.POLICY_FILE, ser.NORM_FILE):
            if (src / f).exists():
                atomic_write(tmp / f, (src / f).read_bytes())
        atomic_write(tmp / ser.CONFIG_FILE, json.dumps(meta, indent=1) + "\n")
        for f in ("curve.png", "evaluations.npz", "monitor.csv"):
            if (run / f).exists():
                atomic_write(tmp / f, (run / f).read_bytes())

    if dest.exists():
        raise ValueError(f"dest={str(dest)!r} already exists; allowed: a new folder")
    return ser.write_folder(dest, fill)


def plot_curve(run: str | Path) -> Path | None:
    """Training curve: monitor episode returns (dots, and their moving median) and the periodic
    deterministic evaluations, on a symlog axis with labelled ticks at 1, 2, 5 x 10^k (a narrow
    range: 1-9 x 10^k, or linear steps)."""
    from matplotlib.ticker import FixedLocator, FuncFormatter, MaxNLocator, NullLocator

    from riser_gym.files import subplots

    run = Path(run)
    fig, ax = subplots(figsize=(7, 4))
    ys = []
    mon = run / "monitor.csv"
    if mon.exists():
        with open(mon, newline="") as f:
            rows = [r for r in csv.reader(f) if r and not r[0].startswith("#")][1:]
        if rows:
            r = np.array([float(x[0]) for x in rows])
            steps = np.cumsum([float(x[1]) for x in rows])
            ax.plot(steps, r, ".", ms=2.5, alpha=0.35, color="#8C8C8C", label="training episode (return)")
            k = max(1, min(51, len(r) // 10) | 1)
            if len(r) >= 5:
                med = np.array([np.median(r[max(0, i - k // 2) : i + k // 2 + 1]) for i in range(len(r))])
                ax.plot(steps, med, "-", lw=1.2, color="k", label=f"training: moving median of {k} episodes")
            ys.append(r)
    ev = run / "evaluations.npz"
    if ev.exists():
        d = np.load(ev)
        res = d["results"].mean(axis=1)
        ax.plot(d["timesteps"], res, "-o", ms=3.5, color="#D55E00", label="evaluation (deterministic, mean)")
        ys.append(res)
    ax.set_xlabel("environment steps")
    ax.set_ylabel("episode return (symlog scale)")
    y = np.concatenate(ys) if ys else np.array([-1.0, 1.0])
    y = y[np.isfinite(y)] if np.isfinite(y).any() else np.array([-1.0, 1.0])
    lo, hi = float(y.min()), float(y.max())
    mag = max(abs(lo), abs(hi), 1.0)
    linthresh = max(1.0, 10.0 ** np.floor(np.log10(mag)) / 100)  # below the data: all of it on the log part
    ax.set_yscale("symlog", linthresh=linthresh)  # early failures cost ~1e5, good policies ~ -500
    ylo, yhi = ax.get_ylim()  # the data's range with matplotlib's margins
    # 1, 2, 5 x 10^k from the smallest return up, none inside half the linear band but 0 (crowded)
    small = max(float(np.abs(y).min()), linthresh / 2)
    decades = range(int(np.floor(np.log10(small))), int(np.ceil(np.log10(mag))) + 1)
    inside, decimals = [], 0
    for mantissas in ((1, 2, 5), range(1, 10)):  # a narrow range: 1-9 x 10^k
        ticks = {s * m * 10.0**e for s in (1, -1) for m in mantissas for e in decades} | {0.0}
        inside = [t for t in ticks if ylo <= t <= yhi and (t == 0 or abs(t) >= linthresh / 2)]
        if len(inside) >= 4:
            break
    if len(inside) < 3:  # narrower still: linear steps of 1, 2, 2.5, 5 x 10^k
        steps = MaxNLocator(5).tick_values(ylo, yhi)
        inside = [float(t) for t in steps if ylo <= t <= yhi]
        step = float(steps[1] - steps[0])
        decimals = next((d for d in range(12) if abs(round(step, d) - step) <= 1e-9 * step), 12)
    ax.yaxis.set_major_locator(FixedLocator(sorted(inside)))
    ax.set_ylim(ylo, yhi)
    ax.yaxis.set_minor_locator(NullLocator())
    ax.yaxis.set_major_formatter(
        FuncFormatter(
            lambda v, _: (
                f"{v:,.{decimals}f}".replace("-", "\u2212")
                if abs(v) >= 1 or v == 0
                else f"{v:g}".replace("-", "\u2212")
            )
        )
    )
    ax.grid(axis="y", color="0.9", lw=0.6)
    ax.set_axisbelow(True)
    ax.set_title(f"{run.name}: training curve", fontsize=10)
    if ys:
        ax.legend(fontsize=7.5, loc="best")
    else:  # a run shorter than one episode, without evaluations
        ax.text(0.5, 0.5, "no finished episode or evaluation yet", ha="center", transform=ax.transAxes)
    fig.tight_layout()
    path = run / "curve.png"
    save_figure(fig, path, dpi=100)
    return path
