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
(:mod:`agents.sbx_sac`).

Legacy run folders (``model.zip``, ``vecnormalize.pkl``) are unpickled only by
:func:`load_legacy` and :func:`convert_legacy_run`, which need ``trust_pickle=True``.
"""

from __future__ import annotations

import io
import json
import os
import shutil
import sys
import tempfile
from pathlib import Path

import numpy as np

from riser_gym.files import atomic_write
from riser_gym.params import MissingExtra

POLICY_FILE = "policy.safetensors"
NORM_FILE = "normalization.json"
CONFIG_FILE = "config.json"
STATE_FILE = "training_state.pt"
BUFFER_FILE = "replay_buffer.npz"
SBX_STATE_FILE = "sbx_state.msgpack"  # an SBX SAC's train states (agents.sbx_sac)
LEGACY_FILES = ("model.zip", "vecnormalize.pkl")
FORMAT = "riser-gym-safe-1"

# torch.nn activations allowed by name (config.json and the YAML policy_kwargs)
ACTIVATIONS = ("ReLU", "Tanh", "ELU", "LeakyReLU", "GELU", "SiLU")
_OPTIMIZERS = ("Adam", "AdamW", "RMSprop", "SGD")
_FEATURES = ("FlattenExtractor",)
_BUFFER_FIELDS = ("observations", "next_observations", "actions", "rewards", "dones", "timeouts")

CONVERT_HINT = "riser-gym convert-run {src} --out {src}_safe --trust-pickle"


class LegacyRunError(ValueError):
    """A pickle-based run folder was given without ``trust_pickle``."""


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
    from agents.asymmetric import AsymmetricActorCriticPolicy
    from agents.equivariant import SignEquivariantPolicy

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
    from agents import sbx_sac

    return sbx_sac.torch_policy(model) if sbx_sac.is_sbx(model) else model.policy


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


def _write_buffer(path: Path, model) -> None:
    rb = model.replay_buffer
    n = rb.buffer_size if rb.full else rb.pos
    arrays = {f: getattr(rb, f)[:n] for f in _BUFFER_FIELDS if getattr(rb, f, None) is not None}
    arrays["pos"] = np.array(rb.pos)
    arrays["full"] = np.array(rb.full)
    # a private, freshly made folder (see write_folder), so opening the path cannot follow a planted link
    fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL | getattr(os, "O_NOFOLLOW", 0), 0o644)
    with os.fdopen(fd, "wb") as f:
        np.savez(f, **arrays)


def save_run_state(dest: str | Path, model, norm, config: dict, replay_buffer: bool = True) -> Path:
    """An agent folder (:func:`save_agent`) plus what resuming needs; config.json is written last."""
    import torch

    dest = Path(dest)
    if replay_buffer and getattr(model, "replay_buffer", None) is not None:
        with tempfile.TemporaryDirectory(dir=dest, prefix=".buffer.") as tmp:
            _write_buffer(Path(tmp) / BUFFER_FILE, model)
            os.replace(Path(tmp) / BUFFER_FILE, dest / BUFFER_FILE)
    from agents import sbx_sac

    if sbx_sac.is_sbx(model):
        atomic_write(dest / SBX_STATE_FILE, sbx_sac.state_bytes(model))
    state = {"params": model.get_parameters()}  # empty for SBX (no torch modules)
    if getattr(model, "log_ent_coef", None) is not None:
        state["log_ent_coef"] = model.log_ent_coef.detach().cpu().clone()
    buf = io.BytesIO()
    torch.save(state, buf)
    atomic_write(dest / STATE_FILE, buf.getvalue())
    counters = {
        "num_timesteps": int(model.num_timesteps),
        "n_updates": int(getattr(model, "_n_updates", 0)),
        "episode_num": int(getattr(model, "_episode_num", 0)),
        "replay_buffer": bool(replay_buffer and (dest / BUFFER_FILE).exists()),
    }
    return save_agent(dest, model, norm, {**config, "training_state": counters})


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
    if not path.exists():
        raise FileNotFoundError(f"{path} is missing: not a riser-gym run folder")
    return json.loads(path.read_text())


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
    from safetensors.torch import load

    folder = Path(folder)
    config = read_config(folder) if config is None else config
    if "policy" not in config or not (folder / POLICY_FILE).exists():
        raise FileNotFoundError(f"{folder} has no {POLICY_FILE} with a 'policy' entry in {CONFIG_FILE}")
    from agents.asymmetric import check_saved_actor_index
    from agents.equivariant import check_saved_flip_index

    check_saved_flip_index(config)
    check_saved_actor_index(config)
    policy = build_policy(config["policy"])
    policy.load_state_dict(load((folder / POLICY_FILE).read_bytes()), strict=True)
    policy.set_training_mode(False)
    norm_path = folder / NORM_FILE
    norm = ObsNormalizer(json.loads(norm_path.read_text())) if norm_path.exists() else None
    return policy, norm


def load_run_state(model, folder: str | Path, config: dict) -> None:
    """Set ``model``'s parameters, optimizer states, counters and replay buffer from a run state."""
    import torch

    from agents import sbx_sac

    folder = Path(folder)
    if sbx_sac.is_sbx(model):
        sbx_sac.load_state(model, (folder / SBX_STATE_FILE).read_bytes())
        state = {}
    else:
        state = torch.load(folder / STATE_FILE, map_location=model.device, weights_only=True)
        model.set_parameters(state["params"], exact_match=True, device=model.device)
    if "log_ent_coef" in state:
        with torch.no_grad():
            model.log_ent_coef.copy_(state["log_ent_coef"])
    c = config["training_state"]
    model.num_timesteps = int(c["num_timesteps"])
    model._n_updates = int(c.get("n_updates", 0))
    model._episode_num = int(c.get("episode_num", 0))
    buf = folder / BUFFER_FILE
    rb = getattr(model, "replay_buffer", None)
    if rb is not None and not buf.exists():
        print(f"{folder} holds no {BUFFER_FILE}: the replay buffer starts empty", file=sys.stderr)
    elif rb is not None:
        with np.load(buf, allow_pickle=False) as d:
            for f in _BUFFER_FIELDS:
                if f in d and getattr(rb, f, None) is not None:
                    a = d[f]
                    getattr(rb, f)[: len(a)] = a
            rb.pos, rb.full = int(d["pos"]), bool(d["full"])


def run_states(run: str | Path) -> list[tuple[int, Path]]:
    """(timesteps, folder) of every complete run state in ``run`` (top level, checkpoints/step_*)."""
    run = Path(run)
    out = []
    folders = (
        [run] + sorted((run / "checkpoints").glob("step_*")) if (run / "checkpoints").is_dir() else [run]
    )
    for f in folders:
        cfg = f / CONFIG_FILE
        if not ((f / STATE_FILE).exists() and (f / POLICY_FILE).exists() and cfg.exists()):
            continue
        c = json.loads(cfg.read_text())
        sbx_missing = c.get("hyperparams", {}).get("library") == "sbx" and not (f / SBX_STATE_FILE).exists()
        if "training_state" in c and not sbx_missing:
            out.append((int(c["training_state"]["num_timesteps"]), f))
    return out


def latest_state(run: str | Path) -> tuple[int, Path] | None:
    """The run state with the most timesteps (the top level wins a tie), or None."""
    states = run_states(run)
    if not states:
        return None
    best = max(s[0] for s in states)
    return next(s for s in states if s[0] == best)


def prune_replay_buffers(run: str | Path, keep: Path) -> None:
    """Delete the replay buffers of ``run``'s states other than ``keep`` (bounds disk use)."""
    for _, f in run_states(run):
        if f.resolve() != Path(keep).resolve():
            (f / BUFFER_FILE).unlink(missing_ok=True)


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


def convert_legacy_run(
    src: str | Path, dest: str | Path, trust_pickle: bool = False, training_state: bool = True
) -> Path:
    """Write legacy run folder ``src`` (and its ``best/``) in the safe format to a new folder ``dest``.

    Unpickles ``src``: needs ``trust_pickle``. Other files (curve.png, evaluations.npz, monitor.csv,
    estimator.pt, ...) are copied; pickles are not. ``training_state`` also writes what resuming needs
    (parameters and optimizer states; a legacy SAC replay buffer is not kept).
    """
    src, dest = Path(src), Path(dest)
    if not trust_pickle:
        raise ValueError(
            f"trust_pickle=False: converting {src} unpickles its model.zip and vecnormalize.pkl, "
            "which can run code from that folder; pass --trust-pickle (trust_pickle=True) only for "
            "a folder you trust"
        )
    if not is_legacy(src):
        raise ValueError(
            f"src={str(src)!r} is not a legacy run folder (allowed: a folder with model.zip and config.json)"
        )
    if dest.exists() and (dest.is_symlink() or any(dest.iterdir())):
        raise ValueError(f"--out {dest} already exists and is not empty; allowed: a new folder")

    def fill(tmp: Path) -> None:
        _convert_one(src, tmp, training_state)
        if is_legacy(src / "best"):
            (tmp / "best").mkdir()
            _convert_one(src / "best", tmp / "best", False, parent_config=read_config(src))

    if dest.exists():
        dest.rmdir()
    return write_folder(dest, fill)


def _convert_one(src: Path, dest: Path, training_state: bool, parent_config: dict | None = None) -> None:
    cfg_path = src / CONFIG_FILE
    config = json.loads(cfg_path.read_text()) if cfg_path.exists() else dict(parent_config or {})
    model, norm = load_legacy(src, trust_pickle=True, config=config)
    for p in sorted(src.iterdir()):
        if (
            p.is_file()
            and not p.is_symlink()
            and p.name not in LEGACY_FILES + (CONFIG_FILE,)
            and p.suffix not in (".pkl", ".zip")
        ):
            atomic_write(dest / p.name, p.read_bytes())
    config.pop("machine", None)  # old configs claimed a fixed machine string
    if training_state:
        save_run_state(dest, model, norm, config, replay_buffer=False)
    else:
        save_agent(dest, model, norm, config)
