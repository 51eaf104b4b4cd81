"""``RiserVessel-v0``: boundary vibration control of a 3-D nonlinear riser-vessel system."""

from __future__ import annotations

import dataclasses

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from riser_gym import layout as Y
from riser_gym._jit import ensure_cache
from riser_gym.errors import InvalidArgument
from riser_gym.info import single_builder
from riser_gym.initial import initial_state
from riser_gym.params import choice
from riser_gym.physics.forces import stability_frequency, substeps_for
from riser_gym.scenarios import EnvConfig, build_config, sample_episode
from riser_gym.simulator import Simulator

_FLOATS = (np.dtype(np.float32), np.dtype(np.float64))


def checked_actions(action, shape) -> np.ndarray:
    """``action`` as a C-contiguous float array of ``shape``; InvalidArgument naming what is allowed.

    Real numbers only (integer or floating dtypes; bool, complex, datetime, strings and objects
    are refused). Finiteness is checked by the kernel (:func:`~riser_gym.kernel.act_batch`),
    which then leaves the state untouched; :func:`not_finite` builds that error.
    """
    a = action
    if type(a) is np.ndarray and a.dtype in _FLOATS and a.shape == shape and a.flags.c_contiguous:
        return a
    allowed = f"an array of real numbers of shape {shape} in [-1, 1]"
    try:
        raw = np.asarray(action)
        if raw.dtype.kind not in "iuf":
            raise TypeError
        a = np.ascontiguousarray(raw, dtype=np.float64)
    except (TypeError, ValueError, OverflowError):
        raise InvalidArgument(f"action={action!r} is not {allowed}") from None
    if raw.shape != shape:
        raise InvalidArgument(f"action has shape {raw.shape}; allowed: {allowed}")
    return a


def not_finite(action) -> ValueError:
    """The error for an action the kernel refused (NaN or inf); the state was left untouched."""
    return InvalidArgument(
        f"action={np.asarray(action).tolist()} contains NaN or inf; allowed: finite values in [-1, 1]"
    )


def check_time_limit(env) -> None:
    """InvalidArgument at an env's first reset if a Gymnasium ``TimeLimit`` around it (what
    ``gym.make(..., max_episode_steps=K)`` adds) allows more steps than the env's own episode: the
    env truncates first, so K would be ignored silently. The wrapper is found among the callers of
    ``reset`` (Gymnasium tells the env nothing of it: the env's spec has max_episode_steps=None)."""
    import sys

    from gymnasium.wrappers import TimeLimit

    frame = sys._getframe(2)
    for _ in range(32):
        if frame is None:
            return
        obj = frame.f_locals.get("self")
        if isinstance(obj, TimeLimit) and obj.unwrapped is env:
            k, limit = obj._max_episode_steps, env._limit
            if k is not None and k > limit:
                dt = env.config.numerics.control_period
                raise InvalidArgument(
                    f"max_episode_steps={k} is longer than the env's episode (episode_seconds="
                    f"{env.config.episode_seconds:g} s = {limit} steps of {dt:g} s), which "
                    f"would end it first; allowed: episode_seconds={k * dt:g} for {k} steps, or "
                    f"max_episode_steps <= {limit}"
                )
            return
        frame = frame.f_back


def checked_seed(seed, name: str = "seed"):
    """``seed`` if it is None or an int >= 0 (Python or numpy, not bool); InvalidArgument otherwise."""
    if seed is None:
        return None
    if isinstance(seed, (bool, np.bool_)) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise InvalidArgument(f"{name}={seed!r} is invalid; allowed: None or an integer >= 0")
    return int(seed)


def check_integrable(cfg: EnvConfig, riser, loads, act, omega, x0) -> None:
    """InvalidArgument if the initial state needs more substeps per control period than the cap
    ``max_substeps`` (the episode could not take a single step)."""
    ensure_cache()
    row = np.zeros(Y.N_PARAM)
    Y.pack_params(row, riser, loads, cfg.numerics, cfg.task, act, omega, cfg.action_scale)
    w = stability_frequency(x0, np.zeros_like(x0), 0.0, row)  # the initial shapes are at rest
    if substeps_for(w, row) < 0:
        n = cfg.numerics
        need = w * n.control_period / (2.0 * n.cfl_safety)
        raise InvalidArgument(
            f"the initial state needs {need:.3g} Verlet substeps per control period (stability bound "
            f"omega_max = {w:.3g} rad/s from T={riser.T:g}, EA={riser.EA:g}, EI={riser.EI:g}, m={riser.m:g}, "
            f"M={riser.M:g}, n_cells={n.n_cells}); allowed: at most max_substeps={n.max_substeps} (lower "
            "the stiffness, n_cells or control_period, or raise max_substeps up to 100000)"
        )


def draw_episode(cfg: EnvConfig, rng: np.random.Generator) -> dict:
    """One episode drawn from ``rng`` and checked: the records, omega and the initial state.

    On an error (a randomised draw outside the accepted ranges or too stiff to integrate)
    ``rng`` is as it was.
    """
    saved = rng.bit_generator.state
    try:
        riser, loads, act, omega = sample_episode(cfg, rng)
        x0, v0 = initial_state(
            cfg.initial_shape, cfg.initial_amplitude, cfg.numerics.n_cells, riser.l, riser, loads
        )
        check_integrable(cfg, riser, loads, act, omega, x0)
    except BaseException:
        rng.bit_generator.state = saved
        raise
    return {"riser": riser, "loads": loads, "actuators": act, "omega": omega, "state": (x0, v0)}


def start_episode(sim: Simulator, b: int, cfg: EnvConfig, episode: dict) -> dict:
    """Set env b's parameters and initial state from a drawn episode; returns its parameters."""
    sim.configure(
        b,
        episode["riser"],
        episode["loads"],
        episode["actuators"],
        omega=episode["omega"],
        action_scale=cfg.action_scale,
    )
    sim.set_state(b, *episode["state"])
    return {k: episode[k] for k in ("riser", "loads", "actuators", "omega")}


def reset_slot(sim: Simulator, b: int, cfg: EnvConfig, rng: np.random.Generator) -> dict:
    """Draw env b's episode from ``rng`` and start it; on an error env b and ``rng`` are as they were."""
    return start_episode(sim, b, cfg, draw_episode(cfg, rng))


class RiserVesselEnv(gym.Env):
    """Boundary control of a flexible 1000 m marine riser hanging from a 9.6e6 kg vessel.

    The riser deflects in two transverse directions (f, g) and stretches axially (h) under ocean
    current, vortex shedding and vessel disturbances. The agent commands one force per direction
    at the vessel; the command passes through saturation, a hysteresis quantizer, actuator faults
    and an unknown control gain (whose sign may be negative or flip) before it reaches the vessel.
    The model is the finite-difference discretisation of the paper's 3-D nonlinear PDE
    (``shared/design/MODEL.md``), integrated by velocity Verlet substeps under a zero-order hold.

    ## Action Space

    ``Box(-1, 1, (3,), float32)``: the commanded force per direction (f, g, h) divided by
    ``action_scale`` (default u_M = 2e6 N). Values outside [-1, 1] are clipped; NaN, inf or a
    wrong shape raise ``ValueError`` and leave the env unchanged.

    ## Observation Space

    ``"boundary"`` (default): ``Box(-100, 100, (12,), float32)``, the top measurements of the
    paper's Remark 3 for d in (f, g, h), in this order:

    | index | observation | scale |
    |---|---|---|
    | 4k+0 | top displacement d_l | x_scale (5 m) |
    | 4k+1 | top slope d'_l | x_scale / l |
    | 4k+2 | top velocity d-dot_l | v_scale (1 m/s) |
    | 4k+3 | top slope rate d-dot'_l | v_scale / l |

    ``"full"``: the 12 values followed by all nodal displacements (nodes 1..N of f, g, h) over
    x_scale and all nodal velocities over v_scale: 12 + 6 N values. ``observe_limits=True`` (the
    deepwater task only) appends the top and bottom flex-joint angles, the vessel offset and the
    tensioner stroke, each over its limit (4 values, 1 = at the limit;
    ``riser_gym.observation.LIMIT_QUANTITIES``). ``include_action=True`` appends the last clipped
    action (3 values), always last. Everything is clipped to [-100, 100].

    ## Rewards

    ``r = -(w_riser * R + w_top * P + w_effort * E)`` with R = (1/l) int (f^2 + g^2 + h^2) dz / x_scale^2
    (deflection along the riser), P = (f_l^2 + g_l^2 + h_l^2) / x_scale^2 (top), E = mean(a^2) over
    the 3 clipped action components; defaults w = (1, 1, 0.01). The components are in ``info``
    (``reward_riser``, ``reward_top``, ``reward_effort``). On early termination the reward also
    subtracts ``(w_riser + w_top) (max_displacement / x_scale)^2`` for each step left in the
    episode, so failing is never cheaper than staying within the bound.

    The deepwater task (``limits=True``: ``scenario="<name>~realistic~operating"`` or ``~stress``)
    penalises the flex-joint angles instead: ``r = -(w_angle_mean (mean angle / 2 deg)^2 +
    w_angle_peak (larger angle / 4 deg)^2 + w_effort * E)`` over the top and bottom joints
    (``reward_angle_mean``, ``reward_angle_peak`` in ``info``); an early end costs the angle terms
    at the angle limit plus ``w_effort`` for each step left.

    ## Starting State

    The paper's shape f = g = h = A z / l with A = ``initial_amplitude`` (4 m), at rest
    (``initial_shape="paper"``); or ``"rest"``, or ``"smooth"`` (A (1 - cos(pi z / 2 l))).
    In the ``paper`` scenario the sign of omega is drawn at reset from the env's seed. The
    deepwater task starts from the static equilibrium under the mean loads
    (``initial_shape="static"``).

    ## Episode End

    * ``truncated``: the time limit, ``episode_seconds / control_period`` steps (200 s = 3333
      steps), applied by the env itself (``env.spec.max_episode_steps`` reports it; a
      ``max_episode_steps`` given to ``gym.make`` adds a ``TimeLimit`` that can only shorten it:
      a longer one is refused at the first reset, naming the ``episode_seconds`` to pass).
    * ``terminated``: any |displacement| beyond ``max_displacement`` (50 m; ``info["unsafe"]``) or a
      numerical divergence (``info["diverged"]``; the state is then the last finite one). In the
      deepwater task an engineering limit replaces the 50 m bound: a flex-joint angle above 9 deg,
      effective tension <= 0, von Mises stress above 0.8 of yield, stroke above 7.5 m or offset
      above 5 % of the depth (``info["unsafe"]``; ``info["limit"]`` indexes
      ``riser_gym.layout.LIMIT_NAMES``; sources in ``docs/MODEL.md``).

    ## Arguments

    ``gym.make("RiserVessel-v0", scenario="paper", n_cells=20, control_period=0.06,
    episode_seconds=200, observation="boundary", info="standard", render_mode=None,
    randomize=False, ...)``
    plus any model, load, actuator, numerics or task parameter by name (``T=8.11e7``, ``c=0.0``,
    ``u_M=1e6``, ``rho=0.8``, ``omega=(-1, 1, 1)``, ``x_scale=...``). ``randomize=True`` (or a
    dict name -> relative range) draws parameters and fault timing at each reset from ``np_random``.
    The plant beyond the paper's model: ``strain="exact"`` (exact stretch energy),
    ``hydro="morison"`` (relative-velocity drag, added mass), ``w_s`` (depth-varying tension), or
    a scenario modifier ``scenario="<name>~exact"``, ``"~morison"``, ``"~realistic"``
    (composable; :data:`riser_gym.scenarios.MODIFIERS`).
    The deepwater task (``"<name>~realistic~operating"``, ``"~stress"``) adds station keeping
    (``dp_period``, ``dp_damping``, ``dp_lag``, ``dp_force_max``), a current profile with a
    heading (``current``, ``current_heading``), the consistent shedding phase
    (``shedding="consistent"``), the static start and the engineering limits (``limits``,
    ``observe_limits``, ``max_angle_top``, ...); ``docs/MODEL.md`` gives every number.

    ## Info

    ``info="standard"`` (default): ``t`` [s], ``energy`` [J], ``top`` (f_l, g_l, h_l) [m],
    ``max_deflection`` [m], ``u_command`` (the clipped action times ``action_scale``) and
    ``u_applied`` (the actuator force reaching the vessel, without disturbances) [N],
    ``quantizer_events`` (counts per direction), the fault state during the last step:
    ``fault_u_h`` (actuator effectiveness u_h(t), 1 = healthy), ``fault_u_f`` (bias u_f(t) [N],
    0 = healthy) and ``omega`` (the true gain; for logging only), the reward components
    ``reward_riser``, ``reward_top``, ``reward_effort``, and ``diverged``, ``unsafe``. The
    deepwater task's quantities (0 elsewhere): ``dp_force`` (the station-keeping thrust in f, g
    [N]), ``angle_top``, ``angle_bottom`` [deg], ``tension_min`` (the smallest effective tension
    [N]), ``stress_ratio`` (largest von Mises stress / yield), ``stroke`` [m], ``offset_pct``
    [% of the depth], ``limit`` (0: none), ``reward_angle_mean``, ``reward_angle_peak``.
    ``info="full"`` adds ``u_saturated``, ``u_quantized`` [N], ``saturated_samples`` (counts),
    ``fault_u_h_active``, ``fault_u_f_active`` (the fault schedules' on/off flags) and ``substeps``
    (the full info costs step time).

    ## Rendering

    ``render_mode="rgb_array"``: ``render()`` returns a (540, 960, 3) uint8 frame: side view of
    f(z), g(z) (horizontal axis stretched), axial h(z), top view of the vessel with the applied
    force, commanded vs applied force per direction with the bound +-u_M, the top displacements
    over time, and a header with t, omega(t), u_h(t), u_f(t). ``render_mode="human"`` shows the
    same in a matplotlib window at each step (on a machine without a display it warns once and
    shows nothing). ``riser_gym.render.record_episode(env, policy, "out.mp4")`` writes a video
    (``pip install "riser-gym[video]"``).

    ## Version History

    * v0: initial release. The plant options (``strain``, ``hydro``, ``w_s``, modifiers) are
      additions with the paper's model as default; v0 trajectories are unchanged.
    """

    metadata = {"render_modes": ["human", "rgb_array"], "render_fps": 30}

    def __init__(
        self,
        scenario: str = "paper",
        n_cells: int = 20,
        control_period: float = 0.06,
        episode_seconds: float | None = None,
        observation: str = "boundary",
        render_mode: str | None = None,
        **kwargs,
    ):
        if render_mode is not None:
            choice("render_mode", render_mode, self.metadata["render_modes"])
        self.config: EnvConfig = build_config(
            scenario,
            observation=observation,
            episode_seconds=episode_seconds,
            n_cells=n_cells,
            control_period=control_period,
            **kwargs,
        )
        self.render_mode = render_mode
        cfg = self.config
        self.sim = Simulator(1, cfg.numerics, cfg.task, episode_steps=cfg.max_episode_steps)
        self.action_space = spaces.Box(-1.0, 1.0, (3,), np.float32)
        b = cfg.task.obs_bound
        self.observation_space = spaces.Box(-b, b, (self.sim.n_obs,), np.float32)
        self.episode_params = None
        self._limit = cfg.max_episode_steps
        self._renderer = None
        self._bind_rows()
        # refuse a nominal plant too stiff to integrate now rather than at reset
        x0, _ = initial_state(
            cfg.initial_shape, cfg.initial_amplitude, cfg.numerics.n_cells, cfg.riser.l, cfg.riser, cfg.loads
        )
        check_integrable(cfg, cfg.riser, cfg.loads, cfg.actuators, (1.0, 1.0, 1.0), x0)

    def _bind_rows(self):
        # bound once: the step reads env 0's rows of the simulator's arrays (never reallocated)
        # and calls the kernel compiled for its action dtype directly (bound on first use)
        self._info_row, self._obs_row = self.sim.info[0], self.sim.obs[0]
        self._info = single_builder(self.config.info)
        self._acts = {}

    # ---- Gymnasium API ----------------------------------------------------------------
    def reset(self, *, seed: int | None = None, options: dict | None = None) -> tuple[np.ndarray, dict]:
        if options is not None and not isinstance(options, dict):  # as the vector env
            raise InvalidArgument(f"options={options!r} is invalid; allowed: None or a dict")
        checked_seed(seed)
        if not self.__dict__.get("_time_limit_checked"):
            check_time_limit(self)
            self._time_limit_checked = True
        before = (self._np_random, self._np_random_seed)
        super().reset(seed=seed)
        try:
            self.episode_params = reset_slot(self.sim, 0, self.config, self.np_random)
        except BaseException:
            self._np_random, self._np_random_seed = before
            raise
        return self._obs_row.copy(), self._info(self._info_row)[0]

    def step(self, action) -> tuple[np.ndarray, float, bool, bool, dict]:
        a = checked_actions(action, (3,))
        act = self._acts.get(a.dtype)
        if act is None:
            act = self._acts[a.dtype] = self.sim.compiled_act(a)
        if not act(a):
            raise not_finite(action)
        info, reward, steps = self._info(self._info_row)
        terminated = info["diverged"] or info["unsafe"]
        if self.render_mode == "human":
            self.render()
        return self._obs_row.copy(), reward, terminated, steps >= self._limit and not terminated, info

    @property
    def spec(self):
        """The registered spec (set by ``gym.make``) with this env's episode length as
        ``max_episode_steps``."""
        spec = self.__dict__.get("_spec")
        if spec is not None and spec.max_episode_steps != self._limit:
            spec = dataclasses.replace(spec, max_episode_steps=self._limit)
        return spec

    @spec.setter
    def spec(self, value):
        self.__dict__["_spec"] = value

    def render(self) -> np.ndarray | None:
        if self.render_mode is None:
            gym.logger.warn("render() called without a render_mode; pass render_mode='rgb_array' or 'human'")
            return None
        from riser_gym.render import RiserRenderer

        if self._renderer is None:
            self._renderer = RiserRenderer(
                human=self.render_mode == "human",
                label=self.config.scenario,
                t_span=self.config.episode_seconds,
            )
        return self._renderer.draw(self.sim, 0)

    def close(self) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None

    def __getstate__(self):
        state = self.__dict__.copy()
        state["_renderer"] = None
        for name in ("_info_row", "_obs_row", "_acts", "_info"):  # rebound after unpickling
            del state[name]
        return state

    def __setstate__(self, state):
        self.__dict__.update(state)
        self._bind_rows()
