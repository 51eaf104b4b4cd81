"""Validated parameter records of the riser-vessel model (SI units).

Every record is a frozen dataclass checked on creation. Build one with keyword
arguments (``RiserParams(T=8.11e7)``) or with :meth:`Record.make`, which turns
an unknown field name into a ``ValueError`` listing the allowed ones. Names
follow the paper's symbols (see ``shared/design/MODEL.md``).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

__all__ = [
    "Record",
    "RiserParams",
    "LoadParams",
    "NumericsParams",
    "FaultSchedule",
    "ActuatorParams",
    "record_fields",
]


def _check_number(name: str, value: Any, allowed: str, ok) -> float:
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name}={value!r} is not a number; allowed: {allowed}") from None
    if math.isnan(x) or not ok(x):
        raise ValueError(f"{name}={value!r} is invalid; allowed: {allowed}")
    return x


def _positive(name, value):
    return _check_number(name, value, "a finite number > 0", lambda x: 0 < x < math.inf)


def _nonneg(name, value):
    return _check_number(name, value, "a finite number >= 0", lambda x: 0 <= x < math.inf)


def _finite(name, value):
    return _check_number(name, value, "a finite number", math.isfinite)


def _triple(name, value, check):
    """Broadcast a scalar or a 3-sequence (directions f, g, h) and check each entry."""
    if np.ndim(value) == 0:
        value = (value, value, value)
    value = tuple(value)
    if len(value) != 3:
        raise ValueError(f"{name}={value!r} must be a scalar or 3 values (f, g, h)")
    return tuple(check(f"{name}[{i}]", v) for i, v in enumerate(value))


class Record:
    """Mixin for frozen parameter records: ``make`` and ``replace`` with name checks."""

    @classmethod
    def make(cls, **kwargs):
        names = {f.name for f in dataclasses.fields(cls)}
        unknown = sorted(set(kwargs) - names)
        if unknown:
            raise ValueError(
                f"unknown {cls.__name__} field(s) {unknown}; allowed: {sorted(names)}"
            )
        return cls(**kwargs)

    def replace(self, **kwargs):
        base = {f.name: getattr(self, f.name) for f in dataclasses.fields(self)}
        base.update(kwargs)
        return type(self).make(**base)


def record_fields(cls) -> list[str]:
    return [f.name for f in dataclasses.fields(cls)]


@dataclass(frozen=True)
class RiserParams(Record):
    """Physical parameters of the riser and the vessel (paper Section IV).

    Attributes:
        l: riser length [m].
        m: riser mass per unit length [kg/m].
        M: vessel mass [kg].
        T: riser tension [N].
        EI: bending stiffness [N m^2].
        EA: axial stiffness [N].
        c: distributed viscous damping [N s/m^2]; 0 allowed.
    """

    l: float = 1000.0
    m: float = 108.0
    M: float = 9.6e6
    T: float = 2.75e8
    EI: float = 1.22e5
    EA: float = 3.92e7
    c: float = 1.0

    def __post_init__(self):
        for name in ("l", "m", "M", "T", "EI", "EA"):
            object.__setattr__(self, name, _positive(name, getattr(self, name)))
        object.__setattr__(self, "c", _nonneg("c", self.c))


@dataclass(frozen=True)
class LoadParams(Record):
    """Ocean loads (MODEL.md section 3).

    Distributed loads per length on the riser [N/m]::

        Gamma_f = Gamma_g = 1/2 rho_s C_D U^2 D + A_D cos(4 pi f_q t + alpha0),  A_D = A_D_ratio * 1/2 rho_s C_D U^2 D
        Gamma_h = 1/2 rho_s C_L U^2 D cos(2 pi f_q t + beta0)
        U(z, t) = (U_bar + U_amp sin(omega_c t)) z / l,   f_q = St U / D

    Vessel disturbances [N]: Theta_f = Theta_g = Theta_fg_mean + Theta_fg_amp sin(Theta_fg_freq t),
    Theta_h = Theta_h_mean + Theta_h_amp sin(Theta_h_freq t).

    Attributes:
        rho_s: sea water density [kg/m^3].
        C_D: drag coefficient [-].
        C_L: lift coefficient [-].
        D: riser outer diameter [m].
        U_bar: mean surface current [m/s].
        U_amp: amplitude of the current fluctuation U' [m/s].
        omega_c: angular frequency of the current fluctuation [rad/s] (not in the paper).
        St: Strouhal number [-].
        A_D_ratio: vortex-shedding amplitude as a fraction of the mean drag [-].
        alpha0, beta0: vortex-shedding phases [rad].
        Theta_fg_mean, Theta_fg_amp: transverse vessel disturbance mean and amplitude [N].
        Theta_fg_freq: its angular frequency [rad/s].
        Theta_h_mean, Theta_h_amp: axial vessel disturbance mean and amplitude [N].
        Theta_h_freq: its angular frequency [rad/s].
        distributed: apply Gamma on the riser.
        vessel: apply Theta on the vessel.
    """

    rho_s: float = 1024.0
    C_D: float = 1.0
    C_L: float = 0.8
    D: float = 0.5
    U_bar: float = 2.0
    U_amp: float = 0.2
    omega_c: float = 0.1
    St: float = 0.2
    A_D_ratio: float = 0.2
    alpha0: float = 0.0
    beta0: float = 0.0
    Theta_fg_mean: float = 1.0e5
    Theta_fg_amp: float = 5.0e5
    Theta_fg_freq: float = 3.0
    Theta_h_mean: float = 2.0e5
    Theta_h_amp: float = 2.0e5
    Theta_h_freq: float = 0.5
    distributed: bool = True
    vessel: bool = True

    def __post_init__(self):
        for name in ("rho_s", "D", "St"):
            object.__setattr__(self, name, _positive(name, getattr(self, name)))
        for name in ("C_D", "C_L", "U_bar", "U_amp", "omega_c", "A_D_ratio"):
            object.__setattr__(self, name, _nonneg(name, getattr(self, name)))
        for name in ("alpha0", "beta0", "Theta_fg_mean", "Theta_fg_amp", "Theta_fg_freq",
                     "Theta_h_mean", "Theta_h_amp", "Theta_h_freq"):
            object.__setattr__(self, name, _finite(name, getattr(self, name)))
        for name in ("distributed", "vessel"):
            if not isinstance(getattr(self, name), (bool, np.bool_)):
                raise ValueError(f"{name}={getattr(self, name)!r} must be True or False")

    @classmethod
    def none(cls) -> LoadParams:
        """No loads at all: no current, no vortex shedding, no vessel disturbance."""
        return cls(distributed=False, vessel=False)


@dataclass(frozen=True)
class NumericsParams(Record):
    """Discretisation and integration settings.

    Attributes:
        n_cells: number of finite-difference cells along the riser (>= 4); dz = l / n_cells.
        control_period: zero-order-hold period of the top force [s] (the paper's 0.06 s).
        cfl_safety: fraction (0, 1) of the Verlet stability limit 2/omega_max used per substep.
        divergence_bound: |displacement| [m] beyond which the simulation is declared diverged.
    """

    n_cells: int = 20
    control_period: float = 0.06
    cfl_safety: float = 0.9
    divergence_bound: float = 1.0e3

    def __post_init__(self):
        n = self.n_cells
        if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 4:
            raise ValueError(f"n_cells={n!r} is invalid; allowed: an integer >= 4")
        object.__setattr__(self, "n_cells", int(n))
        object.__setattr__(self, "control_period", _positive("control_period", self.control_period))
        object.__setattr__(self, "cfl_safety", _check_number(
            "cfl_safety", self.cfl_safety, "a number in (0, 1)", lambda x: 0 < x < 1))
        object.__setattr__(self, "divergence_bound", _positive("divergence_bound", self.divergence_bound))


@dataclass(frozen=True)
class FaultSchedule(Record):
    """When a fault is active: a union of time windows and an optional periodic pattern.

    Attributes:
        windows: ((t_on, t_off), ...) [s], non-overlapping, t_on >= 0, t_on < t_off (t_off may be inf).
        period: period of an on/off pattern [s]; 0 disables it.
        on_time: active time at the start of each period [s], 0 < on_time < period.
        start: time the periodic pattern starts [s].

    ``FaultSchedule.always()`` is active from t = 0, ``FaultSchedule.never()`` never,
    ``FaultSchedule.onset(t)`` from t on, ``FaultSchedule.intermittent(period, on_time)``
    switches on and off.
    """

    windows: tuple = ((0.0, math.inf),)
    period: float = 0.0
    on_time: float = 0.0
    start: float = 0.0

    MAX_WINDOWS = 8

    def __post_init__(self):
        try:
            wins = tuple((float(a), float(b)) for a, b in self.windows)
        except (TypeError, ValueError):
            raise ValueError(f"windows={self.windows!r} must be a sequence of (t_on, t_off) pairs") from None
        if len(wins) > self.MAX_WINDOWS:
            raise ValueError(f"windows has {len(wins)} entries; allowed: at most {self.MAX_WINDOWS}")
        wins = tuple(sorted(wins))
        for i, (a, b) in enumerate(wins):
            if math.isnan(a) or math.isnan(b) or a < 0 or not a < b or math.isinf(a):
                raise ValueError(f"windows[{i}]=({a}, {b}) is invalid; allowed: 0 <= t_on < t_off")
            if i and a < wins[i - 1][1]:
                raise ValueError(
                    f"windows {wins[i - 1]} and {(a, b)} overlap; allowed: non-overlapping windows")
        object.__setattr__(self, "windows", wins)
        object.__setattr__(self, "period", _nonneg("period", self.period))
        object.__setattr__(self, "start", _nonneg("start", self.start))
        if self.period > 0:
            object.__setattr__(self, "on_time", _check_number(
                "on_time", self.on_time, f"a number in (0, period={self.period})",
                lambda x: 0 < x < self.period))

    @classmethod
    def always(cls):
        return cls()

    @classmethod
    def never(cls):
        return cls(windows=())

    @classmethod
    def onset(cls, t_on: float):
        return cls(windows=((t_on, math.inf),))

    @classmethod
    def intermittent(cls, period: float, on_time: float, start: float = 0.0):
        return cls(windows=(), period=period, on_time=on_time, start=start)

    def active(self, t: float) -> bool:
        """Python reference of the numba check (used by tests and docs)."""
        if any(a <= t < b for a, b in self.windows):
            return True
        return self.period > 0 and t >= self.start and (t - self.start) % self.period < self.on_time


def _schedules(name, value):
    if isinstance(value, FaultSchedule):
        return (value, value, value)
    value = tuple(value)
    if len(value) != 3 or not all(isinstance(v, FaultSchedule) for v in value):
        raise ValueError(f"{name} must be a FaultSchedule or 3 of them (f, g, h)")
    return value


@dataclass(frozen=True)
class ActuatorParams(Record):
    """Actuator chain per direction (MODEL.md section 4): saturation -> quantizer -> fault -> gain.

    Scalars apply to all three directions (f, g, h); a 3-tuple sets each.

    Attributes:
        u_M: saturation bound [N] (inf: no saturation).
        quantize: apply the hysteresis quantizer.
        rho: quantizer density, 0 < rho < 1 (delta = (1 - rho) / (1 + rho)).
        u_min: quantizer dead zone / first level [N] (> 0).
        u_h: loss-of-effectiveness factor while the fault is active, in [0, 1] (0 = stuck).
        u_f: float (bias) fault while active [N].
        u_h_schedule, u_f_schedule: when each fault is active (FaultSchedule or one per direction).
        omega: unknown control gain (nonzero) per direction; ``None`` draws a random sign at reset.
        omega_flip_time: time [s] at which omega changes sign (inf: never).
    """

    u_M: Any = 2.0e6
    quantize: bool = True
    rho: float = 0.6
    u_min: float = 2.0e3
    u_h: Any = 0.7
    u_f: Any = 100.0
    u_h_schedule: Any = field(default_factory=FaultSchedule.always)
    u_f_schedule: Any = field(default_factory=FaultSchedule.always)
    omega: Any = (1.0, 1.0, 1.0)
    omega_flip_time: Any = math.inf

    def __post_init__(self):
        object.__setattr__(self, "u_M", _triple("u_M", self.u_M, lambda n, v: _check_number(
            n, v, "a number > 0 (inf allowed)", lambda x: x > 0)))
        if not isinstance(self.quantize, (bool, np.bool_)):
            raise ValueError(f"quantize={self.quantize!r} must be True or False")
        object.__setattr__(self, "rho", _check_number("rho", self.rho, "a number in (0, 1)",
                                                      lambda x: 0 < x < 1))
        object.__setattr__(self, "u_min", _positive("u_min", self.u_min))
        object.__setattr__(self, "u_h", _triple("u_h", self.u_h, lambda n, v: _check_number(
            n, v, "a number in [0, 1]", lambda x: 0 <= x <= 1)))
        object.__setattr__(self, "u_f", _triple("u_f", self.u_f, _finite))
        object.__setattr__(self, "u_h_schedule", _schedules("u_h_schedule", self.u_h_schedule))
        object.__setattr__(self, "u_f_schedule", _schedules("u_f_schedule", self.u_f_schedule))
        if self.omega is not None:
            object.__setattr__(self, "omega", _triple("omega", self.omega, lambda n, v: _check_number(
                n, v, "a finite nonzero number", lambda x: math.isfinite(x) and x != 0)))
        object.__setattr__(self, "omega_flip_time", _triple(
            "omega_flip_time", self.omega_flip_time,
            lambda n, v: _check_number(n, v, "a number >= 0 (inf: never)", lambda x: x >= 0)))

    @property
    def delta(self) -> float:
        return (1.0 - self.rho) / (1.0 + self.rho)

    @classmethod
    def ideal(cls, u_M=math.inf):
        """No saturation (unless u_M given), no quantizer, no faults, omega = +1."""
        return cls(u_M=u_M, quantize=False, u_h=1.0, u_f=0.0,
                   u_h_schedule=FaultSchedule.never(), u_f_schedule=FaultSchedule.never())
