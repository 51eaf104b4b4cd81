"""A run's resume state beside its agent: the optimizer and counters (``training_state.pt``), SAC's
replay buffer (``replay_buffer.npz``), SBX's train states (``sbx_state.msgpack``), and the run's
states in order (top level and ``checkpoints/step_<N>/``)."""

from __future__ import annotations

import io
import json
import os
import sys
import tempfile
from pathlib import Path

import numpy as np

from agents.policy import serialization as ser
from agents.policy.sbx_weights import is_sbx
from agents.policy.serialization import BUFFER_FILE, CONFIG_FILE, POLICY_FILE, SBX_STATE_FILE, STATE_FILE
from riser_gym.files import atomic_write

_BUFFER_FIELDS = ("observations", "next_observations", "actions", "rewards", "dones", "timeouts")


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
    """An agent folder (:func:`agents.policy.serialization.save_agent`) plus what resuming needs; config.json is written last."""
    import torch

    dest = Path(dest)
    if replay_buffer and getattr(model, "replay_buffer", None) is not None:
        with tempfile.TemporaryDirectory(dir=dest, prefix=".buffer.") as tmp:
            _write_buffer(Path(tmp) / BUFFER_FILE, model)
            os.replace(Path(tmp) / BUFFER_FILE, dest / BUFFER_FILE)
    if is_sbx(model):
        from agents.training import sbx

        atomic_write(dest / SBX_STATE_FILE, sbx.state_bytes(model))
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
    return ser.save_agent(dest, model, norm, {**config, "training_state": counters})


def load_run_state(model, folder: str | Path, config: dict) -> None:
    """Set ``model``'s parameters, optimizer states, counters and replay buffer from a run state."""
    import torch

    folder = Path(folder)
    if is_sbx(model):
        from agents.training import sbx

        sbx.load_state(model, (folder / SBX_STATE_FILE).read_bytes())
        state = {}
    else:
        import pickle

        path = folder / STATE_FILE
        try:  # weights_only: tensors and plain containers only; anything else is refused, not run
            state = torch.load(io.BytesIO(ser.read_file(path)), map_location=model.device, weights_only=True)
            model.set_parameters(state["params"], exact_match=True, device=model.device)
        except (pickle.UnpicklingError, RuntimeError, EOFError, KeyError, TypeError, AttributeError) as e:
            msg = str(e).splitlines()[0][:160] if str(e) else ""
            raise ValueError(
                f"{path} is damaged or not a training state ({type(e).__name__}: {msg}); allowed: the file "
                f"riser-gym saved (resume from a checkpoint in {folder / 'checkpoints'} or start with --force)"
            ) from None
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
    if not ser.is_legacy(src):
        raise ValueError(
            f"src={str(src)!r} is not a legacy run folder (allowed: a folder with model.zip and config.json)"
        )
    if dest.exists() and (dest.is_symlink() or any(dest.iterdir())):
        raise ValueError(f"--out {dest} already exists and is not empty; allowed: a new folder")

    def fill(tmp: Path) -> None:
        _convert_one(src, tmp, training_state)
        if ser.is_legacy(src / "best"):
            (tmp / "best").mkdir()
            _convert_one(src / "best", tmp / "best", False, parent_config=ser.read_config(src))

    if dest.exists():
        dest.rmdir()
    return ser.write_folder(dest, fill)


def _convert_one(src: Path, dest: Path, training_state: bool, parent_config: dict | None = None) -> None:
    cfg_path = src / CONFIG_FILE
    config = json.loads(cfg_path.read_text()) if cfg_path.exists() else dict(parent_config or {})
    model, norm = ser.load_legacy(src, trust_pickle=True, config=config)
    for p in sorted(src.iterdir()):
        if (
            p.is_file()
            and not p.is_symlink()
            and p.name not in ser.LEGACY_FILES + (CONFIG_FILE,)
            and p.suffix not in (".pkl", ".zip")
        ):
            atomic_write(dest / p.name, p.read_bytes())
    config.pop("machine", None)  # old configs claimed a fixed machine string
    if training_state:
        save_run_state(dest, model, norm, config, replay_buffer=False)
    else:
        ser.save_agent(dest, model, norm, config)
