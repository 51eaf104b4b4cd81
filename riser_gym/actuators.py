"""Actuator chain, per direction (MODEL.md section 4)::

    command u_d -> saturation clip(u_d, -u_M, u_M) -> hysteresis quantizer Q
               -> fault u_h(t) * u + u_f(t) -> unknown gain omega(t) -> vessel force

The stages are numba functions on plain numbers and arrays; the batched kernel calls
:func:`actuate` for every env and direction, and the small Python components below
(:class:`Saturation`, :class:`HysteresisQuantizer`, :class:`Fault`, :class:`UnknownGain`,
:class:`ActuatorChain`) wrap the same functions with explicit state and ``reset()``.

Hysteresis quantizer (Zhou, Wen, Yang, IEEE TAC 2014): levels u_j = rho^(1-j) u_min,
delta = (1 - rho)/(1 + rho), outputs {0, +-u_j, +-u_j (1 + delta)}. Its state is the previous
output, stored exactly as a signed level code: 0 for 0, 2j-1 for u_j, 2j for u_j (1 + delta).
An output holds while |u| stays inside its band (0: [0, u_min]; u_j: (u_j/(1+delta),
u_j/(1-delta)]; u_j(1+delta): (u_j, u_j(1+delta)/(1-delta)]); leaving the band upwards gives the
rising map, downwards the falling map of MODEL.md. A sign change passes through 0.
"""

from __future__ import annotations

import math

import numpy as np

from riser_gym._jit import ensure_cache, njit
from riser_gym.layout import LAST, N_INFO, N_PARAM, A, I, W, info_slice, pack_actuators, pack_schedule
from riser_gym.params import ActuatorParams, FaultSchedule


@njit
def saturate(u, u_M):
    """Hard saturation clip(u, -u_M, u_M) (paper eq. 8)."""
    return min(u_M, max(-u_M, u))


@njit
def level_magnitude(code, u_min, rho):
    """|output| of a level code (0, 2j-1 -> u_j, 2j -> u_j (1 + delta))."""
    c = abs(code)
    if c == 0:
        return 0.0
    j = (c + 1) // 2
    mag = u_min * (1.0 / rho) ** (j - 1)
    if c % 2 == 0:
        mag *= 1.0 + (1.0 - rho) / (1.0 + rho)
    return mag


@njit
def _level_index(a, u_min, rho):
    """j >= 1 with u_j < a <= u_{j+1} (requires a > u_min)."""
    r = 1.0 / rho
    j = int(math.floor(math.log(a / u_min) / math.log(r))) + 1
    if j < 1:
        j = 1
    while j > 1 and u_min * r ** (j - 1) >= a:
        j -= 1
    while u_min * r**j < a:
        j += 1
    return j


@njit
def _rising(a, u_min, rho, delta):
    if a <= u_min:
        return 0
    j = _level_index(a, u_min, rho)
    uj = u_min * (1.0 / rho) ** (j - 1)
    return 2 * j - 1 if a <= uj / (1.0 - delta) else 2 * j


@njit
def _falling(a, u_min, rho, delta):
    b = a * (1.0 + delta)
    if b <= u_min:
        return 0
    j = _level_index(b, u_min, rho)
    uj = u_min * (1.0 / rho) ** (j - 1)
    return 2 * j - 1 if a <= uj else 2 * j


@njit
def quantize_code(u, code_prev, u_min, rho):
    """Next signed level code of the hysteresis quantizer for input u (the state machine)."""
    delta = (1.0 - rho) / (1.0 + rho)
    a = abs(u)
    sgn = 1 if u > 0 else (-1 if u < 0 else 0)
    prev = code_prev
    if prev != 0 and (prev > 0) != (sgn > 0):
        prev = 0  # the input crossed zero since the last sample
    c = abs(prev)
    if c == 0:
        if a <= u_min:
            return 0
        return sgn * _rising(a, u_min, rho, delta)
    j = (c + 1) // 2
    uj = u_min * (1.0 / rho) ** (j - 1)
    if c % 2 == 1:
        lo, hi = uj / (1.0 + delta), uj / (1.0 - delta)
    else:
        lo, hi = uj, uj * (1.0 + delta) / (1.0 - delta)
    if lo < a <= hi:
        return prev
    if a > hi:
        return sgn * _rising(a, u_min, rho, delta)
    return sgn * _falling(a, u_min, rho, delta)


@njit
def schedule_active(t, p, base):
    """Is the fault schedule stored at ``p[base:base + W.size]`` active at t?

    Block: (t_on, t_off) x W.max_windows, n_windows, period, on_time, start.
    """
    n = int(p[base + W.n_windows])
    for k in range(n):
        if p[base + 2 * k] <= t < p[base + 2 * k + 1]:
            return True
    period = p[base + W.period]
    start = p[base + W.start]
    if period > 0.0 and t >= start:
        return ((t - start) % period) < p[base + W.on_time]
    return False


@njit
def gain_at(t, omega0, flip_time):
    """Unknown control gain omega(t): omega0, sign reversed from flip_time on."""
    return omega0 if t < flip_time else -omega0


@njit
def actuate(u_d, t, p, d, info):
    """Run the chain for direction d at time t with parameters ``p`` (a P row).

    Updates the quantizer state, counters, last values and fault flags in ``info`` (an info
    block) and returns the force on the vessel omega(t) (u_h(t) Q(sat(u_d)) + u_f(t)) [N]
    (without the vessel disturbance).
    """
    a0 = A.base + A.stride * d
    u_M = p[a0 + A.u_M]
    u_s = saturate(u_d, u_M)
    if abs(u_d) >= u_M:
        info[I.saturated + d] += 1.0
    if p[a0 + A.quantize] != 0.0:
        prev = int(info[I.qcode + d])
        code = quantize_code(u_s, prev, p[a0 + A.u_min], p[a0 + A.rho])
        if code != prev:
            info[I.events + d] += 1.0
        info[I.qcode + d] = code
        mag = level_magnitude(code, p[a0 + A.u_min], p[a0 + A.rho])
        u_q = mag if code > 0 else -mag
    else:
        u_q = u_s
    u_h, u_f, om = fault_state(t, p, d, info)
    u_a = u_h * u_q + u_f
    force = om * u_a
    info[I.last + 3 * LAST.command + d] = u_d
    info[I.last + 3 * LAST.saturated + d] = u_s
    info[I.last + 3 * LAST.quantized + d] = u_q
    info[I.last + 3 * LAST.applied + d] = u_a
    info[I.last + 3 * LAST.force + d] = force
    return force


@njit
def fault_state(t, p, d, info):
    """Direction d's faults and gain at time t: (u_h(t), u_f(t) [N], omega(t)), also written to
    ``info`` (the active flags, the values, omega)."""
    a0 = A.base + A.stride * d
    uh_on = schedule_active(t, p, W.base + W.size * d)
    uf_on = schedule_active(t, p, W.base + W.size * (3 + d))
    u_h = p[a0 + A.u_h] if uh_on else 1.0
    u_f = p[a0 + A.u_f] if uf_on else 0.0
    om = gain_at(t, p[a0 + A.omega], p[a0 + A.omega_flip_time])
    info[I.fault_active + d] = 1.0 if uh_on else 0.0
    info[I.fault_active + 3 + d] = 1.0 if uf_on else 0.0
    info[I.omega + d] = om
    info[I.fault_u_h + d] = u_h
    info[I.fault_u_f + d] = u_f
    return u_h, u_f, om


@njit
def actuate_batch(commands, t, P, info, force):
    """The chain for a batch: ``commands[b, d]`` -> ``force[b, d]`` (``info[b]``: info blocks)."""
    for b in range(commands.shape[0]):
        for d in range(3):
            force[b, d] = actuate(commands[b, d], t[b], P[b], d, info[b])


# ---- Python components over the same functions --------------------------------------------


class Saturation:
    """Stateless hard saturation with bound ``u_M`` [N]."""

    stateful = False

    def __init__(self, u_M: float):
        ensure_cache()
        self.u_M = ActuatorParams(u_M=u_M).u_M[0]

    def __call__(self, u: float) -> float:
        return saturate(float(u), self.u_M)

    def reset(self):
        pass


class HysteresisQuantizer:
    """Hysteresis quantizer Q with density ``rho`` and first level ``u_min`` [N].

    State: the previous output (as its level code). ``events`` counts output changes.

    >>> q = HysteresisQuantizer(rho=0.6, u_min=2e3)
    >>> [q(u) for u in (1e3, 2.1e3, 2.7e3, 2.1e3, 1.7e3, 1.5e3)]
    [0.0, 2000.0, 2500.0, 2500.0, 2000.0, 0.0]
    """

    stateful = True

    def __init__(self, rho: float = 0.6, u_min: float = 2e3):
        ensure_cache()
        p = ActuatorParams(rho=rho, u_min=u_min)
        self.rho, self.u_min, self.delta = p.rho, p.u_min, p.delta
        self.reset()

    def reset(self):
        self.code = 0
        self.events = 0

    @property
    def output(self) -> float:
        mag = level_magnitude(self.code, self.u_min, self.rho)
        return mag if self.code > 0 else -mag

    def __call__(self, u: float) -> float:
        u = float(u)
        if not math.isfinite(u):
            raise ValueError(f"quantizer input u={u!r} must be finite")
        code = quantize_code(u, self.code, self.u_min, self.rho)
        self.events += int(code != self.code)
        self.code = code
        return self.output

    def levels(self, n: int) -> np.ndarray:
        """The first n positive output values u_1, u_1(1+delta), u_2, ..."""
        return np.array([level_magnitude(c, self.u_min, self.rho) for c in range(1, n + 1)])


class Fault:
    """Loss of effectiveness ``u_h`` and float (bias) ``u_f`` [N], each on its own schedule."""

    stateful = False

    def __init__(
        self,
        u_h: float = 0.7,
        u_f: float = 100.0,
        u_h_schedule: FaultSchedule | None = None,
        u_f_schedule: FaultSchedule | None = None,
    ):
        ensure_cache()
        p = ActuatorParams(
            u_h=u_h,
            u_f=u_f,
            u_h_schedule=u_h_schedule or FaultSchedule.always(),
            u_f_schedule=u_f_schedule or FaultSchedule.always(),
        )
        self.u_h, self.u_f = p.u_h[0], p.u_f[0]
        self._row = np.zeros(2 * W.size)
        pack_schedule(p.u_h_schedule[0], self._row[: W.size])
        pack_schedule(p.u_f_schedule[0], self._row[W.size :])

    def __call__(self, u: float, t: float) -> float:
        uh_on = schedule_active(t, self._row, 0)
        uf_on = schedule_active(t, self._row, W.size)
        return (self.u_h if uh_on else 1.0) * u + (self.u_f if uf_on else 0.0)

    def reset(self):
        pass


class UnknownGain:
    """omega(t): a nonzero gain, its sign reversed from ``flip_time`` [s] on."""

    stateful = False

    def __init__(self, omega: float = 1.0, flip_time: float = math.inf):
        ensure_cache()
        p = ActuatorParams(omega=omega, omega_flip_time=flip_time)
        self.omega, self.flip_time = p.omega[0], p.omega_flip_time[0]

    def __call__(self, u: float, t: float) -> float:
        return gain_at(t, self.omega, self.flip_time) * u

    def reset(self):
        pass


class ActuatorChain:
    """The whole chain for ``n_envs`` envs x 3 directions, on the kernel's packed rows.

    ``step(commands[n_envs, 3], t)`` returns the vessel forces and updates ``events``
    (quantizer output changes), ``saturated`` (samples with |u_d| >= u_M) and ``last``
    (n_envs, 5, 3): commanded, saturated, quantized, applied, force.
    """

    def __init__(self, params: ActuatorParams | None = None, n_envs: int = 1, action_scale=None):
        ensure_cache()
        params = params or ActuatorParams()
        omega = params.omega if params.omega is not None else (1.0, 1.0, 1.0)
        scale = np.broadcast_to(action_scale if action_scale is not None else params.u_M, (3,))
        self.n_envs = n_envs
        self.P = np.zeros((n_envs, N_PARAM))
        for b in range(n_envs):
            pack_actuators(params, omega, scale, self.P[b])
        self.reset()

    def reset(self):
        self.info = np.zeros((self.n_envs, N_INFO))

    events = property(lambda self: self.info[:, info_slice("events")].astype(np.int64))
    saturated = property(lambda self: self.info[:, info_slice("saturated")].astype(np.int64))
    last = property(lambda self: self.info[:, info_slice("last")].reshape(self.n_envs, 5, 3))

    def step(self, commands, t) -> np.ndarray:
        commands = np.asarray(commands, dtype=np.float64).reshape(self.n_envs, 3)
        if not np.all(np.isfinite(commands)):
            raise ValueError(f"commands must be finite, got {commands.tolist()}")
        t = np.broadcast_to(np.asarray(t, dtype=np.float64), (self.n_envs,)).copy()
        force = np.empty((self.n_envs, 3))
        actuate_batch(commands, t, self.P, self.info, force)
        return force
