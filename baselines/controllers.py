"""Reference controllers behind the SB3-style policy interface.

Every controller has ``predict(obs, state=None, episode_start=None, deterministic=True)
-> (action, state)`` and ``reset()``, so the benchmark treats a baseline and a trained SB3 model
alike. ``obs`` is the env's boundary observation, shape (12,) or (n_envs, 12); the action is in
the env's [-1, 1] units (command / action_scale). A controller sees only what a real one could:
the boundary measurements, its own past commands and its own clock; never the true omega, the
faults or the simulator's internals. The plant knowledge a designer has (l, M, the scales of
the sensors, u_M) comes from :class:`PlantInfo`, built from the env's nominal configuration.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from riser_gym.policy import BatchedPolicy, PlantInfo  # noqa: F401  (PlantInfo: re-exported)

LOG_FLOAT_MAX = math.log(np.finfo(np.float64).max)  # e^k overflows beyond this (about 709.78)


class NussbaumOverflow(FloatingPointError):
    """The Nussbaum gain e^k cos(pi k / 2) left the float64 range (k > 709.78)."""


class Controller(BatchedPolicy):
    """Base of the baselines: a command in newtons per env and direction, converted to actions
    (batching and episode starts: :class:`~riser_gym.policy.BatchedPolicy`)."""

    def __init__(self, plant: PlantInfo | None = None):
        self.plant = plant or PlantInfo()
        self.n = 0
        self.reset()

    def _begin(self, n: int):
        self.n = n

    def _reset_envs(self, mask: np.ndarray):  # override for stateful controllers
        pass

    def command(self, obs) -> np.ndarray:  # (n, 3) newtons
        raise NotImplementedError

    def _act(self, batch, start, deterministic):
        if start.any():
            self._reset_envs(start)
        u = self.command(batch)
        self.last_command = u  # newtons, before the env's clipping to [-1, 1]
        return (u / np.asarray(self.plant.action_scale)).astype(np.float32)


class ZeroControl(Controller):
    """No control: the action is always 0."""

    def command(self, obs):
        return np.zeros((obs.shape[0], 3))


@dataclass(frozen=True)
class PDGains:
    """Gains of :class:`BoundaryPD`: u = -k_s (x-dot_l + beta l x'_l) - k_p x_l per direction."""

    k_s: tuple = (1.0e7, 1.0e7, 1.0e7)  # [N s/m]
    k_p: tuple = (1.0e6, 1.0e6, 1.0e6)  # [N/m]
    beta: float = 4.9e-4  # [1/(m s)]


class BoundaryPD(Controller):
    """The paper's unnamed "comparison control": a classic boundary damper plus position feedback.

    u_d = -k_s s - k_p x_l with s = x-dot_l + beta l x'_l. It assumes omega = +1 and ignores the
    saturation: its commands exceed u_M (the env clips them).
    """

    def __init__(self, plant: PlantInfo | None = None, gains: PDGains | None = None):
        self.gains = gains or PDGains()
        super().__init__(plant)

    def command(self, obs):
        x, xp, v = self.plant.measurements(obs)
        g = self.gains
        s = v + g.beta * self.plant.l * xp
        return -np.asarray(g.k_s) * s - np.asarray(g.k_p) * x


@dataclass(frozen=True)
class FTCGains:
    """Parameters of :class:`AdaptiveFTC` (paper Table I names), per direction (f, g, h).

    Attributes:
        beta: weight of the slope in s = x-dot_l + beta l x'_l [1/(m s)] (shared).
        k1, k2: feedback gains of Pi [N s/m].
        kappa: adaptation rate of D-hat. gamma: adaptation rate of the Nussbaum argument k.
        sigma0, sigma_rate: sigma(t) = sigma0 exp(-sigma_rate t) (leakage and robust-term width).
        k_cap: safeguard: N(k) = e^min(k, k_cap) cos(pi k / 2), so the gain stays finite while the
            sign search (the cosine) goes on; inf: the literal law (e^k overflows past k = 709.78).
        use_tanh: command u_M tanh(u_d / u_M) (the paper's saturation design) instead of u_d.
        k0: initial Nussbaum argument k(0), scalar or per direction (the paper leaves it open;
            N(k0) is the initial gain).
        u_M: the design's bound of the tanh, per direction [N]; None: the plant's u_M (the
            paper's design). A bound below the plant's keeps the commands inside what the
            riser bears (the axial one below its bottom tension).
    """

    beta: float = 4.9e-4
    k1: tuple = (2.0, 4.0, 3.0)
    k2: tuple = (5.0e7, 1.0e7, 6.0e7)
    kappa: tuple = (1.0, 1.0, 1.0)
    gamma: tuple = (1.0e-3, 1.0e-3, 1.0e-3)
    sigma0: float = 1.0
    sigma_rate: float = 0.01
    k_cap: float = math.inf
    use_tanh: bool = True
    k0: float | tuple = 0.0
    u_M: tuple | None = None
    notes: str = field(default="", compare=False)


#: The paper's literal Table I (k overflows within seconds, see the tests) and the tuned set
#: (found by ``python -m baselines.tune``; procedure and evidence in the README).
FTC_PARAMS = {
    "table1": FTCGains(notes="paper Table I, literal"),
    "tuned": FTCGains(
        beta=4.9e-4,
        k1=(2.0e7, 2.0e7, 2.0e7),
        k2=(1.0e6, 1.0e6, 1.0e5),
        kappa=(1.0, 1.0, 1.0),
        gamma=(2.0e-6, 2.0e-6, 2.0e-6),
        k_cap=12.0,
        k0=(-1.5, -1.5, 2.0),
        notes="python -m baselines.tune (randomised paper scenario, seeds 100-105, "
        "omega = +-1): f, g from the best score, h from the best score_h",
    ),
    # the deepwater task's realistic riser (issue 34): the paper-plant set compresses it within 2 s
    "realistic": FTCGains(
        beta=4.9e-4,
        k1=(2.0e6, 2.0e6, 2.0e6),
        k2=(1.0e5, 1.0e5, 1.0e5),
        kappa=(1.0, 1.0, 1.0),
        gamma=(2.0e-6, 2.0e-6, 2.0e-6),
        k_cap=12.0,
        k0=-1.5,
        u_M=(8.0e5, 8.0e5, 3.0e4),
        notes="python -m baselines.tune --plant realistic (randomised realistic riser under the "
        "operating and the stress current, seeds 10000-10003, omega = +-1, 200 s): the best score",
    ),
}


def nussbaum(k, k_cap=math.inf):
    """N(k) = e^k cos(pi k / 2), with the magnitude factor capped at e^k_cap."""
    return np.exp(np.minimum(k, k_cap)) * np.cos(0.5 * np.pi * k)


class AdaptiveFTC(Controller):
    """The paper's adaptive quantized fault-tolerant boundary controller (eqs. 27-38).

    Per direction, with top measurements (x_l, x'_l, x-dot_l) and x-dot'_l by backward
    difference of the measured slope (paper Remark 3)::

        s   = x-dot_l + beta l x'_l
        Pi  = M beta l x-dot'_l + k1 s + 2 k2 (x-dot_l - beta l x'_l) + s D^2 / sqrt(s^2 D^2 + sigma^2)
        u_d = -N(k) Pi,   N(k) = e^k cos(pi k / 2)
        dk/dt = gamma s Pi,   dD/dt = kappa s - kappa sigma(t) D,   sigma(t) = sigma0 e^(-sigma_rate t)

    Discrete time (period dt, signals held over the period): k by forward Euler; the safeguard
    caps the magnitude factor, N(k) = e^min(k, k_cap) cos(pi k / 2) (the search of N(k)
    multiplies the gain by about e^2 per half-turn; clamping k itself could freeze it at a zero
    or at the wrong sign of the cosine);
    D by the exact solution of its linear ODE, stable for any kappa, sigma > 0 (explicit Euler
    diverges for kappa sigma dt > 2). The command is u_M tanh(u_d / u_M) (the paper's
    hyperbolic-tangent design) unless ``use_tanh=False``. Raises :class:`NussbaumOverflow` when
    k passes 709.78 (e^k overflows), which is what the literal Table I does.
    """

    def __init__(self, plant: PlantInfo | None = None, params: str | FTCGains = "tuned"):
        if isinstance(params, str):
            if params not in FTC_PARAMS:
                raise ValueError(f"params={params!r} is unknown; allowed: {sorted(FTC_PARAMS)}")
            params = FTC_PARAMS[params]
        self.gains = params
        super().__init__(plant)

    def _begin(self, n: int):
        super()._begin(n)
        self.k = np.full((n, 3), self.gains.k0)
        self.D = np.zeros((n, 3))
        self.t = np.zeros((n, 1))
        self.prev_slope = np.full((n, 3), np.nan)
        self.k_history_max = np.zeros((n, 3))

    def _reset_envs(self, mask):
        for a in (self.D, self.t, self.k_history_max):
            a[mask] = 0.0
        self.k[mask] = np.broadcast_to(np.asarray(self.gains.k0, dtype=float), (3,))
        self.prev_slope[mask] = np.nan

    def command(self, obs):
        g, p = self.gains, self.plant
        dt = p.control_period
        x, xp, v = p.measurements(obs)
        xpdot = np.where(np.isnan(self.prev_slope), 0.0, (xp - np.nan_to_num(self.prev_slope)) / dt)
        self.prev_slope = xp.copy()
        bl = g.beta * p.l
        s = v + bl * xp
        sigma = g.sigma0 * np.exp(-g.sigma_rate * self.t)
        D2 = self.D * self.D
        robust = s * D2 / np.sqrt(s * s * D2 + sigma * sigma)
        Pi = p.M * bl * xpdot + np.asarray(g.k1) * s + 2.0 * np.asarray(g.k2) * (v - bl * xp) + robust
        if np.any(np.minimum(self.k, g.k_cap) > LOG_FLOAT_MAX):
            raise NussbaumOverflow(
                f"Nussbaum argument k = {self.k.max():.1f} > {LOG_FLOAT_MAX:.2f} "
                f"at t = {self.t.max():.2f} s: e^k overflows float64"
            )
        u_d = -nussbaum(self.k, g.k_cap) * Pi
        uM = np.asarray(p.u_M if g.u_M is None else g.u_M)
        u = uM * np.tanh(u_d / uM) if g.use_tanh else u_d
        # adaptation over the period
        self.k = self.k + dt * np.asarray(g.gamma) * s * Pi
        self.k_history_max = np.maximum(self.k_history_max, np.abs(self.k))
        a = np.asarray(g.kappa) * sigma * dt
        decay = np.exp(-a)
        self.D = self.D * decay + (s / sigma) * (1.0 - decay)
        self.t = self.t + dt
        return u


CONTROLLERS = {"zero": ZeroControl, "pd": BoundaryPD, "ftc": AdaptiveFTC}
#: AdaptiveFTC with other gains, by baseline name: ``ftc-table1`` the paper's Table 1,
#: ``ftc-realistic`` re-tuned for the deepwater task's realistic riser (``ftc`` stays the design on
#: the paper's plant, ``FTC_PARAMS["tuned"]``)
FTC_VARIANTS = {"ftc-table1": "table1", "ftc-realistic": "realistic"}
#: every name :func:`make_controller` builds
BASELINE_NAMES = (*CONTROLLERS, *FTC_VARIANTS)


def make_controller(name: str, env=None, **kwargs) -> Controller:
    """Build a named baseline (``zero``, ``pd``, ``ftc``, ``ftc-table1``, ``ftc-realistic``) for ``env``."""
    plant = PlantInfo.from_env(env) if env is not None else PlantInfo()
    if name in FTC_VARIANTS:
        return AdaptiveFTC(plant, FTC_VARIANTS[name])
    if name not in CONTROLLERS:
        raise ValueError(f"controller={name!r} is unknown; allowed: {sorted(BASELINE_NAMES)}")
    return CONTROLLERS[name](plant, **kwargs)
