"""Time integration over one control period, and the divergence check.

Velocity Verlet (kick-drift-kick, one force evaluation per substep), damping taken implicitly in
the first half kick, the top force held over the control period (zero-order hold), distributed
loads interpolated linearly in time over the period.
"""

from __future__ import annotations

import numpy as np

from riser_gym._jit import njit
from riser_gym.layout import DIVERGED, OK, P
from riser_gym.physics.forces import internal_forces
from riser_gym.physics.loads import distributed_loads, vessel_disturbance


@njit
def advance(x, v, F, t, phys, top_force, g0, g1, gh0, gh1, nsub):
    """Advance one env over one control period with the actuator force ``top_force[3]`` held.

    Returns the potential energy V_h [J] and the omega_max^2 bound at the end (both from the last
    force evaluation).
    ``phys`` is the env's P row. ``F`` holds the internal force at x (input and output).
    ``g0``/``gh0`` hold the transverse/axial nodal loads at t (input); ``g1``/``gh1`` receive
    those at t + period (output), interpolated linearly in between.
    """
    N = x.shape[1] - 1
    dz = phys[P.dz]
    m = phys[P.m]
    M = phys[P.M]
    T = phys[P.T]
    EA = phys[P.EA]
    EI = phys[P.EI]
    c = phys[P.c]
    l = phys[P.l]
    period = phys[P.control_period]
    h = period / nsub
    gam_in = c / m  # damping rate of interior nodes [1/s]
    mu_top = 0.5 * m * dz + M
    gam_top = 0.5 * c * dz / mu_top
    inv_mu = 1.0 / (m * dz)
    inv_top = 1.0 / mu_top
    distributed_loads(t + period, phys, N, dz, l, g1, gh1)
    th_fg, th_h = vessel_disturbance(t, phys)
    fi = 0.5 * h * inv_mu
    di = 1.0 / (1.0 + 0.5 * h * gam_in)
    ci = 0.5 * h * gam_in
    ft = 0.5 * h * inv_top
    dt_ = 1.0 / (1.0 + 0.5 * h * gam_top)
    ct = 0.5 * h * gam_top
    # first half kick of substep 0 (damping implicit)
    for j in range(1, N):
        v[0, j] = (v[0, j] + fi * (F[0, j] + g0[j])) * di
        v[1, j] = (v[1, j] + fi * (F[1, j] + g0[j])) * di
        v[2, j] = (v[2, j] + fi * (F[2, j] + gh0[j])) * di
    v[0, N] = (v[0, N] + ft * (F[0, N] + g0[N] + th_fg + top_force[0])) * dt_
    v[1, N] = (v[1, N] + ft * (F[1, N] + g0[N] + th_fg + top_force[1])) * dt_
    v[2, N] = (v[2, N] + ft * (F[2, N] + gh0[N] + th_h + top_force[2])) * dt_
    for s in range(nsub):
        # drift
        for d in range(3):
            for j in range(1, N + 1):
                x[d, j] += h * v[d, j]
        # new force; second half kick (damping explicit at the half step), fused with the next
        # substep's first half kick (same time, same loads) except after the last substep
        last = s == nsub - 1
        V, w2 = internal_forces(x, N, dz, T, EA, EI, F, m, M, last)
        w1 = (s + 1.0) / nsub
        th_fg, th_h = vessel_disturbance(t + (s + 1.0) * h, phys)
        for j in range(1, N + 1):
            gf = g0[j] + w1 * (g1[j] - g0[j])
            gh = gh0[j] + w1 * (gh1[j] - gh0[j])
            if j < N:
                a0, a1, a2, c_, k_, dd = F[0, j] + gf, F[1, j] + gf, F[2, j] + gh, ci, fi, di
            else:
                a0 = F[0, N] + gf + th_fg + top_force[0]
                a1 = F[1, N] + gf + th_fg + top_force[1]
                a2 = F[2, N] + gh + th_h + top_force[2]
                c_, k_, dd = ct, ft, dt_
            v0 = v[0, j] + k_ * a0 - c_ * v[0, j]
            v1 = v[1, j] + k_ * a1 - c_ * v[1, j]
            v2 = v[2, j] + k_ * a2 - c_ * v[2, j]
            if not last:
                v0 = (v0 + k_ * a0) * dd
                v1 = (v1 + k_ * a1) * dd
                v2 = (v2 + k_ * a2) * dd
            v[0, j] = v0
            v[1, j] = v1
            v[2, j] = v2
    return V, w2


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
