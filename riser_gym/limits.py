"""Engineering limits of the deepwater task (``TaskSettings.limits``), as numba functions the step
kernel calls: flex-joint angles, effective tension, von Mises stress, tensioner stroke and vessel
offset (docs/MODEL.md, "Engineering limits", gives each limit and its source).
"""

from __future__ import annotations

import math

from riser_gym._jit import njit
from riser_gym.layout import STRAIN_EXACT, I, P

_DEG = 180.0 / math.pi


@njit(inline="always")
def _cell_tension(x, k, p, inv):
    """Effective tension [N] of cell k: T(z) plus the elastic part of the strain model."""
    sf = (x[0, k + 1] - x[0, k]) * inv
    sg = (x[1, k + 1] - x[1, k]) * inv
    sh = (x[2, k + 1] - x[2, k]) * inv
    T = p[P.T] - p[P.w_s] * (p[P.l] - (k + 0.5) * p[P.dz])
    q2 = sf * sf + sg * sg
    if p[P.strain] == STRAIN_EXACT:
        lam = math.sqrt((1.0 + sh) * (1.0 + sh) + q2)
        return T + p[P.EA] * (sh * (2.0 + sh) + q2) / (lam + 1.0)
    return T + p[P.EA] * (sh + 0.5 * q2)


@njit
def engineering(x, p, info):
    """The limit quantities of the state x into ``info``, the code of the first limit exceeded
    (``limit``, 0: none) and the task's reward (angle terms and effort; ``reward_effort`` must be
    set)."""
    N = x.shape[1] - 1
    dz = p[P.dz]
    inv = 1.0 / dz
    # top flex joint: the riser's angle to the vertical at the vessel (the vessel does not rotate)
    sf = x[0, N] - x[0, N - 1]
    sg = x[1, N] - x[1, N - 1]
    top = math.atan2(math.sqrt(sf * sf + sg * sg), dz + x[2, N] - x[2, N - 1]) * _DEG
    # bottom: the model clamps the riser, so the lower flex joint's angle is estimated as the
    # string's angle at the bottom, atan(H / T_b), with the shear H = T_k |s_k| of the lowest cell k
    # above twice the bending length L_b = sqrt(EI / T_b) (the load below it neglected: a low
    # estimate by about q z_k / H)
    k = min(N - 1, int(math.ceil(2.0 * p[P.L_b] * inv)))
    T_b = p[P.T] - p[P.w_s] * p[P.l]
    T_k = p[P.T] - p[P.w_s] * (p[P.l] - (k + 0.5) * dz)
    b2 = 0.0
    for d in range(2):
        b = (x[d, k + 1] - x[d, k]) * inv * T_k / T_b
        b2 += b * b
    theta_b = math.atan(math.sqrt(b2))
    bottom = theta_b * _DEG
    # effective tension and von Mises stress (flooded pipe: the equal inner and outer pressures
    # cancel, sigma_vm = |T_eff| / A + E kappa D / 2 with A = EA / E)
    E = p[P.E]
    ea = p[P.EA]
    half_d = 0.5 * p[P.D]
    tmin = math.inf
    smax = 0.0
    t_prev = _cell_tension(x, 0, p, inv)
    # the clamp: the boundary layer's curvature theta_b / L_b (a grid cannot resolve it)
    kap = theta_b / p[P.L_b] if p[P.L_b] > 0.0 else 0.0
    k0 = 2.0 * math.sqrt((x[0, 1] - x[0, 0]) ** 2 + (x[1, 1] - x[1, 0]) ** 2) * inv * inv
    smax = abs(t_prev) * E / ea + E * max(kap, k0) * half_d
    tmin = t_prev
    for k in range(1, N):
        t_k = _cell_tension(x, k, p, inv)
        tmin = min(tmin, t_k)
        cf = x[0, k + 1] - 2.0 * x[0, k] + x[0, k - 1]
        cg = x[1, k + 1] - 2.0 * x[1, k] + x[1, k - 1]
        kap = math.sqrt(cf * cf + cg * cg) * inv * inv
        smax = max(smax, max(abs(t_prev), abs(t_k)) * E / ea + E * kap * half_d)
        t_prev = t_k
    smax = max(smax, abs(t_prev) * E / ea)  # the top node: moment free
    ratio = smax / p[P.yield_stress]
    stroke = abs(x[2, N])
    offset = 100.0 * math.sqrt(x[0, N] ** 2 + x[1, N] ** 2) / p[P.l]
    code = 0.0
    if not top <= p[P.max_angle_top]:
        code = 1.0
    elif not bottom <= p[P.max_angle_bottom]:
        code = 2.0
    elif not tmin > 0.0:
        code = 3.0
    elif not ratio <= p[P.max_stress_ratio]:
        code = 4.0
    elif not stroke <= p[P.max_stroke]:
        code = 5.0
    elif not offset <= p[P.max_offset_pct]:
        code = 6.0
    info[I.angle_top] = top
    info[I.angle_bottom] = bottom
    info[I.tension_min] = tmin
    info[I.stress_ratio] = ratio
    info[I.stroke] = stroke
    info[I.offset_pct] = offset
    info[I.limit] = code
    am = 0.5 * (top + bottom) / p[P.angle_mean_ref]
    ap = max(top, bottom) / p[P.angle_peak_ref]
    info[I.reward_angle_mean] = am * am
    info[I.reward_angle_peak] = ap * ap
    info[I.reward] = -(
        p[P.w_angle_mean] * am * am + p[P.w_angle_peak] * ap * ap + p[P.w_effort] * info[I.reward_effort]
    )


@njit
def termination_cost(p):
    """Cost per step left of an early end in the engineering task: the angle terms at the larger
    angle limit (within the limits no step costs more)."""
    a = max(p[P.max_angle_top], p[P.max_angle_bottom])
    am = a / p[P.angle_mean_ref]
    ap = a / p[P.angle_peak_ref]
    return p[P.w_angle_mean] * am * am + p[P.w_angle_peak] * ap * ap + p[P.w_effort]
