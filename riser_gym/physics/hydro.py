"""Morison drag on the velocity of the current relative to the riser (``hydro="morison"``).

Per node j, with the current w_c = (U, U, 0), U = U0(t) z_j / l (0 when ``distributed`` is off),
the relative velocity w = w_c - v_j and its part w_n normal to the riser axis (the tangent from
the neighbouring nodes), the nodal drag is kappa_j |w_n| w_n with kappa_j = 1/2 rho_s C_D D
times the node's length (dz; dz/2 at the top).
"""

from __future__ import annotations

import math

from riser_gym._jit import njit
from riser_gym.layout import HYDRO_MORISON, P
from riser_gym.physics.loads import surface_current


@njit(inline="always")
def current_per_node(t, p, N):
    """U0(t) / N [m/s]: the current at node j is j times this (0 when the distributed loads are off)."""
    return surface_current(t, p) / N if p[P.distributed] != 0.0 else 0.0


@njit(inline="always")
def drag(tf, tg, th, vf, vg, vh, u, kappa):
    """(f, g, h) drag [N] on a node with axis direction t (any length), velocity v, in a current
    ``u`` [m/s] (f and g), with coefficient ``kappa``."""
    wf = u - vf
    wg = u - vg
    wh = -vh
    c = (wf * tf + wg * tg + wh * th) / (tf * tf + tg * tg + th * th)
    wf -= c * tf
    wg -= c * tg
    wh -= c * th
    s = kappa * math.sqrt(wf * wf + wg * wg + wh * wh)
    return s * wf, s * wg, s * wh


@njit(inline="always")
def node_drag(x, v, j, dz, u, kappa):
    """Drag of interior node j, its axis from its two neighbours; ``u``: current per node."""
    return drag(
        x[0, j + 1] - x[0, j - 1],
        x[1, j + 1] - x[1, j - 1],
        2.0 * dz + x[2, j + 1] - x[2, j - 1],
        v[0, j],
        v[1, j],
        v[2, j],
        u * j,
        kappa,
    )


@njit(inline="always")
def top_drag(x, v, N, dz, u, kappa):
    """Drag of the top node, its axis from the last cell, over half a cell (``kappa``: a full cell's)."""
    return drag(
        x[0, N] - x[0, N - 1],
        x[1, N] - x[1, N - 1],
        dz + x[2, N] - x[2, N - 1],
        v[0, N],
        v[1, N],
        v[2, N],
        u * N,
        0.5 * kappa,
    )


@njit(inline="always")
def drag_coefficient(p):
    """kappa of an interior node: 1/2 rho_s C_D D dz [kg/m]."""
    return 0.5 * p[P.rho_s] * p[P.C_D] * p[P.D] * p[P.dz]


@njit
def morison_drag(x, v, t, p, D):
    """Nodal Morison drag [N] of every node at time t into D[:, 1..N] (D[:, 0] = 0)."""
    N = x.shape[1] - 1
    dz = p[P.dz]
    kappa = drag_coefficient(p)
    u = current_per_node(t, p, N)
    D[0, 0] = D[1, 0] = D[2, 0] = 0.0
    for j in range(1, N):
        D[0, j], D[1, j], D[2, j] = node_drag(x, v, j, dz, u, kappa)
    D[0, N], D[1, N], D[2, N] = top_drag(x, v, N, dz, u, kappa)


@njit
def drag_rate(D, p):
    """Largest damping rate of the linearised drag over the nodes [1/s], from the nodal drag D
    (|D_j| = kappa_j |w_n|^2): 2 kappa_j |w_n| / mass_j with the axial (smaller) lumped mass."""
    N = D.shape[1] - 1
    dz = p[P.dz]
    kappa = drag_coefficient(p)
    g = 0.0
    for j in range(1, N):
        g = max(g, D[0, j] * D[0, j] + D[1, j] * D[1, j] + D[2, j] * D[2, j])
    g = 2.0 * math.sqrt(math.sqrt(g) * kappa) / (p[P.m] * dz)
    top = math.sqrt(D[0, N] * D[0, N] + D[1, N] * D[1, N] + D[2, N] * D[2, N])
    return max(g, 2.0 * math.sqrt(top * 0.5 * kappa) / (0.5 * p[P.m] * dz + p[P.M]))


@njit
def stability_w2(w2, x, v, t, p, D, fresh):
    """The stability bound omega^2 [1/s^2] of the substep rule: the stiffness bound ``w2`` alone, or
    with Morison loads (sqrt(w2) + drag rate)^2, so that one substep h also has h * rate < 2.

    ``D`` holds the drag of (x, v) at t (work space, filled here when ``fresh``)."""
    if p[P.hydro] != HYDRO_MORISON:
        return w2
    if fresh:
        morison_drag(x, v, t, p, D)
    return (math.sqrt(w2) + drag_rate(D, p)) ** 2
