"""Internal forces of the riser from its discrete energy, and the stability bound of a state.

State of one env: ``x[d, j]`` with d in (f, g, h) and nodes j = 0..N (z_j = j dz, node 0 is the
clamp and stays 0, node N carries the vessel). Discrete potential (docs/MODEL.md, section 5)::

    V_h = sum_k dz W(s_k; T_k) + sum_{i=0}^{N-1} w_i EI/2 (kf_i^2 + kg_i^2)

with cell slopes s_k = (x_{k+1} - x_k)/dz, the cell's tension T_k = T(z_{k+1/2}) and its energy
density W: ``strain="paper"`` W = T_k/2 (sf^2 + sg^2) + EA/2 e^2 with e = sh + (sf^2 + sg^2)/2;
``strain="exact"`` W = T_k (lambda - 1 - sh) + EA/2 (lambda - 1)^2 with
lambda = sqrt((1 + sh)^2 + sf^2 + sg^2);
nodal curvatures k_i = (x_{i+1} - 2 x_i + x_{i-1})/dz^2 with the clamp ghost x_{-1} = x_1,
weights w_0 = dz/2, w_i = dz, and no curvature term at the free top (moment free). The nodal
forces are -dV_h/dx, so every boundary condition, the nonlinear vessel equations included,
follows from V_h.
"""

from __future__ import annotations

import math

import numpy as np

from riser_gym._jit import njit
from riser_gym.layout import STRAIN_EXACT, P
from riser_gym.physics.hydro import stability_w2


@njit
def internal_forces(x, N, p, F, want_energy=False):
    """F = -dV_h/dx for nodes 1..N (F[:, 0] is left 0: the clamp), for the env's P row ``p``.

    Returns (V_h [J], omega_max^2 bound [1/s^2], as in :func:`stability_frequency`) when
    ``want_energy``, else (0, 0).

    Cell k contributes its flux q_k = dV_h/ds_k to node k and -q_k to node k + 1, so
    F_j = q_j - q_{j-1} (F_N = -q_{N-1}); the paper's model with a uniform tension in one gather
    pass (energy and bound included), otherwise in two; then the bending terms.
    The cell's tension is T(z) at its midpoint; its energy density is the ``strain`` model's.
    """
    dz = p[P.dz]
    T0 = p[P.T] - p[P.w_s] * (p[P.l] - 0.5 * dz)  # tension of cell 0
    dT = p[P.w_s] * dz
    if p[P.strain] == STRAIN_EXACT:
        _exact_fluxes(x[0], x[1], x[2], N, 1.0 / dz, T0, dT, p[P.EA], F[0], F[1], F[2])
        V, w2 = energy_and_bound(x, N, p) if want_energy else (0.0, 0.0)
    else:  # the paper's model: with a uniform tension, energy and bound in the flux pass
        uniform = dT == 0.0
        V, w2 = _paper_fluxes_energy(x, N, dz, 1.0 / dz, T0, F, p, want_energy and uniform)
        if not uniform:
            _tension_variation(x, N, 1.0 / dz, dT, F)
            V, w2 = energy_and_bound(x, N, p) if want_energy else (0.0, 0.0)
    # bending: b_i = w_i EI k_i / dz^2 ; node 0 has the ghost x_{-1} = x_1
    c = p[P.EI] / (dz * dz * dz)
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
def _paper_fluxes_energy(x, N, dz, inv, T, F, p, want_energy):
    """Cell fluxes of the paper model with a uniform tension T gathered into F; with
    ``want_energy`` also (the cells' energy [J], the bound of :func:`energy_and_bound`)."""
    EA = p[P.EA]
    bend = 16.0 * p[P.EI] * inv * inv * inv
    split = p[P.m_a] != 0.0
    pf = pg = ph = 0.0
    V = 0.0
    wt = wh = r_prev = rh_prev = 0.0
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
            rf, rg, rh = _paper_rows(sf, sg, e, T, EA)
            r_prev, rh_prev, wt, wh = _row_sums(k, rf, rg, rh, split, inv, bend, r_prev, rh_prev, wt, wh)
    F[0, N] = -pf
    F[1, N] = -pg
    F[2, N] = -ph
    if not want_energy:
        return 0.0, 0.0
    return V * dz, _bound(wt, wh, r_prev, rh_prev, inv, bend, p, split)


@njit(inline="always")
def _row_sums(k, rf, rg, rh, split, inv, bend, r_prev, rh_prev, wt, wh):
    """Fold cell k's Hessian row sums into the running maxima of the nodes' bound numerators:
    (cell k's transverse and axial rows, the new transverse and axial maxima). Node k (k >= 1)
    gets 2/dz times the rows of its two cells, plus the bending stencil's ``bend`` transversely."""
    r = max(rf, rg) if split else max(rf, rg, rh)
    if k >= 1:
        wt = max(wt, 2.0 * (r_prev + r) * inv + bend)
        wh = max(wh, 2.0 * (rh_prev + rh) * inv)
    return r, rh, wt, wh


@njit(inline="always")
def _bound(wt, wh, r_top, rh_top, inv, bend, p, split):
    """omega_max^2 bound from the largest interior row sums (transverse ``wt``, axial ``wh``) and
    the top cell's rows; one mass for all rows unless ``split`` (added mass on f and g).
    max(a_k / c) = max(a_k) / c in floating point (rounding is monotone)."""
    dz = p[P.dz]
    m = p[P.m]
    M = p[P.M]
    if split:
        m_t = m + p[P.m_a]
        return max(
            wt / (m_t * dz),
            wh / (m * dz),
            (2.0 * r_top * inv + bend) / (0.5 * m_t * dz + M),
            2.0 * rh_top * inv / (0.5 * m * dz + M),
        )
    return max(wt / (m * dz), (2.0 * r_top * inv + bend) / (0.5 * m * dz + M))


@njit
def _tension_variation(x, N, inv, dT, F):
    """Add the transverse fluxes of the tension's variation k dT over cell k to F."""
    pf = pg = 0.0
    for k in range(N):
        qf = k * dT * (x[0, k + 1] - x[0, k]) * inv
        qg = k * dT * (x[1, k + 1] - x[1, k]) * inv
        F[0, k] += qf - pf
        F[1, k] += qg - pg
        pf, pg = qf, qg
    F[0, N] -= pf
    F[1, N] -= pg


@njit
def _exact_fluxes(xf, xg, xh, N, inv, T0, dT, EA, Ff, Fg, Fh):
    """Cell fluxes of the exact stretch energy gathered into the rows F (see :func:`internal_forces`).

    Two passes over the rows of x and F, so that the first (a sqrt and two divisions per cell)
    vectorises: q_k into F[k + 1], then F_j = q_j - q_{j-1} in place.
    """
    for k in range(N):
        sf = (xf[k + 1] - xf[k]) * inv
        sg = (xg[k + 1] - xg[k]) * inv
        sh = (xh[k + 1] - xh[k]) * inv
        q2 = sf * sf + sg * sg
        lam = math.sqrt((1.0 + sh) * (1.0 + sh) + q2)
        eps = (sh * (2.0 + sh) + q2) / (lam + 1.0)  # lambda - 1 without cancellation
        il = 1.0 / lam
        r = (T0 + k * dT + EA * eps) * il
        Ff[k + 1] = r * sf
        Fg[k + 1] = r * sg
        Fh[k + 1] = ((T0 + k * dT) * (sh - eps) + EA * eps * (1.0 + sh)) * il
    for F in (Ff, Fg, Fh):  # F[j] holds q_{j-1} (q_{-1} = 0)
        F[0] = 0.0
        for j in range(N):
            F[j] = F[j + 1] - F[j]
        F[N] = -F[N]


@njit
def energy_and_bound(x, N, p):
    """(the cells' stretch energy [J], Gershgorin bound on omega_max^2 [1/s^2]) of the state x.

    The bound: per node, the absolute row sums of the cells' Hessians (times 2/dz) plus the bending
    stencil's 16 EI/dz^3, over the lumped mass; per direction pair when the transverse mass carries
    added mass.
    """
    dz = p[P.dz]
    EA = p[P.EA]
    exact = p[P.strain] == STRAIN_EXACT
    split = p[P.m_a] != 0.0
    T0 = p[P.T] - p[P.w_s] * (p[P.l] - 0.5 * dz)
    dT = p[P.w_s] * dz
    inv = 1.0 / dz
    bend = 16.0 * p[P.EI] * inv * inv * inv
    V = 0.0
    wt = wh = 0.0  # largest row sums (numerators of the bound) of interior nodes
    r_prev = rh_prev = 0.0
    for k in range(N):
        T = T0 + k * dT
        sf = (x[0, k + 1] - x[0, k]) * inv
        sg = (x[1, k + 1] - x[1, k]) * inv
        sh = (x[2, k + 1] - x[2, k]) * inv
        if exact:
            W, rf, rg, rh = _exact_energy_rows(sf, sg, sh, T, EA)
            V += W
        else:
            e = sh + 0.5 * (sf * sf + sg * sg)
            V += 0.5 * T * (sf * sf + sg * sg) + 0.5 * (EA * e) * e
            rf, rg, rh = _paper_rows(sf, sg, e, T, EA)
        r_prev, rh_prev, wt, wh = _row_sums(k, rf, rg, rh, split, inv, bend, r_prev, rh_prev, wt, wh)
    w2 = _bound(wt, wh, r_prev, rh_prev, inv, bend, p, split)
    return V * dz, w2


@njit(inline="always")
def _exact_energy_rows(sf, sg, sh, T, EA):
    """(W, rf, rg, rh) of a cell: W = T (lambda - 1 - sh) + EA/2 (lambda - 1)^2, lambda =
    |(sf, sg, 1 + sh)|, free of cancellation at small strain (its gradient is
    :func:`_exact_fluxes`), and the absolute row sums of its Hessian (N/lambda) (I - u u^T) +
    EA u u^T, u = (sf, sg, 1 + sh) / lambda, N = T + EA (lambda - 1)."""
    q2 = sf * sf + sg * sg
    a = 1.0 + sh
    lam = math.sqrt(a * a + q2)
    eps = (sh * (2.0 + sh) + q2) / (lam + 1.0)  # lambda - 1
    W = T * (q2 + sh * (sh - eps)) / (lam + 1.0) + 0.5 * EA * eps * eps
    il = 1.0 / lam
    n = (T + EA * eps) * il
    k = EA - n
    uf, ug, uh = sf * il, sg * il, a * il
    rf = abs(n + k * uf * uf) + abs(k * uf * ug) + abs(k * uf * uh)
    rg = abs(k * uf * ug) + abs(n + k * ug * ug) + abs(k * ug * uh)
    rh = abs(k * uf * uh) + abs(k * ug * uh) + abs(n + k * uh * uh)
    return W, rf, rg, rh


@njit(inline="always")
def _paper_rows(sf, sg, e, T, EA):
    """Absolute row sums of the 3x3 Hessian of the paper model's energy density in (sf, sg, sh)."""
    rf = abs(T + EA * e + EA * sf * sf) + abs(EA * sf * sg) + abs(EA * sf)
    rg = abs(EA * sf * sg) + abs(T + EA * e + EA * sg * sg) + abs(EA * sg)
    rh = abs(EA * sf) + abs(EA * sg) + EA
    return rf, rg, rh


@njit
def stability_frequency(x, v, t, p):
    """The substep rule's frequency bound [rad/s] of the state (x, v) at time t: the Gershgorin bound
    on the tangent system (row sums of |Hessian of V_h| over the lumped masses), plus the Morison
    drag rate (:func:`riser_gym.physics.hydro.stability_w2`). The kernel gets the same bound from the
    last force evaluation of each control period."""
    _, w2 = internal_forces(x, x.shape[1] - 1, p, np.empty_like(x), True)
    return math.sqrt(stability_w2(w2, x, v, t, p, np.empty_like(x), True))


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
def n_substeps(x, v, t, phys):
    """Substeps per control period for the state (x, v) at time t (the kernel's rule)."""
    return substeps_for(stability_frequency(x, v, t, phys), phys)
