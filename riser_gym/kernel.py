"""The env step as one numba call: actuator chain -> physics (substeps) -> task, for a batch.

One kernel serves the single and the batched env (:class:`riser_gym.simulator.Simulator`); on
divergence (non-finite state, |x| beyond the bound, or more substeps than the cap) the physical
state is rolled back to the start of the step, so every output stays finite.
"""

from __future__ import annotations

import math

import numpy as np
from numba import get_thread_id, prange

from riser_gym._jit import njit
from riser_gym.actuators import actuate, fault_state
from riser_gym.layout import DIVERGED, N_INFO, OK, A, I, P
from riser_gym.limits import engineering
from riser_gym.physics.forces import internal_forces, substeps_for
from riser_gym.physics.hydro import stability_w2
from riser_gym.physics.integrator import advance, check_state
from riser_gym.physics.loads import distributed_loads
from riser_gym.physics.station import dp_start, dp_update
from riser_gym.task import end_of_step, observe, observe_limits, summarize


@njit
def views(S, b):
    """x, v, F (3, N+1), the load cache G (2, N+1) and the info block of env b (views of S[b])."""
    n1 = (S.shape[1] - N_INFO) // 11
    X = S[b, : 11 * n1].reshape((11, n1))  # one reshape; row slices of it are cheap
    return X[0:3], X[3:6], X[6:9], X[9:11], S[b, 11 * n1 : 11 * n1 + N_INFO]


@njit
def refresh(S, params, obs, b):
    """Recompute env b's internal force, load cache, observation, energy and read-outs."""
    x, v, F, G, info = views(S, b)
    p = params[b]
    N = x.shape[1] - 1
    V, w2 = internal_forces(x, N, p, F, True)
    info[I.w2] = stability_w2(w2, x, v, info[I.t], p, np.empty_like(x), True)
    distributed_loads(info[I.t], p, N, p[P.dz], p[P.l], G[0], G[1], x)
    info[I.load_t] = info[I.t]
    for d in range(3):
        fault_state(info[I.t], p, d, info)
    dp_start(x, v, p, info)
    zero = np.zeros(3)
    observe(x, v, zero, p, obs[b])
    info[I.energy] = summarize(x, v, zero, p, info) + V
    if p[P.limits] != 0.0:
        engineering(x, p, info)
        if p[P.observe_limits] != 0.0:
            observe_limits(p, info, obs[b])


@njit
def step_env(S, params, commands, obs, b, scratch):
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
    backup = scratch[0, : 3 * L]
    x, v, F, G, info = views(S, b)
    p = params[b]
    t = info[I.t]
    force = (
        actuate(commands[b, 0], t, p, 0, info),
        actuate(commands[b, 1], t, p, 1, info),
        actuate(commands[b, 2], t, p, 2, info),
    )
    if p[P.dp_period] > 0.0:  # station keeping: the DP thrusters act on top of the controller
        dpf, dpg = dp_update(x, v, p, info)
        force = (force[0] + dpf, force[1] + dpg, force[2])
    backup[:] = S[b, : 3 * L]
    if info[I.load_t] != t:  # cache invalid (NaN) or stale
        distributed_loads(t, p, N, p[P.dz], p[P.l], G[0], G[1], x)
    ns = substeps_for(math.sqrt(info[I.w2]), p)  # bound of the current state (end of last step)
    info[I.substeps] = max(ns, 0)
    g1 = scratch[1, :n1]
    gh1 = scratch[2, :n1]
    drag_work = scratch[1, n1 : 4 * n1].reshape((3, n1))
    V = 0.0
    if ns > 0:
        V, w2 = advance(x, v, F, t, p, force, G[0], g1, G[1], gh1, ns, drag_work)
        info[I.w2] = stability_w2(w2, x, v, t + p[P.control_period], p, drag_work, False)
        st, amax = check_state(x, v, p[P.divergence_bound])
    else:  # too stiff to integrate within the cap: a divergence, the state is not advanced
        st, amax = DIVERGED, 0.0
    if st != OK:
        S[b, : 3 * L] = backup
        info[I.load_t] = t
        V, w2 = internal_forces(x, N, p, F, True)
        info[I.w2] = stability_w2(w2, x, v, t, p, drag_work, True)
    else:
        G[0, :] = g1
        G[1, :] = gh1
        info[I.t] = t + p[P.control_period]
        info[I.load_t] = info[I.t]
    observe(x, v, commands[b], p, obs[b])
    info[I.energy] = summarize(x, v, commands[b], p, info) + V
    if p[P.limits] != 0.0:
        engineering(x, p, info)
        if p[P.observe_limits] != 0.0:
            observe_limits(p, info, obs[b])
    end_of_step(p, info, st, amax)


@njit
def step_batch(S, params, commands, obs, scratch):
    """Advance every env one control period (serial; the default). See :func:`step_env`."""
    for b in range(S.shape[0]):
        step_env(S, params, commands, obs, b, scratch)


@njit(parallel=True)
def step_batch_parallel(S, params, commands, obs, scratch):
    """Same as :func:`step_batch` with the envs spread over numba threads (opt-in).

    ``scratch`` has one block of work rows per thread (``scratch[thread]``); results equal the
    serial kernel's.
    """
    for b in prange(S.shape[0]):
        step_env(S, params, commands, obs, b, scratch[get_thread_id()])


@njit
def commands_from_actions(actions, params, cmd):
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
            cmd[b, d] = min(1.0, max(-1.0, a[b, d])) * params[b, A.base + A.stride * d + A.action_scale]
    return True


@njit
def act_batch(S, params, cmd, obs, scratch, actions):
    """The env step: actions in [-1, 1] to commands (:func:`commands_from_actions`), then
    :func:`step_batch`. False, with nothing changed, if an action is not finite.
    (``actions`` last, so that the other arguments can be bound once.)"""
    if not commands_from_actions(actions, params, cmd):
        return False
    step_batch(S, params, cmd, obs, scratch)
    return True


@njit(cache=False)  # embeds the parallel kernel, which is never cached (riser_gym._jit)
def act_batch_parallel(S, params, cmd, obs, scratch, actions):
    """:func:`act_batch` with :func:`step_batch_parallel` (opt-in)."""
    if not commands_from_actions(actions, params, cmd):
        return False
    step_batch_parallel(S, params, cmd, obs, scratch)
    return True
