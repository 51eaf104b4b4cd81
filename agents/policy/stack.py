"""The SB3 env stack of training and of ``agents.load_sb3``: the batched env -> [PrivilegedObs] ->
VecMonitor (appending its episode log) -> [EnergyShaping] -> VecFrameStack -> VecNormalize."""

from __future__ import annotations

import csv
import io
import json
from pathlib import Path

from agents.policy import serialization as ser
from agents.policy.vec_env import PRIVILEGED_LAYOUT, EnergyShaping, PrivilegedObs, RiserSB3VecEnv
from riser_gym.files import append_line
from riser_gym.registration import ENV_ID

#: the implementations of the stack: SB3's wrappers, or the same on whole arrays
STACKS = ("sb3", "array")


class MonitorWriter:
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

    def write_rows(self, epinfos: list[dict]) -> None:
        """Several rows in one append (the episodes that ended in one step)."""
        if epinfos:
            buf = io.StringIO()
            w = csv.DictWriter(buf, fieldnames=("r", "l", "t"), lineterminator="\n")
            for ep in epinfos:
                w.writerow({k: ep[k] for k in ("r", "l", "t")})
            append_line(self.path, buf.getvalue())

    def close(self) -> None:
        pass


def monitor_t_start(path: Path) -> float | None:
    try:
        with open(path) as f:
            first = f.readline()
        return float(json.loads(first[1:])["t_start"]) if first.startswith("#") else None
    except (OSError, ValueError, KeyError, TypeError):
        return None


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
    stack: str = "sb3",
):
    """The SB3 training stack: batched env -> [PrivilegedObs] -> VecMonitor -> VecFrameStack ->
    VecNormalize (``stack="sb3"``), or the same on whole arrays (``stack="array"``:
    :class:`agents.policy.array_stack.ArrayStack` -> VecNormalize).

    VecMonitor records the env's own reward; shaping (training only) is applied below it. An
    existing ``monitor_file`` is appended to (its clock continues). ``norm_state``: saved
    normalisation (``normalization.json``) to continue from.
    """
    from stable_baselines3.common.vec_env import VecFrameStack, VecMonitor

    if stack not in STACKS:
        raise ValueError(f"stack={stack!r}; allowed: {', '.join(map(repr, STACKS))}")
    if stack == "array":
        from agents.policy.array_stack import ArrayStack

        venv = ArrayStack(
            n_envs, env_kwargs, frame_stack, privileged, privileged_layout or PRIVILEGED_LAYOUT,
            energy_shaping if training else 0.0, gamma,
        )  # fmt: skip
        venv.seed(seed)
        if monitor_file is not None:
            venv.t_start = monitor_t_start(Path(monitor_file)) or venv.t_start
            venv.monitor = MonitorWriter(Path(monitor_file), venv.t_start)
        return _normalized(venv, norm, norm_state, training)
    venv = RiserSB3VecEnv(n_envs, **env_kwargs)
    venv.seed(seed)
    if privileged:
        venv = PrivilegedObs(venv, layout=privileged_layout or PRIVILEGED_LAYOUT)
    venv = VecMonitor(venv)  # the env's own reward
    if monitor_file is not None:
        venv.t_start = monitor_t_start(Path(monitor_file)) or venv.t_start
        venv.results_writer = MonitorWriter(Path(monitor_file), venv.t_start)
    if energy_shaping:  # the eval env gets it too (coef 0) so wrapper stacks match for syncing
        venv = EnergyShaping(venv, energy_shaping if training else 0.0, gamma)
    if frame_stack > 1:
        venv = VecFrameStack(venv, frame_stack)
    return _normalized(venv, norm, norm_state, training)


def _normalized(venv, norm: dict | None, norm_state: dict | None, training: bool):
    from stable_baselines3.common.vec_env import VecNormalize

    if norm_state is not None:
        venv = ser.vecnormalize_from_json(venv, norm_state, training=training)
    elif norm is not None:
        venv = VecNormalize(venv, training=training, **norm)
    if not training and isinstance(venv, VecNormalize):
        venv.norm_reward = False
    return venv
