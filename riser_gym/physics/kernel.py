"""numba kernels of the 3-D riser-vessel model: forces from a discrete energy, Verlet substeps.

State of one env: ``x[d, j]`` and ``v[d, j]`` with d in (f, g, h) and nodes j = 0..N
(z_j = j dz, node 0 is the clamp and stays 0, node N carries the vessel).

Discrete potential (MODEL.md section 5)::

    V_h = sum_k dz [ T/2 (sf_k^2 + sg_k^2) + EA/2 e_k^2 ] + sum_{i=0}^{N-1} w_i EI/2 (kf_i^2 + kg_i^2)

with cell slopes s_k = (x_{k+1} - x_k)/dz, cell strain e_k = sh_k + (sf_k^2 + sg_k^2)/2,
nodal curvatures k_i = (x_{i+1} - 2 x_i + x_{i-1})/dz^2 with the clamp ghost x_{-1} = x_1,
weights w_0 = dz/2, w_i = dz, and no curvature term at the free top (moment free).
Lumped masses m dz (interior) and m dz/2 + M (top). The nodal forces are -dV_h/dx, so every
boundary condition, including the nonlinear vessel equations, follows from V_h.

Time integration: velocity Verlet (kick-drift-kick, one force evaluation per substep),
damping taken implicitly in the first half kick, the top force held over a control period
(zero-order hold), distributed loads interpolated linearly in time over the period.
"""

from __future__ import annotations

import math

import numpy as np
from numba import get_thread_id, prange

from riser_gym._jit import njit
from riser_gym.actuators import actuate, fault_state
from riser_gym.layout import (
    A_BASE,
    A_SCALE,
    DIVERGED,
    I_ENERGY,
    I_LOADT,
    I_MAXD,
    I_NSUB,
    I_REW,
    I_STATUS,
    I_T,
    I_TOP,
    I_W2,
    K_MAXD,
    K_OBSACT,
    K_OBSB,
    K_OBSFULL,
    K_VS,
    K_WE,
    K_WR,
    K_WT,
    K_XS,
    L_AD,
    L_CALPHA,
    L_CBETA,
    L_CD,
    L_CL,
    L_D,
    L_DIST,
    L_OMC,
    L_RHO,
    L_SALPHA,
    L_SBETA,
    L_ST,
    L_THFG0,
    L_THFG1,
    L_THFGW,
    L_THH0,
    L_THH1,
    L_THHW,
    L_UAMP,
    L_UBAR,
    L_VES,
    N_ACT,
    N_INFO,
    OK,
    P_C,
    P_CFL,
    P_DIV,
    P_DT_CTRL,
    P_DZ,
    P_EA,
    P_EI,
    P_L,
    P_M_LIN,
    P_M_VES,
    P_MAXSUB,
    P_T,
    UNSAFE,
)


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
def max_frequency(x, N, dz, m, M, T, EA, EI):
    """Gershgorin bound on the largest angular frequency of the tangent system [rad/s].

    Row sums of |Hessian of V_h| divided by the lumped mass, from the current state; the kernel
    gets it with the last force evaluation of each control period (:func:`internal_forces`).
    """
    _, w2 = internal_forces(x, N, dz, T, EA, EI, np.empty_like(x), m, M, True)
    return math.sqrt(w2)


@njit
def substeps_for(w, phys):
    """Substeps per control period from the stability bound dt < cfl * 2 / omega_max, or -1 when
    that exceeds the cap ``P_MAXSUB`` (or the bound is not finite): the step is then a divergence."""
    if w == 0.0:
        return 1
    dt_max = phys[P_CFL] * 2.0 / w
    n = phys[P_DT_CTRL] / dt_max if dt_max > 0.0 else math.inf
    if not n <= phys[P_MAXSUB]:  # also NaN
        return -1
    return max(1, int(math.ceil(n)))


@njit
def n_substeps(x, N, phys):
    """Substeps per control period for state x."""
    return substeps_for(max_frequency(x, N, phys[P_DZ], phys[P_M_LIN], phys[P_M_VES], phys[P_T],
                                      phys[P_EA], phys[P_EI]), phys)


@njit
def vessel_disturbance(t, load):
    """(Theta_fg, Theta_h) [N] at time t."""
    if load[L_VES] == 0.0:
        return 0.0, 0.0
    th_fg = load[L_THFG0] + load[L_THFG1] * math.sin(load[L_THFGW] * t)
    th_h = load[L_THH0] + load[L_THH1] * math.sin(load[L_THHW] * t)
    return th_fg, th_h


@njit
def distributed_loads(t, load, N, dz, l, g_fg, g_h):
    """Lumped nodal loads [N] (Gamma(z_j, t) times the node's length) for nodes 0..N.

    U(z, t) = U0(t) z / l, so the vortex-shedding phase 4 pi f_q t is linear in the node
    index and cos(j theta) is generated by a rotation recurrence (no cos per node).
    """
    if load[L_DIST] == 0.0:
        for j in range(N + 1):
            g_fg[j] = 0.0
            g_h[j] = 0.0
        return
    u0 = load[L_UBAR] + load[L_UAMP] * math.sin(load[L_OMC] * t)
    half = 0.5 * load[L_RHO] * load[L_D] * u0 * u0
    # half-angle step: 2 pi f_q(z_j) t = j * psi
    psi = 2.0 * math.pi * load[L_ST] * u0 * dz * t / (l * load[L_D])
    cp, sp = math.cos(psi), math.sin(psi)
    ca, sa, cb, sb = load[L_CALPHA], load[L_SALPHA], load[L_CBETA], load[L_SBETA]
    c, s = 1.0, 0.0  # cos(j psi), sin(j psi)
    for j in range(N + 1):
        zl = j * dz / l
        w = dz if j < N else 0.5 * dz
        q = half * zl * zl * w
        c2 = c * c - s * s  # cos(2 j psi)
        s2 = 2.0 * c * s
        g_fg[j] = load[L_CD] * q * (1.0 + load[L_AD] * (c2 * ca - s2 * sa))
        g_h[j] = load[L_CL] * q * (c * cb - s * sb)
        c, s = c * cp - s * sp, s * cp + c * sp
    g_fg[0] = 0.0
    g_h[0] = 0.0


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
    dz = phys[P_DZ]
    m = phys[P_M_LIN]
    M = phys[P_M_VES]
    T = phys[P_T]
    EA = phys[P_EA]
    EI = phys[P_EI]
    c = phys[P_C]
    l = phys[P_L]
    period = phys[P_DT_CTRL]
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


@njit
def summarize(x, v, u_cmd, p, info):
    """One pass over the nodes: max |x|, the reward terms and the kinetic energy into ``info``.

    info[I_REW:I_REW + 4] = (reward, riser, top, effort), dimensionless (see the env docstring);
    returns the kinetic energy [J].
    """
    N = x.shape[1] - 1
    dz = p[P_DZ]
    xs2 = p[K_XS] * p[K_XS]
    half_m = 0.5 * p[P_M_LIN] * dz
    riser = 0.0
    kin = 0.0
    amax = 0.0
    for d in range(3):
        for j in range(1, N):
            xv = x[d, j]
            riser += xv * xv
            kin += v[d, j] * v[d, j]
            a = abs(xv)
            if a > amax:
                amax = a
        a = abs(x[d, N])
        if a > amax:
            amax = a
    top = x[0, N] ** 2 + x[1, N] ** 2 + x[2, N] ** 2
    riser = (dz * riser + 0.5 * dz * top) / (p[P_L] * xs2)
    kin = half_m * kin + 0.5 * (half_m + p[P_M_VES]) * (v[0, N] ** 2 + v[1, N] ** 2 + v[2, N] ** 2)
    top /= xs2
    eff = 0.0
    for d in range(3):
        e = u_cmd[d] / p[A_BASE + N_ACT * d + A_SCALE]
        eff += e * e
    eff /= 3.0
    info[I_MAXD] = amax
    for d in range(3):
        info[I_TOP + d] = x[d, N]
    info[I_REW + 1] = riser
    info[I_REW + 2] = top
    info[I_REW + 3] = eff
    info[I_REW] = -(p[K_WR] * riser + p[K_WT] * top + p[K_WE] * eff)
    return kin


@njit
def observe(x, v, p, obs):
    """Scaled observation: the 12 top measurements, then (full mode) the whole state."""
    N = x.shape[1] - 1
    dz = p[P_DZ]
    l = p[P_L]
    xs = p[K_XS]
    vs = p[K_VS]
    b = p[K_OBSB]
    for d in range(3):
        obs[4 * d] = min(b, max(-b, x[d, N] / xs))
        obs[4 * d + 1] = min(b, max(-b, (x[d, N] - x[d, N - 1]) / dz * l / xs))
        obs[4 * d + 2] = min(b, max(-b, v[d, N] / vs))
        obs[4 * d + 3] = min(b, max(-b, (v[d, N] - v[d, N - 1]) / dz * l / vs))
    if p[K_OBSFULL] != 0.0:
        o = 12
        for d in range(3):
            for j in range(1, N + 1):
                obs[o] = min(b, max(-b, x[d, j] / xs))
                obs[o + 3 * N] = min(b, max(-b, v[d, j] / vs))
                o += 1


@njit
def views(S, b):
    """x, v, F (3, N+1), the load cache G (2, N+1) and the info block of env b (views of S[b])."""
    n1 = (S.shape[1] - N_INFO) // 11
    X = S[b, :11 * n1].reshape((11, n1))  # one reshape; row slices of it are cheap
    return X[0:3], X[3:6], X[6:9], X[9:11], S[b, 11 * n1:11 * n1 + N_INFO]


@njit
def refresh(S, P, obs, b):
    """Recompute env b's internal force, load cache, observation, energy and read-outs."""
    x, v, F, G, info = views(S, b)
    p = P[b]
    N = x.shape[1] - 1
    V, w2 = internal_forces(x, N, p[P_DZ], p[P_T], p[P_EA], p[P_EI], F, p[P_M_LIN], p[P_M_VES], True)
    info[I_W2] = w2
    distributed_loads(info[I_T], p, N, p[P_DZ], p[P_L], G[0], G[1])
    info[I_LOADT] = info[I_T]
    for d in range(3):
        fault_state(info[I_T], p, d, info)
    observe(x, v, p, obs[b])
    if p[K_OBSACT] != 0.0:
        for d in range(3):
            obs[b, obs.shape[1] - 3 + d] = 0.0
    info[I_ENERGY] = summarize(x, v, np.zeros(3), p, info) + V


@njit
def step_env(S, P, commands, obs, b, scratch):
    """Advance env b one control period under ``commands[b]`` [N] (finite).

    The actuator chain (state and counters in its info block), the substep count from the
    stability bound, the Verlet substeps, the divergence and safety checks (status), the
    observation, the reward terms and the energy. On divergence the state is restored to the
    start of the step (so every output stays finite) and the status says DIVERGED.
    ``scratch``: (3, 11 (N + 1)) work rows.
    """
    n1 = (S.shape[1] - N_INFO) // 11
    L = 3 * n1
    N = n1 - 1
    backup = scratch[0, :3 * L]
    x, v, F, G, info = views(S, b)
    p = P[b]
    t = info[I_T]
    force = (actuate(commands[b, 0], t, p, 0, info), actuate(commands[b, 1], t, p, 1, info),
             actuate(commands[b, 2], t, p, 2, info))
    backup[:] = S[b, :3 * L]
    if info[I_LOADT] != t:  # cache invalid (NaN) or stale
        distributed_loads(t, p, N, p[P_DZ], p[P_L], G[0], G[1])
    ns = substeps_for(math.sqrt(info[I_W2]), p)  # bound of the current state (end of last step)
    info[I_NSUB] = max(ns, 0)
    g1 = scratch[1, :n1]
    gh1 = scratch[2, :n1]
    V = 0.0
    if ns > 0:
        V, w2 = advance(x, v, F, t, p, force, G[0], g1, G[1], gh1, ns)
        info[I_W2] = w2
        st, amax = check_state(x, v, p[P_DIV])
    else:  # too stiff to integrate within the cap: a divergence, the state is not advanced
        st, amax = DIVERGED, 0.0
    if st != OK:
        S[b, :3 * L] = backup
        info[I_LOADT] = t
        V, info[I_W2] = internal_forces(x, N, p[P_DZ], p[P_T], p[P_EA], p[P_EI], F, p[P_M_LIN],
                                        p[P_M_VES], True)
    else:
        G[0, :] = g1
        G[1, :] = gh1
        info[I_T] = t + p[P_DT_CTRL]
        info[I_LOADT] = info[I_T]
        if amax > p[K_MAXD]:
            st = UNSAFE
    info[I_STATUS] = st
    observe(x, v, p, obs[b])
    if p[K_OBSACT] != 0.0:
        no = obs.shape[1]
        for d in range(3):
            a = commands[b, d] / p[A_BASE + N_ACT * d + A_SCALE]
            obs[b, no - 3 + d] = min(1.0, max(-1.0, a))
    info[I_ENERGY] = summarize(x, v, commands[b], p, info) + V


@njit
def step_batch(S, P, commands, obs, scratch):
    """Advance every env one control period (serial; the default). See :func:`step_env`."""
    for b in range(S.shape[0]):
        step_env(S, P, commands, obs, b, scratch)


@njit(parallel=True)
def step_batch_parallel(S, P, commands, obs, scratch):
    """Same as :func:`step_batch` with the envs spread over numba threads (opt-in).

    ``scratch`` has one block of work rows per thread (``scratch[thread]``); results equal the
    serial kernel's.
    """
    for b in prange(S.shape[0]):
        step_env(S, P, commands, obs, b, scratch[get_thread_id()])


@njit
def commands_from_actions(actions, P, cmd):
    """cmd[b] = clip(actions[b], -1, 1) * action scale of env b [N]; actions (B, 3) or (3,) for B = 1.

    False, with ``cmd`` untouched, if any action is not finite.
    """
    a = actions.reshape((-1, 3))
    for b in range(a.shape[0]):
        for d in range(3):
            if not np.isfinite(a[b, d]):
                return False
    for b in range(a.shape[0]):
        for d in range(3):
            cmd[b, d] = min(1.0, max(-1.0, a[b, d])) * P[b, A_BASE + N_ACT * d + A_SCALE]
    return True


@njit
def act_batch(S, P, cmd, obs, scratch, actions):
    """The env step: actions in [-1, 1] to commands (:func:`commands_from_actions`), then
    :func:`step_batch`. False, with nothing changed, if an action is not finite.
    (``actions`` last, so that the other arguments can be bound once.)"""
    if not commands_from_actions(actions, P, cmd):
        return False
    step_batch(S, P, cmd, obs, scratch)
    return True


@njit
def act_batch_parallel(S, P, cmd, obs, scratch, actions):
    """:func:`act_batch` with :func:`step_batch_parallel` (opt-in)."""
    if not commands_from_actions(actions, P, cmd):
        return False
    step_batch_parallel(S, P, cmd, obs, scratch)
    return True
