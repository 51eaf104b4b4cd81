"""The training stack on whole arrays: one SB3 ``VecEnv`` for hundreds to thousands of envs.

:class:`ArrayStack` does what ``RiserSB3VecEnv -> [PrivilegedObs] -> VecMonitor -> [EnergyShaping]
-> VecFrameStack`` do (:func:`agents.policy.stack.make_vec_env`), with the same observations,
rewards, dones and terminal observations, but on arrays: no info dict per env and step (an env's
info is a shared empty dict unless its episode ended), one monitor write per step in which
episodes ended, the frame stack rolled for all envs at once. ``VecNormalize`` goes on top as
before, so a run's ``normalization.json`` and the agent it saves are the same format.
"""

from __future__ import annotations

import time

import numpy as np
from gymnasium import spaces

from agents.policy.vec_env import (
    LAYOUTS,
    N_PRIV,
    PRIVILEGED_LAYOUT,
    OneBatchVecEnv,
    privileged_features,
    privileged_observation,
    privileged_size,
)
from riser_gym.vector import RiserVesselVectorEnv

_NO_INFO: dict = {}  # the info of an env whose episode goes on (shared, never written to)


class ArrayStack(OneBatchVecEnv):
    """``ArrayStack(n_envs, env_kwargs, frame_stack=1, ...)``: the batched env with the privileged
    observation (``privileged``, layout ``privileged_layout``), the episode log (``monitor``: a
    :class:`agents.policy.stack.MonitorWriter` or None), potential-based energy shaping
    (``energy_shaping`` coefficient, discount ``gamma``) and a ``frame_stack``-frame stack."""

    def __init__(
        self,
        n_envs: int,
        env_kwargs: dict,
        frame_stack: int = 1,
        privileged: bool = False,
        privileged_layout: int = PRIVILEGED_LAYOUT,
        energy_shaping: float = 0.0,
        gamma: float = 0.99,
        energy_scale: float = 1e6,
        monitor=None,
    ):
        if privileged and privileged_layout not in LAYOUTS:
            raise ValueError(f"privileged_layout={privileged_layout!r}; allowed: {LAYOUTS}")
        self.venv = RiserVesselVectorEnv(num_envs=n_envs, autoreset_mode="SAME_STEP", **env_kwargs)
        space = self.venv.single_observation_space
        self.n_plain = space.shape[0]
        self.privileged, self.layout = bool(privileged), privileged_layout
        if self.privileged:
            b = float(np.max(space.high))
            space = spaces.Box(-b, b, (privileged_size(self.n_plain),), np.float32)
        self.frame = space.shape[0]
        self.n_stack = max(1, int(frame_stack))
        self.bound = float(space.high[0])
        # VecFrameStack's stacked space (np.repeat of the bounds, as SB3 builds it)
        low, high = (np.repeat(b, self.n_stack, axis=-1) for b in (space.low, space.high))
        super().__init__(n_envs, spaces.Box(low, high, dtype=space.dtype), self.venv.single_action_space)
        self.coef, self.gamma, self.scale = float(energy_shaping), float(gamma), float(energy_scale)
        self.monitor = monitor
        self.t_start = time.time()
        self.returns = np.zeros(n_envs, np.float32)
        self.lengths = np.zeros(n_envs, np.int64)
        self.stack = np.zeros((n_envs, self.frame * self.n_stack), np.float32)
        self._phi = np.zeros(n_envs)
        self._actions = None
        self.render_mode = None

    # ---- the transforms, on arrays ------------------------------------------------------------
    def _observe(self, obs: np.ndarray) -> np.ndarray:
        if not self.privileged:
            return obs
        feats = privileged_features(self.venv.sim, self.layout)
        return privileged_observation(obs, feats, self.bound)

    def _potential(self, energy: np.ndarray) -> np.ndarray:
        return -self.coef * energy / self.scale

    def reset(self):
        seeds = self._seeds if any(s is not None for s in self._seeds) else None
        obs, infos = self.venv.reset(seed=seeds)
        self._reset_seeds()
        self.reset_infos = [_NO_INFO] * self.num_envs
        self._phi = self._potential(infos["energy"])
        self.returns[:], self.lengths[:] = 0, 0
        self.stack[:] = 0
        self.stack[:, -self.frame :] = self._observe(obs)
        return self.stack.copy()

    def step_wait(self):
        prev = self.stack[:, -self.frame :].copy()  # the privileged part of the last frame
        obs, rew, term, trunc, info = self.venv.step(self._actions)
        rew = rew.astype(np.float32)
        dones = term | trunc
        self.returns += rew
        self.lengths += 1
        shaped = rew
        if self.coef:
            e_next = (
                np.where(dones, info["final_info"]["energy"], info["energy"])
                if dones.any()
                else info["energy"]
            )
            phi_next = np.where(term, 0.0, self._potential(e_next))  # a failure ends with Phi = 0
            shaped = (rew + self.gamma * phi_next - self._phi).astype(np.float32)
            self._phi = self._potential(info["energy"])
        aug = self._observe(obs)
        self.stack[:, : -self.frame] = self.stack[:, self.frame :]
        self.stack[:, -self.frame :] = aug
        infos = [_NO_INFO] * self.num_envs
        done = np.flatnonzero(dones)
        if len(done):
            self._finish(done, info, term, trunc, prev, infos)
        return self.stack.copy(), shaped, dones, infos

    def _finish(self, done, info, term, trunc, prev, infos) -> None:
        """The infos of the envs whose episodes ended (terminal observation, truncation, episode),
        their monitor rows in one write, and their fresh frame stacks."""
        final = np.stack(info["final_obs"][done]).astype(np.float32)
        if self.privileged:  # the finished episode's direction and faults: those of its last step
            n, p = self.n_plain, prev[done]
            outer = (p[:, n : n + 3, None] * final[:, None, :]).reshape(len(done), -1)
            final = np.concatenate([final, p[:, n : n + N_PRIV], outer], axis=1).astype(np.float32)
        terminal = self.stack[done].copy()
        terminal[:, -self.frame :] = final
        t = round(time.time() - self.t_start, 6)
        rows = []
        for j, i in enumerate(done.tolist()):
            ep = {"r": self.returns[i], "l": int(self.lengths[i]), "t": t}
            infos[i] = {
                "terminal_observation": terminal[j],
                "TimeLimit.truncated": bool(trunc[i] and not term[i]),
                "episode": ep,
            }
            rows.append(ep)
        if self.monitor is not None:
            self.monitor.write_rows(rows)
        self.returns[done], self.lengths[done] = 0, 0
        new = self.stack[done, -self.frame :].copy()
        self.stack[done] = 0
        self.stack[done, -self.frame :] = new
