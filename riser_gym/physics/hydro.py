"""Morison drag on the velocity of the current relative to the riser (``hydro="morison"``).

Per node j, with the current w_c = (U, U, 0), U = U0(t) z_j / l (0 when ``distributed`` is off),
the relative velocity w = w_c - v_j and its part w_n normal to the riser axis (the tangent from
the neighbouring nodes), the nodal drag is kappa_j |w_n| w_n with kappa_j = 1/2 rho_s C_D D
times the node's length (dz; dz/2 at the top).
"""

from __future__ import annotations

import math

from riser_gym._jit import njit
from riser_gym.layout import CURRENT_PAPER, HYDRO_MORISON, P
from riser_gym.physics.loads import profile_factor, surface_current


@njit(inline="always")
def current_per_node(t, p, N):
    """The paper's current: U0(t) / N [m/s], the current at node j is j times this; a profile:
    U0(t) (0 when the distributed loads are off)."""
    if p[P.distributed] == 0.0:
        return 0.0
    return surface_current(t, p) / N if p[P.current] == CURRENT_PAPER else surface_current(t, p)


@njit(inline="always")
def node_current(x, j, u, p):
    """(f, g) current [m/s] at node j from ``u`` (:func:`current_per_node`): the paper's u j in
    each axis, or U0 s(z_j + h_j) in the heading."""
    if p[P.current] == CURRENT_PAPER:
        return u * j, u * j
    us = u * profile_factor(p, j * p[P.dz] + x[2, j])
    return us * p[P.cos_heading], us * p[P.sin_heading]


@njit(inline="always")
def drag(tf, tg, th, vf, vg, vh, uf, ug, kappa):
    """(f, g, h) drag [N] on a node with axis direction t (any length), velocity v, in a current
    (``uf``, ``ug``) [m/s], with coefficient ``kappa``."""
    wf = uf - vf
    wg = ug - vg
    wh = -vh
    c = (wf * tf + wg * tg + wh * th) / (tf * tf + tg * tg + th * th)
    wf -= c * tf
    wg -= c * tg
    wh -= c * th
    s = kappa * math.sqrt(wf * wf + wg * wg + wh * wh)
    return s * wf, s * wg, s * wh


@njit(inline="always")
def node_drag(x, v, j, dz, u, kappa, p):
    """Drag of interior node j, its axis from its two neighbours; ``u``: :func:`current_per_node`."""
    uf, ug = node_current(x, j, u, p)
    return drag(
        x[0, j + 1] - x[0, j - 1],
        x[1, j + 1] - x[1, j - 1],
        2.0 * dz + x[2, j + 1] - x[2, j - 1],
        v[0, j],
        v[1, j],
        v[2, j],
        uf,
        ug,
        kappa,
    )


@njit(inline="always")
def top_drag(x, v, N, dz, u, kappa, p):
    """Drag of the top node, its axis from the last cell, over half a cell (``kappa``: a full cell's)."""
    uf, ug = node_current(x, N, u, p)
    return drag(
        x[0, N] - x[0, N - 1],
        x[1, N] - x[1, N - 1],
        dz + x[2, N] - x[2, N - 1],
        v[0, N],
        v[1, N],
        v[2, N],
        uf,
        ug,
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
        D[0, j], D[1, j], D[2, j] = node_drag(x, v, j, dz, u, kappa, p)
    D[0, N], D[1, N], D[2, N] = top_drag(x, v, N, dz, u, kappa, p)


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
