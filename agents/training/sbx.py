"""SAC trained with SBX (the JAX implementation of the SB3 algorithms), saved as an SB3 torch policy.

A YAML with ``library: sbx`` trains SAC with ``sbx.SAC`` (optional extra ``sbx``). The saved agent
is the SB3 ``SACPolicy`` (torch) with SBX's weights copied in (:func:`torch_policy`: the same
layers, ReLU, log std clipped to [-20, 2], tanh squash), so loading, evaluating and benchmarking it
need neither JAX nor SBX. The resume state adds ``sbx_state.msgpack``: SBX's actor, critic and
entropy train states (parameters, target parameters, optimizer states) and its random keys, in
flax's msgpack serialization (arrays and plain containers; reading it runs no code).
"""

from __future__ import annotations

import os
import sys

import numpy as np

from agents.policy.config import RUN_KEYS, ZOO_KEYS, library_of, parse_policy_kwargs
from agents.policy.serialization import SBX_STATE_FILE as STATE_FILE
from riser_gym.errors import MissingExtra

LIBRARIES = ("sb3", "sbx")
# policy_kwargs keys both SBX's and SB3's SAC policies take, with the same meaning
POLICY_KWARGS = ("net_arch", "n_critics")
# gSDE's arguments: SBX's SAC has none, so a YAML may give them only off (use_sde false, freq -1)
GSDE = ("use_sde", "sde_sample_freq", "use_sde_at_warmup")
# SBX SAC arguments a YAML may not set: given by riser-gym train, objects, gSDE (SBX has none) and
# param_resets (its reset counter is not in the resume state)
NOT_YAML = (
    "self", "policy", "env", "tensorboard_log", "verbose", "seed", "device", "_init_setup_model",
    "replay_buffer_class", "action_noise", "param_resets", *GSDE,
)  # fmt: skip
INSTALL = 'pip install -e ".[sbx]"'
# XLA's Eigen kernels on one thread (its runtime keeps a small pool; pin the process for one core)
EIGEN_ONE_THREAD = "--xla_cpu_multi_thread_eigen=false"


def _allowed() -> list[str]:
    import inspect

    params = inspect.signature(_import_sbx().SAC.__init__).parameters
    return sorted(k for k in params if k not in NOT_YAML)


def check(algo: str, hp_raw: dict) -> None:
    """Refuse ``library`` values other than :data:`LIBRARIES`; with ``sbx``: an algorithm other
    than SAC (a policy other than ``MlpPolicy`` is refused by ``agents.training.train.algo_of``), gSDE,
    keys SBX's SAC does not take from a YAML (:data:`NOT_YAML`), ``policy_kwargs`` beyond
    :data:`POLICY_KWARGS` and ``n_critics`` < 1."""
    lib = library_of(hp_raw)
    if lib not in LIBRARIES:
        raise ValueError(f"library={lib!r}; allowed: {', '.join(map(repr, LIBRARIES))}")
    if lib == "sb3":
        return
    if algo != "sac":
        raise ValueError(f"library='sbx' with algo={algo!r}; allowed: algo 'sac'")
    sde = {k: hp_raw[k] for k in ("use_sde", "use_sde_at_warmup") if hp_raw.get(k)}
    if hp_raw.get("sde_sample_freq", -1) != -1:
        sde["sde_sample_freq"] = hp_raw["sde_sample_freq"]
    if sde:
        raise ValueError(
            f"library='sbx' with {sde}: SBX's SAC has no gSDE; allowed: leave them out or off "
            "(use_sde: false, sde_sample_freq: -1)"
        )
    if "param_resets" in hp_raw:
        raise ValueError(
            f"library='sbx' with param_resets={hp_raw['param_resets']!r}: its reset counter is not "
            "in the resume state; allowed: leave it out"
        )
    allowed = _allowed()
    run_keys = {*ZOO_KEYS, *RUN_KEYS} - {"init_log_std"}  # init_log_std needs init_from (refused)
    unknown = sorted(k for k in hp_raw if k not in {*allowed, *run_keys, *GSDE})
    if unknown:
        raise ValueError(
            f"library='sbx' with {unknown}: not hyperparameters of SBX's SAC; allowed: {allowed} "
            f"and {sorted(run_keys)}"
        )
    pk = parse_policy_kwargs(hp_raw.get("policy_kwargs", "dict()"))
    extra = sorted(set(pk) - set(POLICY_KWARGS))
    if extra:
        raise ValueError(f"library='sbx' with policy_kwargs keys {extra}; allowed: {list(POLICY_KWARGS)}")
    n = pk.get("n_critics", 2)
    if isinstance(n, bool) or not isinstance(n, int) or n < 1:
        raise ValueError(f"library='sbx' with policy_kwargs n_critics={n!r}; allowed: an integer >= 1")


def _import_sbx():
    if "jax" not in sys.modules:  # XLA reads its flags when jax is first imported
        flags = os.environ.get("XLA_FLAGS", "")
        if "xla_cpu_multi_thread_eigen" not in flags:
            os.environ["XLA_FLAGS"] = f"{flags} {EIGEN_ONE_THREAD}".strip()
    try:
        import sbx
    except ImportError:
        raise MissingExtra(f"library='sbx' needs SBX and JAX: {INSTALL}") from None
    return sbx


def make_model(venv, seed: int, verbose: int, tensorboard: str | None, **hp):
    """An ``sbx.SAC`` on ``venv`` (hyperparameters as in SB3's SAC, minus gSDE; an integer
    ``ent_coef`` as a float, as SBX needs). JAX runs on its default backend."""
    sbx = _import_sbx()
    for k in GSDE:  # off: check()
        hp.pop(k, None)
    if isinstance(hp.get("ent_coef"), int) and not isinstance(hp["ent_coef"], bool):
        hp["ent_coef"] = float(hp["ent_coef"])
    return sbx.SAC("MlpPolicy", venv, seed=seed, verbose=verbose, tensorboard_log=tensorboard, **hp)


def _states(model) -> dict:
    pol = model.policy
    return {
        "actor": pol.actor_state,
        "qf": pol.qf_state,
        "ent_coef": model.ent_coef_state,
        "key": model.key,
        "policy_key": pol.key,
        "noise_key": pol.noise_key,
    }


def state_bytes(model) -> bytes:
    """SBX's train states and random keys of ``model`` (flax msgpack)."""
    from flax import serialization

    return serialization.to_bytes(_states(model))


def load_state(model, data: bytes) -> None:
    """Set ``model``'s train states and random keys from :func:`state_bytes`' output."""
    import jax
    from flax import serialization

    target = _states(model)
    s = serialization.from_bytes(target, data)
    for (path, want), got in zip(
        jax.tree_util.tree_leaves_with_path(target), jax.tree_util.tree_leaves(s), strict=True
    ):
        g, w = np.asarray(got), np.asarray(want)
        if g.shape != w.shape or g.dtype.kind != w.dtype.kind or (w.dtype.kind == "f" and g.dtype != w.dtype):
            raise ValueError(
                f"{STATE_FILE}: {jax.tree_util.keystr(path)} has shape {g.shape} and dtype {g.dtype}; "
                f"this run's model needs {w.shape}, {w.dtype}"
            )
    pol = model.policy
    pol.actor_state, pol.qf_state, model.ent_coef_state = s["actor"], s["qf"], s["ent_coef"]
    model.key, pol.key, pol.noise_key = s["key"], s["policy_key"], s["noise_key"]
