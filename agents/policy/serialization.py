"""The run format of trained agents: nothing in it can run code when it is loaded.

An agent folder holds

* ``policy.safetensors``: the SB3 policy's ``state_dict`` (safetensors: tensors only);
* ``normalization.json``: the VecNormalize statistics and settings;
* ``config.json``: the run's settings plus ``policy``, the JSON description the policy is rebuilt
  from (class alias, spaces, constructor keyword arguments; classes by allowlisted names).

A resumable run state adds ``training_state.pt`` (``model.get_parameters()`` and SAC's
``log_ent_coef``, tensors and plain containers, read with ``torch.load(weights_only=True)``), the
counters under ``config.json["training_state"]`` and, for SAC, ``replay_buffer.npz`` (read with
``allow_pickle=False``); an SBX SAC's train states are in ``sbx_state.msgpack``
(:mod:`agents.training.sbx`); the resume state is :mod:`agents.training.run_state`'s.

Legacy run folders (``model.zip``, ``vecnormalize.pkl``) are unpickled only by
:func:`load_legacy` and :func:`convert_legacy_run`, which need ``trust_pickle=True``.
"""

from __future__ import annotations

import json
import os
import shutil
import tempfile
from pathlib import Path

import numpy as np

from riser_gym.errors import MissingExtra
from riser_gym.files import atomic_write

POLICY_FILE = "policy.safetensors"
NORM_FILE = "normalization.json"
CONFIG_FILE = "config.json"
STATE_FILE = "training_state.pt"
BUFFER_FILE = "replay_buffer.npz"
SBX_STATE_FILE = "sbx_state.msgpack"  # an SBX SAC's train states (agents.training.sbx)
LEGACY_FILES = ("model.zip", "vecnormalize.pkl")
FORMAT = "riser-gym-safe-1"

# torch.nn activations allowed by name (config.json and the YAML policy_kwargs)
ACTIVATIONS = ("ReLU", "Tanh", "ELU", "LeakyReLU", "GELU", "SiLU")
_OPTIMIZERS = ("Adam", "AdamW", "RMSprop", "SGD")
_FEATURES = ("FlattenExtractor",)

CONVERT_HINT = "riser-gym convert-run {src} --out {src}_safe --trust-pickle"


class LegacyRunError(ValueError):
    """A pickle-based run folder was given without ``trust_pickle``."""


# ---- reading a folder's files: regular files only, bounded -----------------------------------

#: the most bytes a JSON file of an agent folder may have (config.json and normalization.json hold
#: a few kB; 16 MiB leaves room and stays far below any machine's memory)
JSON_BYTES = 16 << 20


def tensor_bytes() -> int:
    """The most bytes a tensor file (policy.safetensors, estimator.pt) may have: half the machine's
    memory (:func:`agents.policy.limits.memory_budget`)."""
    from agents.policy.limits import memory_budget

    return memory_budget()


def read_file(path: str | Path, cap: int | None = None) -> bytes:
    """The bytes of ``path`` if it is a regular file (not a symlink, FIFO or device: it is opened
    without following links and never blocks) of at most ``cap`` bytes (default
    :func:`tensor_bytes`); else a ValueError naming the file and the rule."""
    import stat

    path = Path(path)
    cap = tensor_bytes() if cap is None else cap
    flags = os.O_RDONLY | getattr(os, "O_NOFOLLOW", 0) | getattr(os, "O_NONBLOCK", 0)
    try:
        fd = os.open(path, flags)
    except FileNotFoundError:
        raise
    except OSError as e:  # ELOOP: a symlink
        kind = "a symlink" if path.is_symlink() else f"not readable ({e.strerror})"
        raise ValueError(f"{path} is {kind}; allowed: a regular file in the agent folder") from None
    with os.fdopen(fd, "rb") as f:
        st = os.fstat(f.fileno())
        if not stat.S_ISREG(st.st_mode):
            raise ValueError(
                f"{path} is not a regular file (a FIFO, device or folder); allowed: a regular file"
            )
        if st.st_size > cap:
            raise ValueError(f"{path} has {st.st_size} bytes; allowed: at most {cap} (see its rule)")
        data = f.read(cap + 1)
    if len(data) > cap:
        raise ValueError(f"{path} has more than {cap} bytes; allowed: at most {cap}")
    return data


def read_json(path: str | Path, cap: int = JSON_BYTES):
    """The JSON in ``path`` (:func:`read_file`, at most :data:`JSON_BYTES`); a ValueError if it is
    not JSON or nests too deeply."""
    data = read_file(path, cap)
    try:
        return json.loads(data)
    except (ValueError, RecursionError) as e:
        raise ValueError(f"{path} is not valid JSON ({type(e).__name__})") from None


def check_tensors(module, state: dict, what: str) -> None:
    """ValueError unless ``state`` has exactly ``module``'s parameter and buffer names, each with
    the dtype and shape the config builds (a tensor of another dtype would be cast, or fail at
    ``predict``)."""
    want = module.state_dict()
    missing, extra = sorted(set(want) - set(state)), sorted(set(state) - set(want))
    if missing or extra:
        raise ValueError(
            f"{what}: tensors missing {missing[:3]} / unexpected {extra[:3]}; allowed: those of its config"
        )
    for k, t in want.items():
        v = state[k]
        if v.dtype != t.dtype or tuple(v.shape) != tuple(t.shape):
            raise ValueError(
                f"{what}: tensor {k!r} is {v.dtype} {tuple(v.shape)}; allowed: {t.dtype} {tuple(t.shape)} "
                "(what its config builds)"
            )


def load_tensors(path: str | Path, module, what: str | None = None) -> None:
    """Load the safetensors file ``path`` into ``module`` after :func:`check_tensors`."""
    from safetensors import SafetensorError
    from safetensors.torch import load

    try:
        state = load(read_file(path))
    except SafetensorError as e:
        raise ValueError(f"{path} is not a safetensors file ({str(e).splitlines()[0][:120]})") from None
    check_tensors(module, state, what or str(path))
    module.load_state_dict(state, strict=True)


#: the most parameters a policy's config may ask for: 4 bytes each, 4 copies (the parameters, the
#: gradient, the optimizer's two moments) within half the machine's memory
def max_parameters() -> int:
    from agents.policy.limits import memory_budget

    return memory_budget() // 16


def check_policy_size(spec: dict) -> None:
    """ValueError if the policy ``spec`` (:func:`policy_spec`) would need more parameters than
    :func:`max_parameters`, estimated before anything is allocated: every layer counted as wide
    as the widest of the observation, the action and the ``net_arch``/LSTM widths."""
    kw = spec.get("kwargs", {}) if isinstance(spec, dict) else {}
    widths = []

    def collect(x):
        if isinstance(x, bool):
            return
        if isinstance(x, (int, float)):
            widths.append(x)
        elif isinstance(x, dict):
            for v in x.values():
                collect(v)
        elif isinstance(x, (list, tuple)):
            for v in x:
                collect(v)

    collect(kw.get("net_arch", []))
    for k in ("lstm_hidden_size", "features_dim"):
        if k in kw:
            collect(kw[k])
    n_lstm = kw.get("n_lstm_layers", 0)
    lstm = isinstance(n_lstm, int) and not isinstance(n_lstm, bool) and n_lstm > 0
    layers = len(widths) + 2 + (8 * n_lstm if lstm else 0)  # an LSTM layer: 4 gates, 2 weights
    for sp in ("observation_space", "action_space"):
        shape = spec.get(sp, {}).get("shape", []) if isinstance(spec.get(sp), dict) else []
        widths.append(float(np.prod(shape)) if all(isinstance(d, int) and d > 0 for d in shape) else 1.0)
    if any(not (w >= 0) for w in widths):  # also nan
        raise ValueError(f"policy widths {widths}; allowed: sizes >= 0")
    w = max(widths)
    need = 4 * layers * w * w  # actor, critic (and twin critics): an upper estimate
    if need > max_parameters():
        raise ValueError(
            f"policy net_arch/widths {kw.get('net_arch')!r} need about {need:.3g} parameters; allowed: at most "
            f"{max_parameters():.3g} (16 bytes each within half the machine's memory)"
        )


def _algo_classes():
    from stable_baselines3 import PPO, SAC

    algos = {"ppo": PPO, "sac": SAC}
    try:
        from sb3_contrib import RecurrentPPO

        algos["ppo_lstm"] = RecurrentPPO
    except ImportError:  # an agent of ppo_lstm then says what to install (build_policy)
        pass
    return algos


# the policy class each algorithm's agents are saved with
POLICY_CLASSES = {"ppo": "MlpPolicy", "sac": "MlpPolicy", "ppo_lstm": "MlpLstmPolicy"}
# besides it, these (agents' own classes, by name: nothing else is imported)
OWN_POLICIES = {"ppo": ("SignEquivariantPolicy", "AsymmetricActorCriticPolicy")}


def _own_policy(name: str):
    from agents.policy.asymmetric import AsymmetricActorCriticPolicy
    from agents.policy.equivariant import SignEquivariantPolicy

    return {c.__name__: c for c in (SignEquivariantPolicy, AsymmetricActorCriticPolicy)}[name]


def activation(name: str):
    """The ``torch.nn`` activation class called ``name`` (one of :data:`ACTIVATIONS`)."""
    import torch.nn as nn

    if name not in ACTIVATIONS:
        raise ValueError(f"activation_fn={name!r} is not allowed; allowed: {list(ACTIVATIONS)}")
    return getattr(nn, name)


# ---- spaces and policy description -------------------------------------------------------------


def _bound(a: np.ndarray):
    flat = np.asarray(a, np.float64).ravel()
    vals = flat[:1] if np.all(flat == flat[0]) else flat
    out = [v if np.isfinite(v) else ("inf" if v > 0 else "-inf") for v in vals.tolist()]
    return out[0] if len(out) == 1 else out


def space_to_json(space) -> dict:
    from gymnasium import spaces

    if not isinstance(space, spaces.Box):
        raise ValueError(f"space={space!r} is not supported; allowed: gymnasium.spaces.Box")
    return {
        "type": "Box",
        "shape": list(space.shape),
        "dtype": str(space.dtype),
        "low": _bound(space.low),
        "high": _bound(space.high),
    }


def space_from_json(d: dict):
    from gymnasium import spaces

    if d.get("type") != "Box":
        raise ValueError(f"space type={d.get('type')!r} is not supported; allowed: 'Box'")

    def arr(v):
        return np.broadcast_to(np.asarray(v, np.float64), d["shape"]).astype(d["dtype"])

    return spaces.Box(
        low=arr(d["low"]), high=arr(d["high"]), shape=tuple(d["shape"]), dtype=np.dtype(d["dtype"])
    )


def torch_policy(model):
    """``model``'s SB3 torch policy (for an SBX SAC, its weights in SB3's ``SACPolicy``)."""
    from agents.policy import sbx_weights

    return sbx_weights.torch_policy(model) if sbx_weights.is_sbx(model) else model.policy


def policy_spec(model, policy=None) -> dict:
    """JSON description of ``policy`` (default: :func:`torch_policy`), the policy of ``model``:
    enough to rebuild it with :func:`build_policy`."""
    algo = {"PPO": "ppo", "SAC": "sac", "RecurrentPPO": "ppo_lstm"}[type(model).__name__]
    policy = torch_policy(model) if policy is None else policy
    params = policy._get_constructor_parameters()
    kwargs = {}
    for k, v in params.items():
        if k in ("observation_space", "action_space", "lr_schedule"):
            continue
        if isinstance(v, type):
            v = v.__name__
        kwargs[k] = v
    if algo == "ppo_lstm":  # not among sb3-contrib's constructor parameters
        pol = policy
        kwargs.update(
            lstm_hidden_size=pol.lstm_actor.hidden_size,
            n_lstm_layers=pol.lstm_actor.num_layers,
            shared_lstm=pol.shared_lstm,
            enable_critic_lstm=pol.enable_critic_lstm,
            lstm_kwargs=pol.lstm_kwargs,
        )
    json.dumps(kwargs)  # everything left is plain JSON
    own = type(policy).__name__
    return {
        "algo": algo,
        "policy_class": own if own in OWN_POLICIES.get(algo, ()) else POLICY_CLASSES[algo],
        "observation_space": space_to_json(model.observation_space),
        "action_space": space_to_json(model.action_space),
        "kwargs": kwargs,
    }


def _resolve_classes(kwargs: dict) -> dict:
    import torch
    from stable_baselines3.common import torch_layers

    kw = dict(kwargs)
    if "activation_fn" in kw:
        kw["activation_fn"] = activation(kw["activation_fn"])
    if "optimizer_class" in kw:
        if kw["optimizer_class"] not in _OPTIMIZERS:
            raise ValueError(
                f"optimizer_class={kw['optimizer_class']!r} is not allowed; allowed: {list(_OPTIMIZERS)}"
            )
        kw["optimizer_class"] = getattr(torch.optim, kw["optimizer_class"])
    if "features_extractor_class" in kw:
        if kw["features_extractor_class"] not in _FEATURES:
            raise ValueError(
                f"features_extractor_class={kw['features_extractor_class']!r} is not allowed; "
                f"allowed: {list(_FEATURES)}"
            )
        kw["features_extractor_class"] = getattr(torch_layers, kw["features_extractor_class"])
    return kw


def policy_class(spec: dict):
    """The SB3 policy class of :func:`policy_spec`'s description (only the allowed ones)."""
    algos = _algo_classes()
    if spec.get("algo") == "ppo_lstm" and "ppo_lstm" not in algos:
        raise MissingExtra("this agent is a RecurrentPPO (algo 'ppo_lstm'): pip install sb3-contrib")
    if spec.get("algo") not in algos:
        raise ValueError(f"policy algo={spec.get('algo')!r} is unknown; allowed: {sorted(algos)}")
    wanted = (POLICY_CLASSES[spec["algo"]], *OWN_POLICIES.get(spec["algo"], ()))
    if spec.get("policy_class") not in wanted:
        raise ValueError(
            f"policy_class={spec.get('policy_class')!r} is not supported for algo {spec['algo']!r}; "
            f"allowed: {', '.join(map(repr, wanted))}"
        )
    name = spec["policy_class"]
    return algos[spec["algo"]].policy_aliases[name] if name == wanted[0] else _own_policy(name)


def build_policy(spec: dict):
    """A fresh SB3 policy (CPU, eval mode) from :func:`policy_spec`'s description."""
    policy = policy_class(spec)(
        space_from_json(spec["observation_space"]),
        space_from_json(spec["action_space"]),
        lr_schedule=lambda _: 0.0,
        **_resolve_classes(spec["kwargs"]),
    )
    policy.set_training_mode(False)
    return policy


# ---- observation normalisation ----------------------------------------------------------------


def _rms_to_json(rms) -> dict:
    return {
        "mean": np.asarray(rms.mean, np.float64).tolist(),
        "var": np.asarray(rms.var, np.float64).tolist(),
        "count": float(rms.count),
    }


def normalization_to_json(vn) -> dict:
    """The statistics and settings of a ``VecNormalize`` (JSON, exact: floats round-trip)."""
    if getattr(vn, "norm_obs_keys", None):
        raise ValueError("VecNormalize with norm_obs_keys (dict observations) is not supported")
    return {
        "norm_obs": bool(vn.norm_obs),
        "norm_reward": bool(vn.norm_reward),
        "clip_obs": float(vn.clip_obs),
        "clip_reward": float(vn.clip_reward),
        "gamma": float(vn.gamma),
        "epsilon": float(vn.epsilon),
        "obs_rms": _rms_to_json(vn.obs_rms),
        "ret_rms": _rms_to_json(vn.ret_rms),
    }


class ObsNormalizer:
    """``VecNormalize.normalize_obs`` of frozen statistics (the same arithmetic, bitwise)."""

    def __init__(self, d: dict):
        self.norm_obs = bool(d["norm_obs"])
        self.clip_obs = float(d["clip_obs"])
        self.epsilon = float(d["epsilon"])
        self.mean = np.asarray(d["obs_rms"]["mean"], np.float64)
        self.var = np.asarray(d["obs_rms"]["var"], np.float64)

    def normalize_obs(self, obs: np.ndarray) -> np.ndarray:
        if not self.norm_obs:
            return obs.copy()
        return np.clip(
            (obs - self.mean) / np.sqrt(self.var + self.epsilon), -self.clip_obs, self.clip_obs
        ).astype(np.float32)


def vecnormalize_from_json(venv, d: dict, training: bool = True):
    """A ``VecNormalize`` around ``venv`` with the saved settings and statistics."""
    from stable_baselines3.common.vec_env import VecNormalize

    vn = VecNormalize(
        venv,
        training=training,
        norm_obs=d["norm_obs"],
        norm_reward=d["norm_reward"],
        clip_obs=d["clip_obs"],
        clip_reward=d["clip_reward"],
        gamma=d["gamma"],
        epsilon=d["epsilon"],
    )
    for name in ("obs_rms", "ret_rms"):
        rms = getattr(vn, name)
        rms.mean = np.asarray(d[name]["mean"], np.float64).reshape(np.shape(rms.mean))
        rms.var = np.asarray(d[name]["var"], np.float64).reshape(np.shape(rms.var))
        rms.count = float(d[name]["count"])
    return vn


def find_vecnormalize(venv):
    """The ``VecNormalize`` in a wrapper stack, or None."""
    from stable_baselines3.common.vec_env import VecNormalize

    while venv is not None:
        if isinstance(venv, VecNormalize):
            return venv
        venv = getattr(venv, "venv", None)
    return None


# ---- writing -----------------------------------------------------------------------------------


def _json_bytes(d: dict) -> str:
    return json.dumps(d, indent=1, allow_nan=False) + "\n"


def save_agent(dest: str | Path, model, norm, config: dict) -> Path:
    """Write policy.safetensors, normalization.json (if ``norm``) and config.json (plus ``policy``)."""
    from safetensors.torch import save

    dest = Path(dest)
    policy = torch_policy(model)
    sd = {k: v.detach().cpu().clone().contiguous() for k, v in policy.state_dict().items()}
    atomic_write(dest / POLICY_FILE, save(sd))
    if norm is not None:
        atomic_write(dest / NORM_FILE, _json_bytes(normalization_to_json(norm)))
    cfg = {**config, "format": FORMAT, "policy": policy_spec(model, policy)}
    atomic_write(dest / CONFIG_FILE, _json_bytes(cfg))
    return dest


def write_folder(dest: str | Path, fill) -> Path:
    """Create folder ``dest`` all at once: ``fill(tmp)`` writes a hidden temporary sibling, which is
    then renamed to ``dest`` (an existing ``dest`` is swapped out and removed)."""
    dest = Path(dest)
    dest.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(dir=dest.parent, prefix=f".{dest.name}.tmp-"))
    try:
        fill(tmp)
        os.chmod(tmp, 0o755)
        old = None
        if dest.exists() or dest.is_symlink():
            old = Path(tempfile.mkdtemp(dir=dest.parent, prefix=f".{dest.name}.old-"))
            os.replace(dest, old / "x") if dest.is_symlink() else os.rename(dest, old / "x")
        os.rename(tmp, dest)
        if old is not None:
            shutil.rmtree(old)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    return dest


# ---- reading -----------------------------------------------------------------------------------


def read_config(folder: str | Path) -> dict:
    path = Path(folder) / CONFIG_FILE
    if not path.exists() and not path.is_symlink():
        raise FileNotFoundError(f"{path} is missing: not a riser-gym run folder")
    config = read_json(path)
    if not isinstance(config, dict):
        raise ValueError(f"{path} holds a {type(config).__name__}; allowed: an object of settings")
    return config


def is_legacy(folder: str | Path) -> bool:
    """A pickle-based run folder (model.zip, no policy.safetensors)."""
    folder = Path(folder)
    return (folder / "model.zip").exists() and not (folder / POLICY_FILE).exists()


def legacy_error(folder: str | Path) -> LegacyRunError:
    return LegacyRunError(
        f"{folder} is a legacy run folder (model.zip/vecnormalize.pkl): loading it unpickles files, which "
        "can run code from the folder. If you trust it, convert it once with "
        f"`{CONVERT_HINT.format(src=folder)}` (or pass trust_pickle=True)"
    )


def load_policy(folder: str | Path, config: dict | None = None):
    """(policy, ObsNormalizer or None) of a safe agent folder."""
    folder = Path(folder)
    config = read_config(folder) if config is None else config
    if "policy" not in config or not (folder / POLICY_FILE).exists():
        raise FileNotFoundError(f"{folder} has no {POLICY_FILE} with a 'policy' entry in {CONFIG_FILE}")
    from agents.policy.asymmetric import check_saved_actor_index
    from agents.policy.equivariant import check_saved_flip_index

    check_saved_flip_index(config)
    check_saved_actor_index(config)
    check_policy_size(config["policy"])
    policy = build_policy(config["policy"])
    load_tensors(folder / POLICY_FILE, policy)
    policy.set_training_mode(False)
    norm_path = folder / NORM_FILE
    norm = ObsNormalizer(read_json(norm_path)) if norm_path.exists() or norm_path.is_symlink() else None
    return policy, norm


# ---- legacy (pickle) folders -------------------------------------------------------------------


def load_legacy(folder: str | Path, trust_pickle: bool = False, config: dict | None = None):
    """(SB3 model, VecNormalize or None) of a legacy folder. Unpickles: needs ``trust_pickle``."""
    import pickle

    folder = Path(folder)
    if not trust_pickle:
        raise legacy_error(folder)
    config = read_config(folder) if config is None else config
    model = _algo_classes()[config["algo"]].load(str(folder / "model.zip"), device="cpu")
    norm = None
    if (folder / "vecnormalize.pkl").exists():
        with open(folder / "vecnormalize.pkl", "rb") as f:
            norm = pickle.load(f)
        norm.training = False
    return model, norm
