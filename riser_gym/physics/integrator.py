"""Time integration over one control period, and the divergence check.

Velocity Verlet (kick-drift-kick, one force evaluation per substep), damping taken implicitly in
the first half kick, the top force held over the control period (zero-order hold), distributed
loads interpolated linearly in time over the period; Morison drag (``hydro="morison"``) at the
half-step velocity, held over the two half kicks at that time.
"""

from __future__ import annotations

import numpy as np

from riser_gym._jit import njit
from riser_gym.layout import DIVERGED, HYDRO_MORISON, OK, P
from riser_gym.physics.forces import internal_forces
from riser_gym.physics.hydro import current_per_node, drag_coefficient, node_drag, top_drag
from riser_gym.physics.loads import distributed_loads, vessel_disturbance


@njit
def advance(x, v, F, t, phys, top_force, g0, g1, gh0, gh1, nsub, D):
    """Advance one env over one control period with the actuator force ``top_force[3]`` held.

    Returns the potential energy V_h [J] and the omega_max^2 bound at the end (both from the last
    force evaluation).
    ``phys`` is the env's P row. ``F`` holds the internal force at x (input and output).
    ``g0``/``gh0`` hold the transverse/axial nodal loads at t (input); ``g1``/``gh1`` receive
    those at t + period (output), interpolated linearly in between. With Morison loads the drag is
    taken at the half-step velocity and held over the two half kicks at that time (first order in
    the drag); ``D`` (3, N + 1) receives the drag of the last substep (for the substep rule).
    """
    N = x.shape[1] - 1
    dz = phys[P.dz]
    m = phys[P.m]
    m_t = m + phys[P.m_a]  # transverse mass per length (added mass with Morison loads)
    M = phys[P.M]
    c = phys[P.c]
    period = phys[P.control_period]
    morison = phys[P.hydro] == HYDRO_MORISON
    mix = phys[P.load_general] != 0.0 and phys[P.distributed] != 0.0  # two load rows in f, g, h
    h = period / nsub
    kappa = drag_coefficient(phys)
    distributed_loads(t + period, phys, N, dz, phys[P.l], g1, gh1, x)
    th_fg, th_h = vessel_disturbance(t, phys)
    # half-kick factor k, implicit damping divisor d, explicit damping fraction c: transverse and
    # axial, interior and top node
    kt, dt, ct = _kick(h, c, m_t, dz, M, False)
    ka, da, ca = _kick(h, c, m, dz, M, False)
    Kt, Dt, Ct = _kick(h, c, m_t, dz, M, True)
    Ka, Da, Ca = _kick(h, c, m, dz, M, True)
    u = current_per_node(t, phys, N) if morison else 0.0
    # first half kick of substep 0 (damping implicit)
    for j in range(1, N):
        lf, lg, lh = _directions(g0[j], gh0[j], mix, phys)
        a0, a1, a2 = F[0, j] + lf, F[1, j] + lg, F[2, j] + lh
        if morison:
            d0, d1, d2 = node_drag(x, v, j, dz, u, kappa, phys)
            a0, a1, a2 = a0 + d0, a1 + d1, a2 + d2
        v[0, j] = (v[0, j] + kt * a0) * dt
        v[1, j] = (v[1, j] + kt * a1) * dt
        v[2, j] = (v[2, j] + ka * a2) * da
    lf, lg, lh = _directions(g0[N], gh0[N], mix, phys)
    a0, a1, a2 = F[0, N] + lf, F[1, N] + lg, F[2, N] + lh
    if morison:
        d0, d1, d2 = top_drag(x, v, N, dz, u, kappa, phys)
        a0, a1, a2 = a0 + d0, a1 + d1, a2 + d2
    v[0, N] = (v[0, N] + Kt * (a0 + th_fg + top_force[0])) * Dt
    v[1, N] = (v[1, N] + Kt * (a1 + th_fg + top_force[1])) * Dt
    v[2, N] = (v[2, N] + Ka * (a2 + th_h + top_force[2])) * Da
    for s in range(nsub):
        # drift
        for d in range(3):
            for j in range(1, N + 1):
                x[d, j] += h * v[d, j]
        # new force; second half kick (damping explicit at the half step), fused with the next
        # substep's first half kick (same time, same loads) except after the last substep
        last = s == nsub - 1
        V, w2 = internal_forces(x, N, phys, F, last)
        w1 = (s + 1.0) / nsub
        ts = t + (s + 1.0) * h
        th_fg, th_h = vessel_disturbance(ts, phys)
        if morison:
            u = current_per_node(ts, phys, N)
            for j in range(1, N):
                gf = g0[j] + w1 * (g1[j] - g0[j])
                gh = gh0[j] + w1 * (gh1[j] - gh0[j])
                d0, d1, d2 = node_drag(x, v, j, dz, u, kappa, phys)  # fused: one pass over the nodes
                D[0, j], D[1, j], D[2, j] = d0, d1, d2
                lf, lg, lh = _directions(gf, gh, mix, phys)
                a0, a1, a2 = F[0, j] + lf + d0, F[1, j] + lg + d1, F[2, j] + lh + d2
                _second_kick(v, j, a0, a1, a2, kt, ct, dt, ka, ca, da, last)
            D[0, N], D[1, N], D[2, N] = top_drag(x, v, N, dz, u, kappa, phys)
        elif mix:
            for j in range(1, N):
                gf = g0[j] + w1 * (g1[j] - g0[j])
                gh = gh0[j] + w1 * (gh1[j] - gh0[j])
                lf, lg, lh = _directions(gf, gh, mix, phys)
                _second_kick(v, j, F[0, j] + lf, F[1, j] + lg, F[2, j] + lh, kt, ct, dt, ka, ca, da, last)
        else:  # the paper's loads (the default path)
            for j in range(1, N):
                gf = g0[j] + w1 * (g1[j] - g0[j])
                gh = gh0[j] + w1 * (gh1[j] - gh0[j])
                _second_kick(v, j, F[0, j] + gf, F[1, j] + gf, F[2, j] + gh, kt, ct, dt, ka, ca, da, last)
        gf = g0[N] + w1 * (g1[N] - g0[N])
        gh = gh0[N] + w1 * (gh1[N] - gh0[N])
        lf, lg, lh = _directions(gf, gh, mix, phys)
        a0 = F[0, N] + lf + th_fg + top_force[0]
        a1 = F[1, N] + lg + th_fg + top_force[1]
        a2 = F[2, N] + lh + th_h + top_force[2]
        if morison:  # D[:, N] from the interior pass
            a0, a1, a2 = a0 + D[0, N], a1 + D[1, N], a2 + D[2, N]
        _second_kick(v, N, a0, a1, a2, Kt, Ct, Dt, Ka, Ca, Da, last)
    return V, w2


@njit(inline="always")
def _directions(g_a, g_b, mix, p):
    """The nodal loads (f, g, h) from the two load rows: the paper's (g_a, g_a, g_b), or with a
    current profile or the consistent shedding (in-line g_a, lift g_b) along the columns ``k_*``."""
    if mix:
        return p[P.k_ff] * g_a + p[P.k_fh] * g_b, p[P.k_gf] * g_a + p[P.k_gh] * g_b, p[P.k_hh] * g_b
    return g_a, g_a, g_b


@njit(inline="always")
def _second_kick(v, j, a0, a1, a2, kt, ct, dt, ka, ca, da, last):
    """Second half kick of node j under the accelerating forces a (explicit damping), fused with
    the next substep's first half kick (implicit damping) unless ``last``."""
    v0 = v[0, j] + kt * a0 - ct * v[0, j]
    v1 = v[1, j] + kt * a1 - ct * v[1, j]
    v2 = v[2, j] + ka * a2 - ca * v[2, j]
    if not last:
        v0 = (v0 + kt * a0) * dt
        v1 = (v1 + kt * a1) * dt
        v2 = (v2 + ka * a2) * da
    v[0, j] = v0
    v[1, j] = v1
    v[2, j] = v2


@njit(inline="always")
def _kick(h, c, m, dz, M, top):
    """(h/2/mu, implicit damping divisor 1/(1 + h/2 gamma), explicit damping fraction h/2 gamma)
    of an interior node (lumped mass mu = m dz, gamma = c/m) or of the top node (mu = m dz/2 + M,
    gamma = c dz/2 / mu), for mass per length m and distributed damping c."""
    if top:
        mu = 0.5 * m * dz + M
        gam = 0.5 * c * dz / mu
        k = 0.5 * h * (1.0 / mu)
    else:
        gam = c / m
        k = 0.5 * h * (1.0 / (m * dz))
    return k, 1.0 / (1.0 + 0.5 * h * gam), 0.5 * h * gam


@njit
def check_state(x, v, bound):
    """OK, or DIVERGED when a value is non-finite or |x| exceeds ``bound``; also max |x|."""
    N = x.shape[1] - 1
    amax = 0.0
    for d in range(3):
        for j in range(N + 1):
            a = abs(x[d, j])
            if not (a <= bound) or not np.isfinite(v[d, j]):  # NaN fails the comparison
                return DIVERGED, a
            if a > amax:
                amax = a
    return OK, amax
