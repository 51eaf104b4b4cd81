"""The batched ``RiserVessel-v0``: B envs advanced by one call into the same numba kernel."""

from __future__ import annotations

import numpy as np
from gymnasium import spaces
from gymnasium.utils import seeding
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from riser_gym.env import (
    check_integrable,
    checked_actions,
    checked_seed,
    draw_episode,
    not_finite,
    reset_slot,
    start_episode,
)
from riser_gym.errors import InvalidArgument
from riser_gym.info import info_arrays
from riser_gym.initial import initial_state
from riser_gym.layout import OK
from riser_gym.params import choice, flag, integer
from riser_gym.scenarios import build_config
from riser_gym.simulator import Simulator

#: most envs in one batch
MAX_ENVS = 1 << 20


class _VectorEnvType(type):
    """The class of the batched env, written for the one message that shows it: Stable-Baselines3
    given ``gym.make_vec(...)`` says "The environment is of type {type(env)}, not a Gymnasium
    environment ... OpenAI Gym", which reads wrong; ``str`` of the class names the adapter to use
    (``repr`` stays Python's)."""

    def __str__(cls):
        return (
            f"{type.__repr__(cls)} (a Gymnasium VectorEnv, which Stable-Baselines3 does not take: "
            "pass agents.policy.vec_env.RiserSB3VecEnv(num_envs, **env_kwargs), the same batched "
            "env as an SB3 VecEnv)"
        )


class RiserVesselVectorEnv(VectorEnv, metaclass=_VectorEnvType):
    """``num_envs`` copies of :class:`~riser_gym.env.RiserVesselEnv` in one simulator.

    Same keyword arguments as the single env. Env i reset with ``seed=s`` behaves exactly like a
    single env reset with ``seed=s + i`` (per-env generators; per-env randomisation). Infos are
    arrays with a leading env axis and ``_key`` masks. ``parallel=True`` uses the numba-threaded
    kernel over envs (opt-in; same results). ``max_episode_steps`` overrides the episode length
    ``episode_seconds / control_period``.

    ``autoreset_mode`` (an ``AutoresetMode`` or its name), as Gymnasium's own vector envs:

    * ``NEXT_STEP`` (default): the step that ends an episode returns its last observation; the
      next ``step`` resets that env (its action is ignored; reward 0, not terminated/truncated);
    * ``SAME_STEP``: the env is reset inside the step that ends the episode; the last
      observation and info are in ``infos["final_obs"]`` (object array) and ``infos["final_info"]``;
    * ``DISABLED``: no autoreset; reset finished envs with ``reset(options={"reset_mask": mask})``.

    The episodes themselves (observations, rewards, the seeds they draw) are the same in every mode.
    """

    metadata = {"render_modes": ["rgb_array"], "autoreset_mode": AutoresetMode.NEXT_STEP}

    def __init__(
        self,
        num_envs: int = 1,
        scenario: str = "paper",
        n_cells: int = 20,
        control_period: float = 0.06,
        episode_seconds: float | None = None,
        observation: str = "boundary",
        render_mode: str | None = None,
        max_episode_steps: int | None = None,
        parallel: bool = False,
        autoreset_mode: AutoresetMode | str = AutoresetMode.NEXT_STEP,
        **kwargs,
    ):
        num_envs = integer("num_envs", num_envs, 1, MAX_ENVS)
        if render_mode is not None:
            choice("render_mode", render_mode, ["rgb_array"])
        parallel = flag("parallel", parallel)
        modes = {m.name: m for m in AutoresetMode}
        if isinstance(autoreset_mode, str) and autoreset_mode.upper() in modes:
            autoreset_mode = modes[autoreset_mode.upper()]
        if not isinstance(autoreset_mode, AutoresetMode):
            raise InvalidArgument(
                f"autoreset_mode={autoreset_mode!r} is unknown; allowed: {list(modes)} "
                "(an AutoresetMode or its name)"
            )
        self.autoreset_mode = autoreset_mode
        self.metadata = {**self.metadata, "autoreset_mode": autoreset_mode}
        self.config = cfg = build_config(
            scenario,
            observation=observation,
            episode_seconds=episode_seconds,
            n_cells=n_cells,
            control_period=control_period,
            **kwargs,
        )
        if max_episode_steps is not None:
            max_episode_steps = integer("max_episode_steps", max_episode_steps, 1, 10**12)
        x0, _ = initial_state(
            cfg.initial_shape, cfg.initial_amplitude, cfg.numerics.n_cells, cfg.riser.l, cfg.riser, cfg.loads
        )
        check_integrable(cfg, cfg.riser, cfg.loads, cfg.actuators, (1.0, 1.0, 1.0), x0)
        self.num_envs = num_envs
        self.render_mode = render_mode
        self.max_episode_steps = int(max_episode_steps or self.config.max_episode_steps)
        self.sim = Simulator(
            self.num_envs,
            self.config.numerics,
            self.config.task,
            parallel=parallel,
            episode_steps=self.max_episode_steps,
        )
        b = self.config.task.obs_bound
        self.single_observation_space = spaces.Box(-b, b, (self.sim.n_obs,), np.float32)
        self.single_action_space = spaces.Box(-1.0, 1.0, (3,), np.float32)
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self._rngs = [seeding.np_random(None)[0] for _ in range(self.num_envs)]
        self._autoreset = np.zeros(self.num_envs, bool)  # NEXT_STEP: reset at the next step
        self._renderer = None

    def _masked(self, info: dict, mask: np.ndarray) -> dict:
        out = dict(info)
        for k in info:
            out["_" + k] = mask
        return out

    def reset(
        self, *, seed: int | list | None = None, options: dict | None = None
    ) -> tuple[np.ndarray, dict]:
        mask = np.ones(self.num_envs, bool)
        if options is not None and not isinstance(options, dict):
            raise InvalidArgument(f"options={options!r} is invalid; allowed: None or a dict")
        if options and "reset_mask" in options:
            mask = np.asarray(options["reset_mask"])
            if mask.dtype != bool or mask.shape != (self.num_envs,):
                raise InvalidArgument(
                    f"reset_mask={options['reset_mask']!r} is invalid; allowed: a bool array "
                    f"of shape ({self.num_envs},)"
                )
        rngs = list(self._rngs)
        if seed is not None:
            if isinstance(seed, (list, tuple, np.ndarray)):
                seeds = [checked_seed(s, f"seed[{i}]") for i, s in enumerate(seed)]
                if len(seeds) != self.num_envs:
                    raise InvalidArgument(
                        f"seed has {len(seeds)} entries; allowed: an int or {self.num_envs} ints"
                    )
            else:
                seeds = [checked_seed(seed) + i for i in range(self.num_envs)]
            for i in np.flatnonzero(mask):
                if seeds[i] is not None:
                    rngs[i] = seeding.np_random(seeds[i])[0]
        # draw and check every env's episode before any env changes
        idx = np.flatnonzero(mask)
        saved = [r.bit_generator.state for r in rngs]
        try:
            episodes = [draw_episode(self.config, rngs[i]) for i in idx]
        except BaseException:
            for r, st in zip(rngs, saved):
                r.bit_generator.state = st
            raise
        self._rngs = rngs
        for i, episode in zip(idx, episodes):
            start_episode(self.sim, i, self.config, episode)
        self._autoreset[mask] = False
        return self.sim.obs.copy(), self._masked(info_arrays(self.sim.info, self.config.info), mask)

    def step(self, actions) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict]:
        sim = self.sim
        if not sim.act(checked_actions(actions, (self.num_envs, 3))):
            raise not_finite(actions)
        terminated = sim.status != OK
        truncated = (sim.steps >= self.max_episode_steps) & ~terminated
        rewards = sim.reward.copy()  # the termination cost of an early end included
        if self.autoreset_mode == AutoresetMode.NEXT_STEP:
            return self._step_next(terminated, truncated, rewards)
        obs = sim.obs.copy()
        infos = info_arrays(sim.info, self.config.info)
        done = terminated | truncated
        if done.any() and self.autoreset_mode == AutoresetMode.SAME_STEP:
            final_obs = np.full(self.num_envs, None, dtype=object)
            idx = np.flatnonzero(done)
            for i in idx:
                final_obs[i] = obs[i].copy()
            final_info = self._masked(infos, done)  # the finished episodes' last info
            for i in idx:  # a reset touches only its own env's rows
                reset_slot(sim, i, self.config, self._rngs[i])
            obs[idx] = sim.obs[idx]
            infos = self._masked(info_arrays(sim.info, self.config.info), np.ones(self.num_envs, bool))
            infos.update(final_info=final_info, final_obs=final_obs, _final_obs=done, _final_info=done)
            return obs, rewards, terminated, truncated, infos
        return obs, rewards, terminated, truncated, self._masked(infos, np.ones(self.num_envs, bool))

    def _step_next(self, terminated, truncated, rewards):
        """NEXT_STEP: envs that finished at the previous step start their next episode now (their
        physics step above is discarded by the reset)."""
        sim, idx = self.sim, np.flatnonzero(self._autoreset)
        for i in idx:
            reset_slot(sim, i, self.config, self._rngs[i])
        rewards[idx] = 0.0
        terminated[idx] = truncated[idx] = False
        self._autoreset = terminated | truncated
        infos = info_arrays(sim.info, self.config.info)
        return (
            sim.obs.copy(),
            rewards,
            terminated,
            truncated,
            self._masked(infos, np.ones(self.num_envs, bool)),
        )

    def render(self):
        if self.render_mode != "rgb_array":
            return None
        from riser_gym.render import RiserRenderer

        if self._renderer is None:  # env 0
            self._renderer = RiserRenderer(
                label=f"{self.config.scenario} (env 0)",
                t_span=self.max_episode_steps * self.config.numerics.control_period,
            )
        return self._renderer.draw(self.sim, 0)

    def close_extras(self, **kwargs):
        if self._renderer is not None:
            self._renderer.close()
        self._renderer = None
