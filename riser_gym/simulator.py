"""A batch of riser-vessel simulations on the numba kernel (used by the single and the vector env).

Every env of the batch has its own parameter rows (physics, loads, actuators, task) so that
domain randomisation is per env; all share ``n_cells``. One :meth:`Simulator.step` is one
call into :func:`riser_gym.kernel.step_batch`.
"""

from __future__ import annotations

import functools
import math

import numba
import numpy as np

from riser_gym import kernel as K
from riser_gym import layout as Y
from riser_gym import observation
from riser_gym._jit import ensure_cache, prefer_fork_safe_threads
from riser_gym.params import ActuatorParams, LoadParams, NumericsParams, RiserParams, TaskSettings
from riser_gym.physics.forces import n_substeps


class SimulationDiverged(RuntimeError):
    """Raised by :meth:`Simulator.run` when a state becomes non-finite or leaves the bound."""


class Simulator:
    """``n_envs`` riser-vessel systems advanced together, one control period per :meth:`step`.

    Packed arrays (one row per env, see :mod:`riser_gym.layout`): ``P`` parameters, ``S`` state
    and read-outs, ``obs`` (float32) observations. The env, the vector env, the renderer, the info
    and the metrics read them through these named views (b: env, d: f/g/h, j: node):

        x, v: (n_envs, 3, n_cells + 1) displacement [m], velocity [m/s]
        t, energy, max_deflection, reward, reward_riser, reward_top, reward_effort: (n_envs,)
        last: (n_envs, 5, 3) commanded, saturated, quantized, applied, force [N] (rows ``layout.LAST``)
        top, omega, fault_u_h, fault_u_f: (n_envs, 3); fault_active: (n_envs, 2, 3) u_h, u_f flags
        events, saturated: (n_envs, 3) quantizer output changes, samples at saturation (int)
        status (OK / DIVERGED / UNSAFE), substeps, steps: (n_envs,) int
        length, u_M, action_scale: the parameters l [m], u_M and action scale (n_envs, 3) [N]

    ``episode_steps`` (the env's episode length) sets the termination cost of an early end.
    ``parallel=True`` spreads the envs over numba threads (opt-in).
    """

    def __init__(
        self,
        n_envs: int = 1,
        numerics: NumericsParams | None = None,
        task: TaskSettings | None = None,
        parallel: bool = False,
        episode_steps: int = 0,
    ):
        ensure_cache()
        self.numerics = numerics or NumericsParams()
        self.task_settings = task or TaskSettings()
        self.episode_steps = int(episode_steps)
        B, N = int(n_envs), self.numerics.n_cells
        self.n_envs, self.n_cells = B, N
        ts = self.task_settings
        self.n_obs = observation.size(N, ts.full, ts.include_action, ts.observe_limits)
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
        want = {
            "P": (B, Y.N_PARAM),
            "S": (B, Y.state_width(N)),
            "_cmd": (B, 3),
            "obs": (B, observation.size(N, ts.full, ts.include_action, ts.observe_limits)),
            "_scratch": self._scratch.shape[:-1] + (11 * (N + 1),),
        }
        for name, shape in want.items():
            a = getattr(self, name)
            if a.shape != shape or not a.flags.c_contiguous:
                raise AssertionError(f"Simulator.{name} has shape {a.shape}, the layout needs {shape}")

    _VIEWS = ("x", "v", "F", "info")

    def _bind_views(self):
        B, n1 = self.n_envs, self.n_cells + 1
        L, oi = 3 * n1, 11 * n1
        self.x = self.S[:, 0:L].reshape(B, 3, n1)
        self.v = self.S[:, L : 2 * L].reshape(B, 3, n1)
        self.F = self.S[:, 2 * L : 3 * L].reshape(B, 3, n1)
        self.info = self.S[:, oi : oi + Y.N_INFO]
        assert np.shares_memory(self.x, self.S) and np.shares_memory(self.F, self.S)

    # pickling copies every array on its own, so the views are rebuilt on S after unpickling
    def __getstate__(self):
        return {k: v for k, v in self.__dict__.items() if k not in self._VIEWS}

    def __setstate__(self, state):
        self.__dict__.update(state)
        self._bind_views()

    # named views into the info block (float views share memory; int read-outs are copies)
    def _entry(self, name):
        sl = Y.info_slice(name)
        return self.info[:, sl.start] if sl.stop - sl.start == 1 else self.info[:, sl]

    t = property(lambda self: self._entry("t"))
    energy = property(lambda self: self._entry("energy"))
    max_deflection = property(lambda self: self._entry("max_deflection"))
    reward = property(lambda self: self._entry("reward"))
    reward_riser = property(lambda self: self._entry("reward_riser"))
    reward_top = property(lambda self: self._entry("reward_top"))
    reward_effort = property(lambda self: self._entry("reward_effort"))
    last = property(lambda self: self._entry("last").reshape(self.n_envs, 5, 3))
    top = property(lambda self: self._entry("top"))
    omega = property(lambda self: self._entry("omega"))
    fault_u_h = property(lambda self: self._entry("fault_u_h"))
    fault_u_f = property(lambda self: self._entry("fault_u_f"))
    fault_active = property(lambda self: self._entry("fault_active").reshape(self.n_envs, 2, 3) > 0)
    events = property(lambda self: self._entry("events").astype(np.int64))
    saturated = property(lambda self: self._entry("saturated").astype(np.int64))
    status = property(lambda self: self._entry("status").astype(np.int64))
    substeps_taken = property(lambda self: self._entry("substeps").astype(np.int64))
    steps = property(lambda self: self._entry("steps").astype(np.int64))

    # parameter read-outs
    length = property(lambda self: self.P[:, Y.P.l].copy())
    u_M = property(lambda self: self._actuator("u_M"))
    action_scale = property(lambda self: self._actuator("action_scale"))

    def _actuator(self, name):
        i = Y.A.base + getattr(Y.A, name)
        return self.P[:, i : i + 3 * Y.A.stride : Y.A.stride].copy()

    # ---- configuration ----------------------------------------------------------------
    def configure(
        self,
        b: int,
        riser: RiserParams | None = None,
        loads: LoadParams | None = None,
        actuators: ActuatorParams | None = None,
        omega=None,
        action_scale=None,
    ):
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
            raise ValueError(
                f"action_scale={action_scale!r} is invalid; allowed: finite numbers > 0"
                " (set it explicitly when u_M is inf)"
            )
        Y.pack_params(
            self.P[b],
            riser,
            loads,
            self.numerics,
            self.task_settings,
            actuators,
            omega,
            scale,
            self.episode_steps,
        )
        self.info[b, Y.I.load_t] = np.nan  # the load cache belongs to the old parameters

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
        self.info[b, Y.I.t] = t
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
        calling the compiled kernel without numba's per-call type dispatch. The returned function does not check the layout: pass it only C-contiguous arrays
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
        """Substeps per control period that env b's current state needs (-1: beyond the cap)."""
        return int(n_substeps(self.x[b], self.v[b], float(self.t[b]), self.P[b]))

    def z(self, b: int = 0) -> np.ndarray:
        return np.linspace(0.0, self.P[b, Y.P.l], self.n_cells + 1)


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
