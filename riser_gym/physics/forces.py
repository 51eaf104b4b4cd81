"""Internal forces of the riser from its discrete energy, and the stability bound of a state.

State of one env: ``x[d, j]`` with d in (f, g, h) and nodes j = 0..N (z_j = j dz, node 0 is the
clamp and stays 0, node N carries the vessel). Discrete potential (docs/MODEL.md, section 5)::

    V_h = sum_k dz [ T/2 (sf_k^2 + sg_k^2) + EA/2 e_k^2 ] + sum_{i=0}^{N-1} w_i EI/2 (kf_i^2 + kg_i^2)

with cell slopes s_k = (x_{k+1} - x_k)/dz, cell strain e_k = sh_k + (sf_k^2 + sg_k^2)/2,
nodal curvatures k_i = (x_{i+1} - 2 x_i + x_{i-1})/dz^2 with the clamp ghost x_{-1} = x_1,
weights w_0 = dz/2, w_i = dz, and no curvature term at the free top (moment free). The nodal
forces are -dV_h/dx, so every boundary condition, the nonlinear vessel equations included,
follows from V_h.
"""

from __future__ import annotations

import math

import numpy as np

from riser_gym._jit import njit
from riser_gym.layout import P


@njit
def internal_forces(x, N, dz, T, EA, EI, F, m, M, want_energy=False):
    """F = -dV_h/dx for nodes 1..N (F[:, 0] is left 0: the clamp).

    Returns (V_h [J], omega_max^2 bound [1/s^2], as in :func:`max_frequency`) when
    ``want_energy``, else (0, 0).

    Cell k contributes its flux q_k = dV_h/ds_k to node k and -q_k to node k + 1, so
    F_j = q_j - q_{j-1} (F_N = -q_{N-1}); computed in one gather pass, then the bending terms.
    """
    inv = 1.0 / dz
    pf = pg = ph = 0.0
    V = 0.0
    w2 = 0.0
    r_prev = 0.0
    bend = 16.0 * EI * inv * inv * inv
    for k in range(N):
        sf = (x[0, k + 1] - x[0, k]) * inv
        sg = (x[1, k + 1] - x[1, k]) * inv
        sh = (x[2, k + 1] - x[2, k]) * inv
        e = sh + 0.5 * (sf * sf + sg * sg)
        n = EA * e
        qf = (T + n) * sf
        qg = (T + n) * sg
        F[0, k] = qf - pf
        F[1, k] = qg - pg
        F[2, k] = n - ph
        pf, pg, ph = qf, qg, n
        if want_energy:
            V += 0.5 * T * (sf * sf + sg * sg) + 0.5 * n * e
            r = _cell_row(sf, sg, e, T, EA)
            if k >= 1:
                w2 = max(w2, (2.0 * (r_prev + r) * inv + bend) / (m * dz))
            r_prev = r
    if want_energy:
        w2 = max(w2, (2.0 * r_prev * inv + bend) / (0.5 * m * dz + M))
    F[0, N] = -pf
    F[1, N] = -pg
    F[2, N] = -ph
    V *= dz
    # bending: b_i = w_i EI k_i / dz^2 ; node 0 has the ghost x_{-1} = x_1
    c = EI / (dz * dz * dz)
    for d in range(2):
        b0 = 0.5 * c * 2.0 * (x[d, 1] - x[d, 0])  # w_0 = dz/2, k_0 = 2 (x_1 - x_0)/dz^2
        F[d, 1] -= 2.0 * b0
        if want_energy:
            V += b0 * (x[d, 1] - x[d, 0])  # (dz/2) EI/2 k_0^2
        for i in range(1, N):
            b = c * (x[d, i + 1] - 2.0 * x[d, i] + x[d, i - 1])
            F[d, i - 1] -= b
            F[d, i] += 2.0 * b
            F[d, i + 1] -= b
            if want_energy:
                V += 0.5 * b * (x[d, i + 1] - 2.0 * x[d, i] + x[d, i - 1])  # dz EI/2 k_i^2
    F[0, 0] = 0.0
    F[1, 0] = 0.0
    F[2, 0] = 0.0
    return V, w2


@njit(inline="always")
def _cell_row(sf, sg, e, T, EA):
    """Largest absolute row sum of the 3x3 Hessian of a cell's energy density in (sf, sg, sh)."""
    rf = abs(T + EA * e + EA * sf * sf) + abs(EA * sf * sg) + abs(EA * sf)
    rg = abs(EA * sf * sg) + abs(T + EA * e + EA * sg * sg) + abs(EA * sg)
    rh = abs(EA * sf) + abs(EA * sg) + EA
    return max(rf, rg, rh)


@njit
def max_frequency(x, N, dz, T, EA, EI, m, M):
    """Gershgorin bound on the largest angular frequency of the tangent system [rad/s].

    Row sums of |Hessian of V_h| divided by the lumped mass, from the current state (arguments in
    the order of :func:`internal_forces`); the kernel
    gets it with the last force evaluation of each control period (:func:`internal_forces`).
    """
    _, w2 = internal_forces(x, N, dz, T, EA, EI, np.empty_like(x), m, M, True)
    return math.sqrt(w2)


@njit
def substeps_for(w, phys):
    """Substeps per control period from the stability bound dt < cfl * 2 / omega_max, or -1 when
    that exceeds the cap ``P.max_substeps`` (or the bound is not finite): the step is then a divergence."""
    if w == 0.0:
        return 1
    dt_max = phys[P.cfl_safety] * 2.0 / w
    n = phys[P.control_period] / dt_max if dt_max > 0.0 else math.inf
    if not n <= phys[P.max_substeps]:  # also NaN
        return -1
    return max(1, int(math.ceil(n)))


@njit
def n_substeps(x, N, phys):
    """Substeps per control period for state x."""
    return substeps_for(
        max_frequency(x, N, phys[P.dz], phys[P.T], phys[P.EA], phys[P.EI], phys[P.m], phys[P.M]), phys
    )
