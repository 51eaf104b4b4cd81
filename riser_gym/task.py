"""The task on top of the physics: observation, reward (the termination cost included) and the
end of an episode, as numba functions the step kernel calls.

Reward terms (dimensionless): R = (1/l) int (f^2 + g^2 + h^2) dz / x_scale^2 along the riser,
P = (f_l^2 + g_l^2 + h_l^2) / x_scale^2 at the top, E = mean(a^2) of the clipped actions;
reward = -(w_riser R + w_top P + w_effort E). A step that ends the episode early (status not OK)
also costs ``(w_riser + w_top) (max_displacement / x_scale)^2`` for each step left of
``episode_steps``, so failing is never cheaper than staying within the bound.
"""

from __future__ import annotations

from riser_gym._jit import njit
from riser_gym.layout import OK, UNSAFE, A, I, P
from riser_gym.limits import termination_cost
from riser_gym.observation import N_ACTION, N_LIMITS, O


@njit
def summarize(x, v, u_cmd, p, info):
    """One pass over the nodes: max |x|, the reward terms and the kinetic energy into ``info``.

    Writes the reward (before any termination cost) and its terms ``reward_riser``, ``reward_top``,
    ``reward_effort``, the peak deflection and the top displacements; returns the kinetic energy [J].
    """
    N = x.shape[1] - 1
    dz = p[P.dz]
    xs2 = p[P.x_scale] * p[P.x_scale]
    half_m = 0.5 * p[P.m] * dz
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
    riser = (dz * riser + 0.5 * dz * top) / (p[P.l] * xs2)
    kin = half_m * kin + 0.5 * (half_m + p[P.M]) * (v[0, N] ** 2 + v[1, N] ** 2 + v[2, N] ** 2)
    if p[P.m_a] != 0.0:  # the transverse added mass moves with the riser
        kt = 0.0
        for j in range(1, N):
            kt += v[0, j] * v[0, j] + v[1, j] * v[1, j]
        kin += 0.5 * p[P.m_a] * dz * (kt + 0.5 * (v[0, N] ** 2 + v[1, N] ** 2))
    top /= xs2
    eff = 0.0
    for d in range(3):
        e = u_cmd[d] / p[A.base + A.stride * d + A.action_scale]
        eff += e * e
    eff /= 3.0
    info[I.max_deflection] = amax
    for d in range(3):
        info[I.top + d] = x[d, N]
    info[I.reward_riser] = riser
    info[I.reward_top] = top
    info[I.reward_effort] = eff
    info[I.reward] = -(p[P.w_riser] * riser + p[P.w_top] * top + p[P.w_effort] * eff)
    return kin


@njit
def observe(x, v, u_cmd, p, obs):
    """The scaled observation (:mod:`riser_gym.observation`): the 12 top measurements, then (full
    mode) the whole state, then (include_action) the clipped action ``u_cmd / action_scale``."""
    N = x.shape[1] - 1
    dz = p[P.dz]
    l = p[P.l]
    xs = p[P.x_scale]
    vs = p[P.v_scale]
    b = p[P.obs_bound]
    for d in range(3):
        o = O.stride * d
        obs[o + O.displacement] = min(b, max(-b, x[d, N] / xs))
        obs[o + O.slope] = min(b, max(-b, (x[d, N] - x[d, N - 1]) / dz * l / xs))
        obs[o + O.velocity] = min(b, max(-b, v[d, N] / vs))
        obs[o + O.slope_rate] = min(b, max(-b, (v[d, N] - v[d, N - 1]) / dz * l / vs))
    if p[P.full] != 0.0:
        o = O.boundary
        for d in range(3):
            for j in range(1, N + 1):
                obs[o] = min(b, max(-b, x[d, j] / xs))
                obs[o + 3 * N] = min(b, max(-b, v[d, j] / vs))
                o += 1
    if p[P.include_action] != 0.0:
        no = obs.shape[0]
        for d in range(3):
            a = u_cmd[d] / p[A.base + A.stride * d + A.action_scale]
            obs[no - 3 + d] = min(1.0, max(-1.0, a))


@njit
def observe_limits(p, info, obs):
    """The measured limit quantities of ``info`` (after :func:`riser_gym.limits.engineering`), each
    over its limit, into their place before the action (:data:`riser_gym.observation.LIMIT_QUANTITIES`)."""
    o = obs.shape[0] - N_LIMITS - (N_ACTION if p[P.include_action] != 0.0 else 0)
    b = p[P.obs_bound]
    obs[o] = min(b, info[I.angle_top] / p[P.max_angle_top])
    obs[o + 1] = min(b, info[I.angle_bottom] / p[P.max_angle_bottom])
    obs[o + 2] = min(b, info[I.offset_pct] / p[P.max_offset_pct])
    obs[o + 3] = min(b, info[I.stroke] / p[P.max_stroke])


@njit
def end_of_step(p, info, status, amax):
    """Status of the step (a state beyond ``max_displacement`` is UNSAFE; in the engineering task
    one beyond an engineering limit instead), the step count and the termination cost of an early
    end, into ``info``."""
    limits = p[P.limits] != 0.0
    if status == OK and (info[I.limit] != 0.0 if limits else amax > p[P.max_displacement]):
        status = UNSAFE
    info[I.status] = status
    info[I.steps] += 1.0
    if status != OK:
        if limits:
            cost = termination_cost(p)
        else:
            ratio = p[P.max_displacement] / p[P.x_scale]
            cost = (p[P.w_riser] + p[P.w_top]) * ratio * ratio
        info[I.reward] -= cost * max(0.0, p[P.episode_steps] - info[I.steps])
