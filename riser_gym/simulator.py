"""A batch of riser-vessel simulations on the numba kernel (used by the single and the vector env).

Every env of the batch has its own parameter rows (physics, loads, actuators, task) so that
domain randomisation is per env; all share ``n_cells``. One :meth:`Simulator.step` is one
call into :func:`riser_gym.physics.kernel.step_batch`.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numba
import numpy as np

from riser_gym import actuators as A
from riser_gym import layout as Y
from riser_gym.params import (
    ActuatorParams,
    LoadParams,
    NumericsParams,
    Record,
    RiserParams,
    _bounds,
    _set,
    flag,
)
from riser_gym.physics import kernel as K


class SimulationDiverged(RuntimeError):
    """Raised by :meth:`Simulator.run` when a state becomes non-finite or leaves the bound."""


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

    def __post_init__(self):
        _bounds(self, self.LIMITS)
        for name in ("full", "include_action"):
            _set(self, name, flag(name, getattr(self, name)))

    #: accepted ranges (lo, hi): with them every reward and termination cost is finite
    LIMITS = {"x_scale": (1e-3, 1e3), "v_scale": (1e-3, 1e3), "w_riser": (0.0, 1e6), "w_top": (0.0, 1e6),
              "w_effort": (0.0, 1e6), "max_displacement": (1e-3, 1e6), "obs_bound": (1e-3, 1e6)}

    def row(self):
        return np.array([self.x_scale, self.v_scale, self.w_riser, self.w_top, self.w_effort,
                         self.max_displacement, self.obs_bound, float(self.full),
                         float(self.include_action)])


def pack_params(row, riser: RiserParams, loads: LoadParams, numerics: NumericsParams,
                task: TaskSettings, actuators: ActuatorParams, omega, action_scale) -> None:
    """Write one env's parameters into its P row (layout in :mod:`riser_gym.layout`)."""
    row[[Y.P_L, Y.P_M_LIN, Y.P_M_VES, Y.P_T, Y.P_EI, Y.P_EA, Y.P_C]] = (
        riser.l, riser.m, riser.M, riser.T, riser.EI, riser.EA, riser.c)
    row[Y.P_DZ] = riser.l / numerics.n_cells
    row[Y.P_DT_CTRL] = numerics.control_period
    row[Y.P_CFL] = numerics.cfl_safety
    row[Y.P_DIV] = numerics.divergence_bound
    row[Y.P_MAXSUB] = numerics.max_substeps
    p = loads
    row[Y.L_RHO:Y.L_VES + 1] = (p.rho_s, p.C_D, p.C_L, p.D, p.U_bar, p.U_amp, p.omega_c, p.St,
                                p.A_D_ratio, p.alpha0, p.beta0, p.Theta_fg_mean, p.Theta_fg_amp,
                                p.Theta_fg_freq, p.Theta_h_mean, p.Theta_h_amp, p.Theta_h_freq,
                                float(p.distributed), float(p.vessel))
    row[Y.L_CALPHA:Y.L_SBETA + 1] = (math.cos(p.alpha0), math.sin(p.alpha0), math.cos(p.beta0), math.sin(p.beta0))
    row[Y.K_XS:Y.K_OBSACT + 1] = task.row()
    A.pack_actuators(actuators, omega, action_scale, row)


def prefer_fork_safe_threads() -> None:
    """Before numba's first parallel launch, put the fork-safe ``workqueue`` layer ahead of GNU
    OpenMP (which kills a child forked after it ran) unless the user chose a threading layer
    (``NUMBA_THREADING_LAYER`` or ``NUMBA_THREADING_LAYER_PRIORITY``). TBB, when installed, stays
    first: it is fork-safe and thread-safe. Once a layer is running it stays for the process."""
    import os

    from numba.np.ufunc import parallel as npp

    if os.environ.get("NUMBA_THREADING_LAYER") or os.environ.get("NUMBA_THREADING_LAYER_PRIORITY"):
        return
    if getattr(npp, "_is_initialized", False) or numba.config.THREADING_LAYER != "default":
        return
    numba.config.THREADING_LAYER_PRIORITY = ["tbb", "workqueue", "omp"]


class Simulator:
    """``n_envs`` riser-vessel systems advanced together, one control period per :meth:`step`.

    Packed arrays (one row per env, see :mod:`riser_gym.layout`): ``P`` parameters, ``S`` state
    and read-outs, ``obs`` (float32) observations. Views into them (b: env, d: f/g/h, j: node):

        x, v: (n_envs, 3, n_cells + 1) displacement [m], velocity [m/s]
        t: (n_envs,) time [s]; energy: (n_envs,) total mechanical energy [J]
        rew: (n_envs, 4) reward, riser, top, effort; status: OK / DIVERGED / UNSAFE
        events, saturated: (n_envs, 3) quantizer output changes, samples at saturation
        last: (n_envs, 5, 3) commanded, saturated, quantized, applied, force [N]
        fault_on: (n_envs, 3, 3) u_h active, u_f active, omega(t)

    ``parallel=True`` spreads the envs over numba threads (opt-in; on 2 cores the serial kernel
    is the default, see the README's speed section).
    """

    def __init__(self, n_envs: int = 1, numerics: NumericsParams | None = None,
                 task: TaskSettings | None = None, parallel: bool = False):
        self.numerics = numerics or NumericsParams()
        self.task_settings = task or TaskSettings()
        B, N = int(n_envs), self.numerics.n_cells
        self.n_envs, self.n_cells = B, N
        ts = self.task_settings
        self.n_obs = 12 + 6 * N * ts.full + 3 * ts.include_action
        n1 = N + 1
        self.P = np.zeros((B, Y.N_PARAM))
        self.S = np.zeros((B, Y.state_width(N)))
        self.obs = np.zeros((B, self.n_obs), np.float32)
        self._scratch = np.zeros((3, 11 * n1))
        if parallel:  # one block of work rows per numba thread
            self._scratch = np.zeros((numba.config.NUMBA_NUM_THREADS, 3, 11 * n1))
        self._bind_views()
        if parallel:
            prefer_fork_safe_threads()
        self._kernel = K.step_batch_parallel if parallel else K.step_batch
        self._act = K.act_batch_parallel if parallel else K.act_batch
        self._cmd = np.zeros((B, 3))
        self._check_layout()
        for b in range(B):
            self.configure(b)

    def _check_layout(self):
        """The kernel does not check bounds: every array it writes must have the size the layout
        gives for this n_cells and observation (checked once, here)."""
        B, N, ts = self.n_envs, self.n_cells, self.task_settings
        want = {"P": (B, Y.N_PARAM), "S": (B, Y.state_width(N)), "_cmd": (B, 3),
                "obs": (B, 12 + 6 * N * bool(ts.full) + 3 * bool(ts.include_action)),
                "_scratch": self._scratch.shape[:-1] + (11 * (N + 1),)}
        for name, shape in want.items():
            a = getattr(self, name)
            if a.shape != shape or not a.flags.c_contiguous:
                raise AssertionError(f"Simulator.{name} has shape {a.shape}, the layout needs {shape}")

    _VIEWS = ("x", "v", "F", "info")

    def _bind_views(self):
        B, n1 = self.n_envs, self.n_cells + 1
        L, oi = 3 * n1, 11 * n1
        self.x = self.S[:, 0:L].reshape(B, 3, n1)
        self.v = self.S[:, L:2 * L].reshape(B, 3, n1)
        self.F = self.S[:, 2 * L:3 * L].reshape(B, 3, n1)
        self.info = self.S[:, oi:oi + Y.N_INFO]
        assert np.shares_memory(self.x, self.S) and np.shares_memory(self.F, self.S)

    # pickling copies every array on its own, so the views are rebuilt on S after unpickling
    def __getstate__(self):
        return {k: v for k, v in self.__dict__.items() if k not in self._VIEWS}

    def __setstate__(self, state):
        self.__dict__.update(state)
        self._bind_views()

    # views into the info block
    def _col(self, i, n=None):
        return self.info[:, i] if n is None else self.info[:, i:i + n]

    t = property(lambda self: self._col(Y.I_T))
    energy = property(lambda self: self._col(Y.I_ENERGY))
    max_disp = property(lambda self: self._col(Y.I_MAXD))
    rew = property(lambda self: self._col(Y.I_REW, 4))
    last = property(lambda self: self._col(Y.I_LAST, 15).reshape(self.n_envs, 5, 3))
    fault_on = property(lambda self: self._col(Y.I_FAULT, 9).reshape(self.n_envs, 3, 3))
    events = property(lambda self: self._col(Y.I_EVENTS, 3).astype(np.int64))
    saturated = property(lambda self: self._col(Y.I_SATN, 3).astype(np.int64))
    status = property(lambda self: self._col(Y.I_STATUS).astype(np.int64))
    nsub = property(lambda self: self._col(Y.I_NSUB).astype(np.int64))

    # ---- configuration ----------------------------------------------------------------
    def configure(self, b: int, riser: RiserParams | None = None, loads: LoadParams | None = None,
                  actuators: ActuatorParams | None = None, omega=None, action_scale=None):
        """Set env b's parameters (defaults: the paper's). ``omega`` overrides ``actuators.omega``."""
        riser = riser or RiserParams()
        loads = loads or LoadParams()
        actuators = actuators or ActuatorParams()
        if omega is None:
            omega = actuators.omega if actuators.omega is not None else (1.0, 1.0, 1.0)
        if action_scale is None:
            action_scale = actuators.u_M
        scale = np.broadcast_to(np.asarray(action_scale, dtype=np.float64), (3,))
        if not np.all(np.isfinite(scale) & (scale > 0)):
            raise ValueError(f"action_scale={action_scale!r} is invalid; allowed: finite numbers > 0"
                             " (set it explicitly when u_M is inf)")
        pack_params(self.P[b], riser, loads, self.numerics, self.task_settings, actuators, omega, scale)
        self.info[b, Y.I_LOADT] = np.nan  # the load cache belongs to the old parameters

    def set_state(self, b: int, x, v, t: float = 0.0):
        """Set env b's displacement and velocity (3, n_cells + 1) and reset its actuator state.

        The clamp node is forced to 0.
        """
        x = np.asarray(x, dtype=np.float64)
        v = np.asarray(v, dtype=np.float64)
        shape = (3, self.n_cells + 1)
        if x.shape != shape or v.shape != shape:
            raise ValueError(f"x and v must have shape {shape}, got {x.shape} and {v.shape}")
        if not (np.all(np.isfinite(x)) and np.all(np.isfinite(v))):
            raise ValueError("x and v must be finite")
        self.x[b] = x
        self.v[b] = v
        self.x[b, :, 0] = 0.0
        self.v[b, :, 0] = 0.0
        self.info[b] = 0.0
        self.info[b, Y.I_T] = t
        K.refresh(self.S, self.P, self.obs, b)  # also the fault state and omega at t

    def snapshot(self, b: int) -> np.ndarray:
        """An exact copy of env b's dynamic state (x, v, F, time, actuator state, read-outs)."""
        return np.concatenate([self.S[b], self.obs[b].astype(np.float64)])

    def restore(self, b: int, snap: np.ndarray):
        n = self.S.shape[1]
        self.S[b] = snap[:n]
        self.obs[b] = snap[n:]

    # ---- stepping ---------------------------------------------------------------------
    def step(self, commands) -> None:
        """Advance all envs one control period under ``commands`` (n_envs, 3) [N], finite."""
        self._kernel(self.S, self.P, commands, self.obs, self._scratch)

    def act(self, actions) -> bool:
        """One env step from normalised actions (n_envs, 3) (or (3,) for one env), C-contiguous
        float: clip to [-1, 1], times each env's action scale, then :meth:`step`. Returns False,
        with nothing changed, if an action is not finite."""
        return self._act(self.S, self.P, self._cmd, self.obs, self._scratch, actions)

    def compiled_act(self, actions: np.ndarray):
        """:meth:`act` for actions of the exact numba type of ``actions`` (dtype, ndim, C layout),
        calling the compiled kernel without numba's per-call type dispatch (~0.2 us of a ~6 us env
        step). The returned function does not check the layout: pass it only C-contiguous arrays
        of that dtype and ndim (the single env does, after :func:`~riser_gym.env.checked_actions`).
        """
        args = (self.S, self.P, self._cmd, self.obs, self._scratch)
        entry = self._act.compile(tuple(numba.typeof(a) for a in (*args, actions)))
        return functools.partial(entry, *args)

    def run(self, commands, n_steps: int) -> None:
        """Step ``n_steps`` times with constant commands; raise SimulationDiverged on divergence."""
        commands = np.ascontiguousarray(np.broadcast_to(commands, (self.n_envs, 3)), dtype=np.float64)
        for _ in range(n_steps):
            self.step(commands)
            st = self.status
            if np.any(st == Y.DIVERGED):
                bad = np.flatnonzero(st == Y.DIVERGED).tolist()
                raise SimulationDiverged(f"envs {bad} diverged at t = {self.t[bad[0]]:.3f} s")

    # ---- read-outs --------------------------------------------------------------------
    def energy_of(self, b: int = 0) -> float:
        """Total mechanical energy V_h + K_h [J] of env b's current state."""
        return float(self.energy[b])

    def substeps(self, b: int = 0) -> int:
        return int(K.n_substeps(self.x[b], self.n_cells, self.P[b]))

    def z(self, b: int = 0) -> np.ndarray:
        return np.linspace(0.0, self.P[b, Y.P_L], self.n_cells + 1)


def fundamental_period(r: RiserParams) -> float:
    """Analytic small-amplitude transverse fundamental period [s] of a string with tip mass.

    Root beta of beta tan beta = m l / M in (0, pi/2); omega = beta sqrt(T/m) / l. EI is neglected.
    """
    from math import pi, sqrt, tan

    a = r.m * r.l / r.M
    lo, hi = 0.0, pi / 2 - 1e-15
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        if mid * tan(mid) < a:
            lo = mid
        else:
            hi = mid
    beta = 0.5 * (lo + hi)
    return 2 * math.pi / (beta * sqrt(r.T / r.m) / r.l)
