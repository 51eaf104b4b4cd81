"""The observation schema: names, order, scales, a decoder and the f/g swap.

``"boundary"`` (12 values): for each direction d in (f, g, h), in this order, the top
displacement d_l / x_scale, the top slope d'_l / (x_scale / l), the top velocity d-dot_l / v_scale
and the top slope rate d-dot'_l / (v_scale / l) (the measurements of the paper's Remark 3).
``"full"`` appends the nodal displacements of nodes 1..N of f, g, h over x_scale, then the nodal
velocities over v_scale (6 N values). ``observe_limits`` (the engineering task only) appends the
quantities a riser's monitoring measures, each over its limit (:data:`LIMIT_QUANTITIES`: 1 = at
the limit). ``include_action`` appends the last clipped action (3), always last.
Every value is clipped to [-obs_bound, obs_bound].

The kernel writes observations through :data:`O` (frozen by numba as constants); controllers
read them through :func:`decode`; the sign-adaptive agent swaps f and g with :func:`swap_fg`.
"""

from __future__ import annotations

from collections import namedtuple

import numpy as np

DIRECTIONS = ("f", "g", "h")
#: the boundary quantities of one direction, in order, and the scale each is divided by
QUANTITIES = ("displacement", "slope", "velocity", "slope_rate")
SCALES = {
    "displacement": "x_scale",
    "slope": "x_scale / l",
    "velocity": "v_scale",
    "slope_rate": "v_scale / l",
}
#: offsets: value q of direction d at ``O.stride * d + O.<q>``; the boundary part has ``O.boundary`` values
O = namedtuple("ObservationOffsets", (*QUANTITIES, "stride", "boundary"))(
    *range(len(QUANTITIES)), len(QUANTITIES), len(QUANTITIES) * len(DIRECTIONS)
)
N_BOUNDARY = O.boundary
N_ACTION = 3
#: the measured limit quantities of ``observe_limits``, in order, each with the limit it is divided
#: by: the flex-joint angles (inclinometers at the joints), the vessel offset (the position
#: reference) and the tensioner stroke (its stroke sensor); the tension and the stress along the
#: riser are not measured on a real riser, so they are not observed
LIMIT_QUANTITIES = {
    "angle_top": "max_angle_top",
    "angle_bottom": "max_angle_bottom",
    "offset_pct": "max_offset_pct",
    "stroke": "max_stroke",
}
N_LIMITS = len(LIMIT_QUANTITIES)


def names(
    n_cells: int = 20, full: bool = False, include_action: bool = False, observe_limits: bool = False
) -> list[str]:
    """The name of every observation entry, in order (``displacement_f``, ..., ``action_h``)."""
    out = [f"{q}_{d}" for d in DIRECTIONS for q in QUANTITIES]
    if full:
        out += [f"x_{d}[{j}]" for d in DIRECTIONS for j in range(1, n_cells + 1)]
        out += [f"v_{d}[{j}]" for d in DIRECTIONS for j in range(1, n_cells + 1)]
    if observe_limits:
        out += list(LIMIT_QUANTITIES)
    if include_action:
        out += [f"action_{d}" for d in DIRECTIONS]
    return out


def size(
    n_cells: int = 20, full: bool = False, include_action: bool = False, observe_limits: bool = False
) -> int:
    return (
        N_BOUNDARY
        + 6 * n_cells * bool(full)
        + N_LIMITS * bool(observe_limits)
        + N_ACTION * bool(include_action)
    )


def boundary_index(quantity: str, direction: str) -> int:
    """Index of one boundary value, e.g. ``boundary_index("slope", "g")``."""
    return O.stride * DIRECTIONS.index(direction) + getattr(O, quantity)


def decode(obs, x_scale: float, v_scale: float, l: float) -> dict[str, np.ndarray]:
    """The boundary values of ``obs`` (..., n_obs) in SI units: ``displacement`` [m], ``slope``
    [-], ``velocity`` [m/s], ``slope_rate`` [1/s], each (..., 3) over (f, g, h); ``action``
    (..., 3) too when ``obs`` has exactly the boundary values plus the action."""
    obs = np.asarray(obs, dtype=np.float64)
    b = obs[..., :N_BOUNDARY].reshape(obs.shape[:-1] + (len(DIRECTIONS), O.stride))
    out = {
        "displacement": b[..., O.displacement] * x_scale,
        "slope": b[..., O.slope] * x_scale / l,
        "velocity": b[..., O.velocity] * v_scale,
        "slope_rate": b[..., O.slope_rate] * v_scale / l,
    }
    if obs.shape[-1] == N_BOUNDARY + N_ACTION:
        out["action"] = obs[..., N_BOUNDARY:]
    return out


def swap_fg(
    n_cells: int = 20, full: bool = False, include_action: bool = False, observe_limits: bool = False
) -> np.ndarray:
    """The permutation of observation indices that exchanges the directions f and g (the limit
    quantities are magnitudes: they stay)."""
    perm = np.arange(size(n_cells, full, include_action, observe_limits))
    for q in QUANTITIES:
        perm[boundary_index(q, "f")], perm[boundary_index(q, "g")] = (
            boundary_index(q, "g"),
            boundary_index(q, "f"),
        )
    o = N_BOUNDARY
    if full:
        for block in range(2):  # displacements, velocities: f block then g block of n_cells each
            start = o + 3 * n_cells * block
            f, g = np.arange(start, start + n_cells), np.arange(start + n_cells, start + 2 * n_cells)
            perm[f], perm[g] = g, f
        o += 6 * n_cells
    o += N_LIMITS * bool(observe_limits)
    if include_action:
        perm[o], perm[o + 1] = o + 1, o
    return perm
