"""Layout of the packed per-env arrays the numba kernel works on, generated from the records.

Each env b owns one row of three arrays, so a kernel call takes few arguments:

* ``P[b]`` (float64, ``N_PARAM``): one column per field of :class:`RiserParams`,
  :class:`NumericsParams` (but ``n_cells``, which sizes the arrays), :class:`LoadParams` and
  :class:`TaskSettings`, named after the field, then the :data:`DERIVED` columns; then per
  direction d the actuator fields (:data:`ACTUATOR_FIELDS`, at ``A.base + A.stride * d``); then the
  fault schedules, one block per (kind, direction) at ``W.base + W.size * (3 * kind + d)``
  (kind 0: u_h, 1: u_f);
* ``S[b]`` (float64, ``11 (N + 1) + N_INFO``): the state x, v, F (3 x (N + 1) each), the cached
  nodal loads G (2 x (N + 1): transverse and axial, at time ``info[I.load_t]``), then the info
  block (:data:`INFO_FIELDS`);
* ``obs[b]`` (float32): the observation (:mod:`riser_gym.observation`).

Kernel code reads columns through the namedtuples :data:`P`, :data:`A`, :data:`W`, :data:`I` and
:data:`LAST`, which numba freezes as constants. A new record field gets its column, its packing and
:func:`unpack_params` here without further code; nothing outside this module knows a number.
"""

from __future__ import annotations

import dataclasses
import math
from collections import namedtuple

import numpy as np

from riser_gym.params import (
    ActuatorParams,
    FaultSchedule,
    LoadParams,
    NumericsParams,
    RiserParams,
    TaskSettings,
)

#: records with one column per (scalar) field, in row order; NumericsParams.n_cells sizes the arrays
SCALAR_RECORDS = (RiserParams, NumericsParams, LoadParams, TaskSettings)
_NOT_COLUMNS = {"n_cells"}
#: columns computed from the records (and the env) when a row is packed
DERIVED = (
    "dz",
    "cos_alpha0",
    "sin_alpha0",
    "cos_beta0",
    "sin_beta0",
    "episode_steps",
    "m_a",
    "dp_kp",  # station keeping: K_p [N/m], K_d [N s/m], thruster lag factor exp(-period / lag)
    "dp_kd",
    "dp_decay",
    "load_general",  # 1: current profile or consistent shedding (loads.general_loads), else 0
    "k_ff",  # directions of the two load rows (LoadParams.load_directions)
    "k_gf",
    "k_fh",
    "k_gh",
    "k_hh",
    "cos_heading",
    "sin_heading",
    "L_b",  # engineering limits: the bending length sqrt(EI / T_b) at the clamp [m]
)
#: per-direction actuator columns (ActuatorParams fields, the drawn omega, the action scale)
ACTUATOR_FIELDS = (
    "u_M",
    "quantize",
    "rho",
    "u_min",
    "u_h",
    "u_f",
    "omega",
    "omega_flip_time",
    "action_scale",
)
#: a schedule block: (t_on, t_off) x max_windows, then these
SCHEDULE_FIELDS = ("n_windows", "period", "on_time", "start")
#: info block entries and their sizes, in block order
INFO_FIELDS = (
    # scalars first (the single env reads them in one conversion)
    ("t", 1),
    ("energy", 1),
    ("max_deflection", 1),
    ("reward", 1),  # the step's reward, the termination cost of an early end included
    ("reward_riser", 1),
    ("reward_top", 1),
    ("reward_effort", 1),
    ("steps", 1),  # control steps since the reset
    ("status", 1),
    ("substeps", 1),
    # engineering limits (TaskSettings.limits; 0 otherwise)
    ("angle_top", 1),  # flex-joint angles [deg]
    ("angle_bottom", 1),
    ("tension_min", 1),  # smallest effective tension [N]
    ("stress_ratio", 1),  # largest von Mises stress / yield stress
    ("stroke", 1),  # tensioner stroke |h_l| [m]
    ("offset_pct", 1),  # vessel offset [% of l]
    ("limit", 1),  # the limit that ended the episode (LIMIT_NAMES index; 0: none)
    ("reward_angle_mean", 1),
    ("reward_angle_peak", 1),
    ("load_t", 1),  # time of the cached loads G (NaN: recompute)
    ("w2", 1),  # Gershgorin bound on omega_max^2 of the current state [1/s^2]
    ("last", 15),  # 5 x 3, rows LAST: commanded, saturated, quantized, applied, force [N]
    ("fault_active", 6),
    ("omega", 3),  # u_h and u_f schedule flags (3 + 3), omega(t)
    ("events", 3),
    ("saturated", 3),
    ("top", 3),
    ("qcode", 3),
    ("fault_u_h", 3),
    ("fault_u_f", 3),  # effectiveness u_h(t) (1: healthy), bias u_f(t) [N]
    ("dp_force", 2),  # station-keeping thruster force (f, g) [N] during the last step
)
#: the leading scalar entries
N_SCALARS = 19
#: the engineering limits, in the order of the ``limit`` code (0: none exceeded)
LIMIT_NAMES = ("none", "angle_top", "angle_bottom", "tension", "stress", "stroke", "offset")

# status codes
OK, DIVERGED, UNSAFE = 0, 1, 2
#: packed values of the model choices (a choice column holds the index in the record's CHOICES)
STRAIN_EXACT = float(RiserParams.CHOICES["strain"].index("exact"))
HYDRO_MORISON = float(LoadParams.CHOICES["hydro"].index("morison"))
CURRENT_PAPER = float(LoadParams.CHOICES["current"].index("paper"))
SHEDDING_CONSISTENT = float(LoadParams.CHOICES["shedding"].index("consistent"))


def _column_value(rec, name: str) -> float:
    value = getattr(rec, name)
    choices = getattr(type(rec), "CHOICES", {})
    return float(choices[name].index(value)) if name in choices else float(value)


def _scalar_columns() -> list[str]:
    names = [f.name for rec in SCALAR_RECORDS for f in dataclasses.fields(rec) if f.name not in _NOT_COLUMNS]
    return names + list(DERIVED)


_COLUMNS = _scalar_columns()
#: scalar parameter columns by name
P = namedtuple("ParamColumns", _COLUMNS)(*range(len(_COLUMNS)))
#: actuator block: ``p[A.base + A.stride * d + A.<field>]``
A = namedtuple("ActuatorColumns", ("base", "stride", *ACTUATOR_FIELDS))(
    len(_COLUMNS), len(ACTUATOR_FIELDS), *range(len(ACTUATOR_FIELDS))
)
_MAXW = FaultSchedule.MAX_WINDOWS
#: schedule blocks: ``p[W.base + W.size * (3 * kind + d) + ...]``; windows first, then SCHEDULE_FIELDS
W = namedtuple("ScheduleColumns", ("base", "size", "max_windows", *SCHEDULE_FIELDS))(
    A.base + 3 * A.stride,
    2 * _MAXW + len(SCHEDULE_FIELDS),
    _MAXW,
    *range(2 * _MAXW, 2 * _MAXW + len(SCHEDULE_FIELDS)),
)
N_PARAM = W.base + 6 * W.size

_offsets, _o = [], 0
for _name, _n in INFO_FIELDS:
    _offsets.append(_o)
    _o += _n
#: info block offsets by name
I = namedtuple("InfoOffsets", [n for n, _ in INFO_FIELDS])(*_offsets)  # noqa: E741
INFO_SIZE = dict(INFO_FIELDS)
N_INFO = _o
#: rows of the 5 x 3 ``last`` entry
LAST = namedtuple("LastRows", ("command", "saturated", "quantized", "applied", "force"))(0, 1, 2, 3, 4)


def state_width(n_cells: int) -> int:
    return 11 * (n_cells + 1) + N_INFO


def info_slice(name: str) -> slice:
    """The slice of the info block that holds entry ``name``."""
    o = getattr(I, name)
    return slice(o, o + INFO_SIZE[name])


# ---- packing ---------------------------------------------------------------------------------------


def pack_schedule(s: FaultSchedule, out) -> None:
    """Write one schedule into its ``W.size`` block."""
    out[:] = 0.0
    for k, (a, b) in enumerate(s.windows):
        out[2 * k] = a
        out[2 * k + 1] = b
    out[W.n_windows] = len(s.windows)
    out[W.period], out[W.on_time], out[W.start] = s.period, s.on_time, s.start


def pack_actuators(p: ActuatorParams, omega, action_scale, row) -> None:
    """Write the actuator columns and fault schedules of one env into its P row."""
    for d in range(3):
        values = {
            "u_M": p.u_M[d],
            "quantize": float(p.quantize),
            "rho": p.rho,
            "u_min": p.u_min,
            "u_h": p.u_h[d],
            "u_f": p.u_f[d],
            "omega": omega[d],
            "omega_flip_time": p.omega_flip_time[d],
            "action_scale": action_scale[d],
        }
        a0 = A.base + A.stride * d
        for name in ACTUATOR_FIELDS:
            row[a0 + getattr(A, name)] = values[name]
        for kind, sched in enumerate((p.u_h_schedule[d], p.u_f_schedule[d])):
            base = W.base + W.size * (3 * kind + d)
            pack_schedule(sched, row[base : base + W.size])


def pack_params(
    row,
    riser: RiserParams,
    loads: LoadParams,
    numerics: NumericsParams,
    task: TaskSettings,
    actuators: ActuatorParams,
    omega,
    action_scale,
    episode_steps: int = 0,
) -> None:
    """Write one env's parameters into its P row: every scalar record field, the derived columns,
    the actuator chain (``omega``: the drawn gain per direction; ``action_scale`` [N])."""
    for rec in (riser, numerics, loads, task):
        for f in dataclasses.fields(rec):
            if f.name not in _NOT_COLUMNS:
                row[getattr(P, f.name)] = _column_value(rec, f.name)
    row[P.dz] = riser.l / numerics.n_cells
    row[P.m_a] = loads.added_mass
    row[P.cos_alpha0], row[P.sin_alpha0] = math.cos(loads.alpha0), math.sin(loads.alpha0)
    row[P.cos_beta0], row[P.sin_beta0] = math.cos(loads.beta0), math.sin(loads.beta0)
    row[P.episode_steps] = episode_steps
    row[P.load_general] = float(loads.current != "paper" or loads.shedding != "paper")
    row[P.k_ff], row[P.k_gf], row[P.k_fh], row[P.k_gh], row[P.k_hh] = loads.load_directions()
    th = math.radians(loads.current_heading)
    row[P.cos_heading], row[P.sin_heading] = math.cos(th), math.sin(th)
    T_b = riser.T - riser.w_s * riser.l
    row[P.L_b] = math.sqrt(riser.EI / T_b)  # tensioned beam: bending boundary layer at the clamp
    row[P.dp_kp], row[P.dp_kd] = riser.dp_gains()
    row[P.dp_decay] = math.exp(-numerics.control_period / riser.dp_lag) if riser.dp_lag > 0 else 0.0
    pack_actuators(actuators, omega, action_scale, row)


def unpack_params(row, n_cells: int) -> dict:
    """The records (and omega, action_scale, episode_steps) a P row was packed from:
    ``pack_params(row, **unpack_params(row, n))`` writes the same row."""
    row = np.asarray(row, dtype=np.float64)

    def scalars(rec, **extra):
        kw = {}
        for f in dataclasses.fields(rec):
            if f.name in _NOT_COLUMNS:
                continue
            v = row[getattr(P, f.name)]
            if f.name in getattr(rec, "CHOICES", {}):
                kw[f.name] = rec.CHOICES[f.name][int(v)]
            else:
                kw[f.name] = (
                    bool(v)
                    if isinstance(f.default, bool)
                    else (int(v) if isinstance(f.default, int) else float(v))
                )
        return rec(**kw, **extra)

    def schedule(kind, d):
        b = row[W.base + W.size * (3 * kind + d) :][: W.size]
        n = int(b[W.n_windows])
        return FaultSchedule(
            windows=tuple((float(b[2 * k]), float(b[2 * k + 1])) for k in range(n)),
            period=float(b[W.period]),
            on_time=float(b[W.on_time]),
            start=float(b[W.start]),
        )

    per = {
        name: tuple(float(row[A.base + A.stride * d + getattr(A, name)]) for d in range(3))
        for name in ACTUATOR_FIELDS
    }
    act = ActuatorParams(
        u_M=per["u_M"],
        quantize=bool(per["quantize"][0]),
        rho=per["rho"][0],
        u_min=per["u_min"][0],
        u_h=per["u_h"],
        u_f=per["u_f"],
        omega=per["omega"],
        omega_flip_time=per["omega_flip_time"],
        u_h_schedule=tuple(schedule(0, d) for d in range(3)),
        u_f_schedule=tuple(schedule(1, d) for d in range(3)),
    )
    return {
        "riser": scalars(RiserParams),
        "loads": scalars(LoadParams),
        "numerics": scalars(NumericsParams, n_cells=n_cells),
        "task": scalars(TaskSettings),
        "actuators": act,
        "omega": per["omega"],
        "action_scale": per["action_scale"],
        "episode_steps": int(row[P.episode_steps]),
    }
