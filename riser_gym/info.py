"""The ``info`` schema of the envs: one key table, read from the kernel's info block.

Two levels (the env's ``info=`` argument): ``"standard"`` (default) and ``"full"`` (adds the
diagnostics that only a study of the actuator chain needs). :data:`KEYS` lists every key with
the info-block entry it comes from, its kind and its level; from it this module builds the single
env's dict (:func:`single_builder`: Python numbers and fresh arrays) and the vector env's arrays
with a leading env axis (:func:`info_arrays`). Units: see the env docstring.
"""

from __future__ import annotations

import functools
from collections.abc import Callable
from typing import Any, NamedTuple

import numpy as np

from riser_gym import layout as Y


class Key(NamedTuple):
    name: str
    entry: str  # the info-block entry (riser_gym.layout.INFO_FIELDS)
    part: slice | None  # the part of the entry (None: all of it)
    kind: str  # "float", "int", "array", "int_array", "flags", "status"
    level: str  # "standard" or "full"
    status: int = 0  # for kind "status": the status code it flags


def _row(k):  # row k of the 5 x 3 ``last`` entry
    return slice(3 * k, 3 * k + 3)


KEYS = (
    Key("t", "t", None, "float", "standard"),
    Key("energy", "energy", None, "float", "standard"),
    Key("top", "top", None, "array", "standard"),
    Key("max_deflection", "max_deflection", None, "float", "standard"),
    Key("u_command", "last", _row(Y.LAST.command), "array", "standard"),
    Key("u_applied", "last", _row(Y.LAST.applied), "array", "standard"),
    Key("quantizer_events", "events", None, "int_array", "standard"),
    Key("fault_u_h", "fault_u_h", None, "array", "standard"),
    Key("fault_u_f", "fault_u_f", None, "array", "standard"),
    Key("omega", "omega", None, "array", "standard"),
    Key("reward_riser", "reward_riser", None, "float", "standard"),
    Key("reward_top", "reward_top", None, "float", "standard"),
    Key("reward_effort", "reward_effort", None, "float", "standard"),
    Key("dp_force", "dp_force", None, "array", "standard"),
    Key("angle_top", "angle_top", None, "float", "standard"),
    Key("angle_bottom", "angle_bottom", None, "float", "standard"),
    Key("tension_min", "tension_min", None, "float", "standard"),
    Key("stress_ratio", "stress_ratio", None, "float", "standard"),
    Key("stroke", "stroke", None, "float", "standard"),
    Key("offset_pct", "offset_pct", None, "float", "standard"),
    Key("limit", "limit", None, "int", "standard"),
    Key("reward_angle_mean", "reward_angle_mean", None, "float", "standard"),
    Key("reward_angle_peak", "reward_angle_peak", None, "float", "standard"),
    Key("diverged", "status", None, "status", "standard", Y.DIVERGED),
    Key("unsafe", "status", None, "status", "standard", Y.UNSAFE),
    Key("u_saturated", "last", _row(Y.LAST.saturated), "array", "full"),
    Key("u_quantized", "last", _row(Y.LAST.quantized), "array", "full"),
    Key("saturated_samples", "saturated", None, "int_array", "full"),
    Key("fault_u_h_active", "fault_active", slice(0, 3), "flags", "full"),
    Key("fault_u_f_active", "fault_active", slice(3, 6), "flags", "full"),
    Key("substeps", "substeps", None, "int", "full"),
)
INFO_LEVELS = ("standard", "full")
#: the keys that ``info="full"`` adds to the standard ones
FULL_ONLY = tuple(k.name for k in KEYS if k.level == "full")


def keys(level: str = "standard") -> tuple[Key, ...]:
    return tuple(k for k in KEYS if k.level == "standard" or level == "full")


def _columns(k: Key) -> slice:
    sl = Y.info_slice(k.entry)
    if k.part is None:
        return sl
    return slice(sl.start + k.part.start, sl.start + k.part.stop)


def _single_expr(k: Key) -> str:
    sl = _columns(k)
    if k.kind in ("float", "int", "status"):
        assert sl.stop - sl.start == 1 and sl.start < Y.N_SCALARS, k
        if k.kind == "float":
            return f"s[{sl.start}]"
        if k.kind == "int":
            return f"int(s[{sl.start}])"
        return f"s[{sl.start}] == {float(k.status)!r}"
    arr = f"c[{sl.start}:{sl.stop}]"
    return {"array": arr, "int_array": f"{arr}.astype(int)", "flags": f"{arr} > 0"}[k.kind]


@functools.cache
def single_builder(level: str = "standard") -> Callable[[np.ndarray], tuple[dict[str, Any], float, int]]:
    """``build(info_row) -> (info, reward, steps)`` for one env's info block: the dict of the keys
    of ``level`` (scalars as Python numbers, arrays fresh: views of one copy of the block), the
    step's reward and the steps since the reset. Generated from :data:`KEYS` as one dict display,
    because it runs at every env step."""
    items = ", ".join(f"{k.name!r}: {_single_expr(k)}" for k in keys(level))
    src = (
        f"def build(row):\n    c = row.copy()\n    s = c[:{Y.N_SCALARS}].tolist()\n"
        f"    return {{{items}}}, s[{Y.I.reward}], int(s[{Y.I.steps}])\n"
    )
    namespace: dict = {}
    exec(compile(src, f"<riser_gym.info {level}>", "exec"), namespace)  # our own table, no user input
    build = namespace["build"]
    build.__doc__ = f"The {level} info, the reward and the steps of one env (riser_gym.info.single_builder)."
    return build


def info_arrays(info: np.ndarray, level: str = "standard") -> dict[str, np.ndarray]:
    """The info of all envs from their info blocks ``info`` (n_envs, N_INFO), as fresh arrays with
    a leading env axis."""
    c = info.copy()
    out = {}
    for k in keys(level):
        sl = _columns(k)
        if k.kind == "float":
            out[k.name] = c[:, sl.start]
        elif k.kind == "int":
            out[k.name] = c[:, sl.start].astype(np.int64)
        elif k.kind == "status":
            out[k.name] = c[:, sl.start] == float(k.status)
        elif k.kind == "array":
            out[k.name] = c[:, sl]
        elif k.kind == "int_array":
            out[k.name] = c[:, sl].astype(np.int64)
        else:
            out[k.name] = c[:, sl] > 0
    return out
