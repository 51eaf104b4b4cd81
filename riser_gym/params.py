"""Validated parameter records of the riser-vessel model (SI units).

Every record is a frozen dataclass checked on creation. Build one with keyword
arguments (``RiserParams(T=8.11e7)``) or with :meth:`Record.make`, which turns
an unknown field name into a ``ValueError`` listing the allowed ones. Names
follow the paper's symbols (see ``shared/design/MODEL.md``).
"""

from __future__ import annotations

import dataclasses
import math
import numbers
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from riser_gym.errors import InvalidArgument

__all__ = [
    "Record",
    "RiserParams",
    "LoadParams",
    "NumericsParams",
    "FaultSchedule",
    "ActuatorParams",
    "TaskSettings",
    "record_fields",
    "numeric_fields",
]


def _interval(lo, hi, lo_open, hi_open) -> str:
    return f"{'(' if lo_open else '['}{lo:g}, {hi:g}{')' if hi_open else ']'}"


def real_number(name: str, value: Any) -> float:
    """``value`` as a float if it is a real number (int, float, numpy real; not bool, str or
    complex) that fits a float; InvalidArgument otherwise."""
    if isinstance(value, np.ndarray) and value.ndim == 0:
        value = value[()]
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, numbers.Real):
        raise InvalidArgument(f"{name}={value!r} is not a real number (got {type(value).__name__})")
    try:
        return float(value)
    except OverflowError:
        raise InvalidArgument(f"{name}={value!r} is too large for a float") from None


def check_number(name: str, value: Any, allowed: str, ok) -> float:
    x = real_number(name, value) if not isinstance(value, float) else value
    if math.isnan(x) or not ok(x):
        raise InvalidArgument(f"{name}={value!r} is invalid; allowed: {allowed}")
    return x


def bounded(name: str, value: Any, lo: float, hi: float, lo_open=False, hi_open=False, unit="") -> float:
    """A real number in the interval [lo, hi] (ends open as asked); InvalidArgument otherwise."""
    allowed = f"a real number in {_interval(lo, hi, lo_open, hi_open)}{' ' + unit if unit else ''}"
    return check_number(
        name, value, allowed, lambda x: (lo < x if lo_open else lo <= x) and (x < hi if hi_open else x <= hi)
    )


def integer(name: str, value: Any, lo: int, hi: int) -> int:
    """An int (Python or numpy, not bool) in [lo, hi]; InvalidArgument otherwise."""
    if (
        isinstance(value, (bool, np.bool_))
        or not isinstance(value, (int, np.integer))
        or not lo <= value <= hi
    ):
        raise InvalidArgument(f"{name}={value!r} is invalid; allowed: an integer in [{lo}, {hi}]")
    return int(value)


def flag(name: str, value: Any) -> bool:
    """True or False (Python or numpy bool); InvalidArgument otherwise."""
    if not isinstance(value, (bool, np.bool_)):
        raise InvalidArgument(f"{name}={value!r} is invalid; allowed: True or False")
    return bool(value)


def choice(name: str, value: Any, allowed) -> str:
    """One of the strings ``allowed``; InvalidArgument otherwise (arrays and other types included)."""
    if not isinstance(value, str) or value not in allowed:
        import difflib

        near = difflib.get_close_matches(value, list(allowed), n=1) if isinstance(value, str) else []
        hint = f" (did you mean {near[0]!r}?)" if near else ""
        raise InvalidArgument(f"{name}={value!r} is unknown{hint}; allowed: {list(allowed)}")
    return value


def triple(name: str, value: Any, check) -> tuple:
    """Broadcast a scalar or a 3-sequence (directions f, g, h) and check each entry."""
    if isinstance(value, str) or not (np.ndim(value) == 0 or np.ndim(value) == 1):
        raise InvalidArgument(f"{name}={value!r} is invalid; allowed: a real number or 3 of them (f, g, h)")
    if np.ndim(value) == 0:
        value = (value, value, value)
    value = tuple(value)
    if len(value) != 3:
        raise InvalidArgument(
            f"{name}={value!r} has {len(value)} entries; allowed: a real number or 3 of them (f, g, h)"
        )
    return tuple(check(f"{name}[{i}]", v) for i, v in enumerate(value))


def _set(obj, name, value):
    object.__setattr__(obj, name, value)


def _bounds(obj, table: dict) -> None:
    """Check and convert the fields named in ``table``: name -> (lo, hi[, lo_open, hi_open])."""
    for name, spec in table.items():
        _set(obj, name, bounded(name, getattr(obj, name), *spec))


class Record:
    """Mixin for frozen parameter records: ``make`` and ``replace`` with name checks."""

    @classmethod
    def make(cls, **kwargs):
        names = {f.name for f in dataclasses.fields(cls)}
        unknown = sorted(set(kwargs) - names)
        if unknown:
            raise ValueError(f"unknown {cls.__name__} field(s) {unknown}; allowed: {sorted(names)}")
        return cls(**kwargs)

    def replace(self, **kwargs):
        base = {f.name: getattr(self, f.name) for f in dataclasses.fields(self)}
        base.update(kwargs)
        return type(self).make(**base)


def record_fields(cls) -> list[str]:
    return [f.name for f in dataclasses.fields(cls)]


def numeric_fields(cls) -> list[str]:
    """The real-valued fields of a record (not its flags and model choices)."""
    return [f.name for f in dataclasses.fields(cls) if type(f.default) is float]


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
        w_s: submerged weight per length [N/m]; the effective tension is
            T(z) = T - w_s (l - z) (T is the top tension), so T - w_s l must stay > 0.
        strain: stretch energy of a cell. ``"paper"``: T/2 (f'^2 + g'^2) + EA/2 e^2 with
            e = h' + (f'^2 + g'^2)/2 (the paper's model). ``"exact"``: T (lambda - 1 - h') +
            EA/2 (lambda - 1)^2 with the stretch lambda = sqrt((1 + h')^2 + f'^2 + g'^2) (a
            chord force T + EA (lambda - 1), the tension a dead load at the top).
        dp_period: natural period [s] of the vessel's dynamic-positioning (station-keeping) loop;
            0 (default, the paper's plant) switches it off. The loop is a PD on the vessel's
            transverse offset (f_l, g_l) towards the well (0), with gains from the vessel mass M:
            K_p = M (2 pi / dp_period)^2, K_d = 2 dp_damping M (2 pi / dp_period); the thrusters
            follow the PD command through a first-order lag ``dp_lag`` and are limited to
            +-``dp_force_max`` per direction. It acts in f and g on top of the controller's force.
        dp_damping: damping ratio of the DP loop [-].
        dp_lag: time constant of the thrusters' first-order lag [s]; 0: none.
        dp_force_max: thruster force limit per direction (f, g) [N].
        E: Young's modulus of the pipe [Pa], used only for the stresses of the engineering limits
            (steel area EA / E, bending stress E kappa D / 2).
    """

    l: float = 1000.0
    m: float = 108.0
    M: float = 9.6e6
    T: float = 2.75e8
    EI: float = 1.22e5
    EA: float = 3.92e7
    c: float = 1.0
    w_s: float = 0.0
    strain: str = "paper"
    dp_period: float = 0.0
    dp_damping: float = 0.7
    dp_lag: float = 0.0
    dp_force_max: float = 1.0e6
    E: float = 2.07e11

    #: model choices: field -> allowed values (packed as their index)
    CHOICES = {"strain": ("paper", "exact")}

    def __post_init__(self):
        _bounds(self, self.LIMITS)
        _set(self, "strain", choice("strain", self.strain, self.CHOICES["strain"]))
        if 0.0 < self.dp_period < 1.0:
            raise InvalidArgument(
                f"dp_period={self.dp_period!r} is invalid; allowed: 0 (no station keeping) or a "
                "period in [1, 1e5] s"
            )
        if not self.T - self.w_s * self.l > 0:
            raise InvalidArgument(
                f"w_s={self.w_s!r} is invalid with T={self.T:g}, l={self.l:g}; allowed: a submerged "
                f"weight below T / l = {self.T / self.l:g} N/m (the bottom tension T - w_s l must be > 0)"
            )

    #: accepted ranges (lo, hi[, lo_open, hi_open]): physical riser-vessel systems the kernel can
    #: integrate; combinations too stiff for the substep cap are refused at reset
    LIMITS = {
        "l": (1.0, 1e5),
        "m": (1e-2, 1e6),
        "M": (1e-3, 1e12),
        "T": (1e-3, 1e12),
        "EI": (1e-3, 1e13),
        "EA": (1e-3, 1e13),
        "c": (0.0, 1e8),
        "w_s": (0.0, 1e7),
        "dp_period": (0.0, 1e5),
        "dp_damping": (0.0, 10.0),
        "dp_lag": (0.0, 1e4),
        "dp_force_max": (0.0, 1e12, True, False),
        "E": (1e3, 1e13),
    }

    def dp_gains(self) -> tuple[float, float]:
        """(K_p [N/m], K_d [N s/m]) of the station-keeping loop (0, 0 when it is off)."""
        if self.dp_period == 0.0:
            return 0.0, 0.0
        w = 2.0 * math.pi / self.dp_period
        return self.M * w * w, 2.0 * self.dp_damping * self.M * w

    def tension(self, z):
        """Effective tension T(z) = T - w_s (l - z) [N] at height z [m] above the clamp."""
        return self.T - self.w_s * (self.l - np.asarray(z, dtype=float))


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
        hydro: ``"paper"``: the loads above. ``"morison"``: the steady drag is replaced by
            Morison drag 1/2 rho_s C_D D |u_n| u_n on the velocity u_n of the current (U in f and
            in g, 0 when ``distributed`` is off) relative to the riser, normal to its axis, and the
            transverse mass per length gains the added mass C_a rho_s pi D^2 / 4; the
            vortex-shedding terms (A_D, C_L) stay as above.
        C_a: added-mass coefficient [-] (used by ``hydro="morison"``).
        current: the current's profile. ``"paper"``: U(z, t) = U0(t) z / l at the undisplaced
            height, equally in f and in g (the paper's). ``"uniform"`` and ``"surface"``: a depth
            table (:data:`riser_gym.physics.loads.CURRENT_PROFILES`; "surface" is surface-intensified)
            times U0(t) = U_bar + U_amp sin(omega_c t), in the horizontal direction
            ``current_heading``, evaluated at the displaced height z + h of each node.
        current_heading: direction of the current [deg] from the f axis towards g (not used by
            ``current="paper"``, whose flow is at 45 deg with U in each axis).
        shedding: vortex shedding. ``"paper"``: the phases 2 pi f_q(t) t of the paper's formula
            (the lift along the riser axis, h). ``"consistent"``: the phase of each section is
            phi = int 2 pi f_q dt = 2 pi St s(z) I(t) / D with I(t) = int U0 dt (s(z): the
            profile's factor at the section's undisplaced height), so that the shedding frequency is
            always St U / D; the lift C_L acts cross-flow (horizontal, normal to the current) at
            phi and the oscillating drag A_D in-line at 2 phi.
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
    hydro: str = "paper"
    C_a: float = 1.0
    current: str = "paper"
    current_heading: float = 0.0
    shedding: str = "paper"

    #: model choices: field -> allowed values (packed as their index)
    CHOICES = {
        "hydro": ("paper", "morison"),
        "current": ("paper", "uniform", "surface"),
        "shedding": ("paper", "consistent"),
    }

    def __post_init__(self):
        _bounds(self, self.LIMITS)
        for name in ("distributed", "vessel"):
            _set(self, name, flag(name, getattr(self, name)))
        for name in self.CHOICES:
            _set(self, name, choice(name, getattr(self, name), self.CHOICES[name]))

    #: accepted ranges (lo, hi[, lo_open, hi_open]) [SI units]
    LIMITS = {
        "rho_s": (1e-3, 1e5),
        "C_D": (0.0, 100.0),
        "C_L": (0.0, 100.0),
        "D": (1e-3, 100.0),
        "U_bar": (0.0, 100.0),
        "U_amp": (0.0, 100.0),
        "omega_c": (0.0, 1e4),
        "St": (1e-3, 10.0),
        "A_D_ratio": (0.0, 100.0),
        "alpha0": (-1e6, 1e6),
        "beta0": (-1e6, 1e6),
        "Theta_fg_mean": (-1e12, 1e12),
        "Theta_fg_amp": (-1e12, 1e12),
        "Theta_fg_freq": (-1e4, 1e4),
        "Theta_h_mean": (-1e12, 1e12),
        "Theta_h_amp": (-1e12, 1e12),
        "Theta_h_freq": (-1e4, 1e4),
        "C_a": (0.0, 10.0),
        "current_heading": (-360.0, 360.0),
    }

    def load_directions(self) -> tuple[float, float, float, float, float]:
        """(k_ff, k_gf, k_fh, k_gh, k_hh): the nodal loads in f, g, h from the two load rows
        (row 0: drag, in-line; row 1: lift): f = k_ff row0 + k_fh row1, g = k_gf row0 + k_gh row1,
        h = k_hh row1. The paper's: (1, 1, 0, 0, 1)."""
        if self.current == "paper":
            cf, sf = 1.0, 1.0  # U in each axis
            nf, ng = -math.sqrt(0.5), math.sqrt(0.5)  # cross-flow of the 45-degree flow
        else:
            th = math.radians(self.current_heading)
            cf, sf = math.cos(th), math.sin(th)
            nf, ng = -sf, cf
        if self.shedding == "paper":
            return cf, sf, 0.0, 0.0, 1.0
        return cf, sf, nf, ng, 0.0

    @property
    def added_mass(self) -> float:
        """Transverse added mass per length [kg/m]: C_a rho_s pi D^2 / 4 with Morison loads, else 0."""
        return self.C_a * self.rho_s * math.pi * self.D**2 / 4.0 if self.hydro == "morison" else 0.0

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
        max_substeps: most Verlet substeps in one control period; a state whose stability bound
            needs more is declared diverged (so every step's cost is bounded).
    """

    n_cells: int = 20
    control_period: float = 0.06
    cfl_safety: float = 0.9
    divergence_bound: float = 1.0e3
    max_substeps: int = 2000

    def __post_init__(self):
        _set(self, "n_cells", integer("n_cells", self.n_cells, 4, self.MAX_CELLS))
        _set(self, "max_substeps", integer("max_substeps", self.max_substeps, 1, 100_000))
        _bounds(self, self.LIMITS)

    MAX_CELLS = 1000
    LIMITS = {
        "control_period": (1e-4, 10.0),
        "cfl_safety": (0.0, 1.0, True, True),
        "divergence_bound": (1e-3, 1e6),
    }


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
            wins = tuple(
                (real_number("windows t_on", a), real_number("windows t_off", b)) for a, b in self.windows
            )
        except (TypeError, ValueError):
            raise InvalidArgument(
                f"windows={self.windows!r} is invalid; allowed: a sequence of "
                "(t_on, t_off) pairs of real numbers"
            ) from None
        if len(wins) > self.MAX_WINDOWS:
            raise ValueError(f"windows has {len(wins)} entries; allowed: at most {self.MAX_WINDOWS}")
        wins = tuple(sorted(wins))
        for i, (a, b) in enumerate(wins):
            if not (0 <= a <= 1e9) or not a < b or math.isnan(b):
                raise ValueError(f"windows[{i}]=({a}, {b}) is invalid; allowed: 0 <= t_on < t_off")
            if i and a < wins[i - 1][1]:
                raise ValueError(
                    f"windows {wins[i - 1]} and {(a, b)} overlap; allowed: non-overlapping windows"
                )
        object.__setattr__(self, "windows", wins)
        _set(self, "period", bounded("period", self.period, 0.0, 1e9))
        _set(self, "start", bounded("start", self.start, 0.0, 1e9))
        _set(self, "on_time", bounded("on_time", self.on_time, 0.0, 1e9))
        if self.period > 0:
            _set(self, "on_time", bounded("on_time", self.on_time, 0.0, self.period, True, True))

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
    if isinstance(value, str) or not isinstance(value, (tuple, list)):
        raise InvalidArgument(f"{name}={value!r} is invalid; allowed: a FaultSchedule or 3 of them (f, g, h)")
    value = tuple(value)
    if len(value) != 3 or not all(isinstance(v, FaultSchedule) for v in value):
        raise InvalidArgument(f"{name}={value!r} is invalid; allowed: a FaultSchedule or 3 of them (f, g, h)")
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
        omega_negative_prob: where omega is drawn, the probability in [0, 1] that a direction's
            sign is -1 (each direction drawn apart).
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
    omega_negative_prob: float = 0.5

    def __post_init__(self):
        _set(
            self,
            "u_M",
            triple(
                "u_M",
                self.u_M,
                lambda n, v: check_number(
                    n,
                    v,
                    "a real number in (0, 1e12] or inf (no saturation)",
                    lambda x: 0 < x <= 1e12 or x == math.inf,
                ),
            ),
        )
        _set(self, "quantize", flag("quantize", self.quantize))
        _set(self, "rho", bounded("rho", self.rho, 1e-3, 0.999))
        _set(self, "u_min", bounded("u_min", self.u_min, 1e-3, 1e12, unit="N"))
        _set(self, "u_h", triple("u_h", self.u_h, lambda n, v: bounded(n, v, 0.0, 1.0)))
        _set(self, "u_f", triple("u_f", self.u_f, lambda n, v: bounded(n, v, -1e12, 1e12, unit="N")))
        _set(self, "u_h_schedule", _schedules("u_h_schedule", self.u_h_schedule))
        _set(self, "u_f_schedule", _schedules("u_f_schedule", self.u_f_schedule))
        if self.omega is not None:
            _set(
                self,
                "omega",
                triple(
                    "omega",
                    self.omega,
                    lambda n, v: check_number(
                        n,
                        v,
                        "a nonzero real number with 1e-6 <= |omega| <= 1e6",
                        lambda x: 1e-6 <= abs(x) <= 1e6,
                    ),
                ),
            )
        _set(self, "omega_negative_prob", bounded("omega_negative_prob", self.omega_negative_prob, 0.0, 1.0))
        if self.omega is not None and self.omega_negative_prob != 0.5:
            raise InvalidArgument(
                f"omega_negative_prob={self.omega_negative_prob!r} with omega={self.omega!r}; allowed: "
                "omega_negative_prob only where omega is drawn at reset (omega=None, e.g. scenario "
                "'paper')"
            )
        _set(
            self,
            "omega_flip_time",
            triple(
                "omega_flip_time",
                self.omega_flip_time,
                lambda n, v: check_number(
                    n, v, "a real number in [0, 1e9] or inf (never)", lambda x: 0 <= x <= 1e9 or x == math.inf
                ),
            ),
        )

    @property
    def delta(self) -> float:
        return (1.0 - self.rho) / (1.0 + self.rho)

    @classmethod
    def ideal(cls, u_M=math.inf):
        """No saturation (unless u_M given), no quantizer, no faults, omega = +1."""
        return cls(
            u_M=u_M,
            quantize=False,
            u_h=1.0,
            u_f=0.0,
            u_h_schedule=FaultSchedule.never(),
            u_f_schedule=FaultSchedule.never(),
        )


@dataclass(frozen=True)
class TaskSettings(Record):
    """Observation scales and reward weights (dimensionless design choices of the env).

    Attributes:
        x_scale: displacement scale [m].
        v_scale: velocity scale [m/s].
        w_riser, w_top, w_effort: reward weights.
        max_displacement: safety bound on |displacement| [m]; beyond it the episode terminates.
        obs_bound: observations are clipped to [-obs_bound, obs_bound].
        full: append the whole scaled state to the 12 boundary values.
        include_action: append the last (clipped) action, 3 values, to the observation (a
            controller's own past command; lets a memoryless policy with frame stacking infer
            the sign of the control gain).
        limits: the engineering task (docs/MODEL.md, "Engineering limits"): the episode ends when a
            limit below is exceeded (not at ``max_displacement``), and the reward penalises the
            flex-joint angles: -(w_angle_mean (mean angle / angle_mean_ref)^2 + w_angle_peak
            (larger angle / angle_peak_ref)^2 + w_effort E), the mean over the top and bottom joints.
        observe_limits: append the measured limit quantities to the observation, each over its
            limit (:data:`riser_gym.observation.LIMIT_QUANTITIES`); needs ``limits``.
        max_angle_top, max_angle_bottom: flex-joint angle limits, top and bottom [deg].
        max_stress_ratio: von Mises stress limit as a fraction of ``yield_stress`` [-].
        yield_stress: yield stress of the pipe [Pa].
        max_stroke: tensioner stroke limit: |h_l| [m].
        max_offset_pct: vessel offset limit in % of the water depth l [%].
        angle_mean_ref, angle_peak_ref: the reward's angle scales [deg].
        w_angle_mean, w_angle_peak: the reward's angle weights.
    """

    x_scale: float = 5.0
    v_scale: float = 1.0
    w_riser: float = 1.0
    w_top: float = 1.0
    w_effort: float = 0.01
    max_displacement: float = 50.0
    obs_bound: float = 100.0
    full: bool = False
    include_action: bool = False
    limits: bool = False
    observe_limits: bool = False
    max_angle_top: float = 9.0
    max_angle_bottom: float = 9.0
    max_stress_ratio: float = 0.8
    yield_stress: float = 5.52e8
    max_stroke: float = 7.5
    max_offset_pct: float = 5.0
    angle_mean_ref: float = 2.0
    angle_peak_ref: float = 4.0
    w_angle_mean: float = 1.0
    w_angle_peak: float = 1.0

    def __post_init__(self):
        _bounds(self, self.LIMITS)
        for name in ("full", "include_action", "limits", "observe_limits"):
            _set(self, name, flag(name, getattr(self, name)))
        if self.observe_limits and not self.limits:
            raise InvalidArgument(
                "observe_limits=True needs the engineering task (limits=True, as in the scenarios "
                "'<name>~realistic~operating' and '~stress'); got limits=False"
            )

    #: accepted ranges (lo, hi): with them every reward and termination cost is finite
    LIMITS = {
        "x_scale": (1e-3, 1e3),
        "v_scale": (1e-3, 1e3),
        "w_riser": (0.0, 1e6),
        "w_top": (0.0, 1e6),
        "w_effort": (0.0, 1e6),
        "max_displacement": (1e-3, 1e6),
        "obs_bound": (1e-3, 1e6),
        "max_angle_top": (0.0, 90.0, True, False),
        "max_angle_bottom": (0.0, 90.0, True, False),
        "max_stress_ratio": (0.0, 10.0, True, False),
        "yield_stress": (1e3, 1e12),
        "max_stroke": (0.0, 1e4, True, False),
        "max_offset_pct": (0.0, 100.0, True, False),
        "angle_mean_ref": (1e-3, 90.0),
        "angle_peak_ref": (1e-3, 90.0),
        "w_angle_mean": (0.0, 1e6),
        "w_angle_peak": (0.0, 1e6),
    }
