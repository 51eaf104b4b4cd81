"""Stable-Baselines3 ``VecEnv`` adapter for the batched ``RiserVessel-v0``.

SB3 does not accept a Gymnasium ``VectorEnv``. This adapter exposes the batched env with SB3's
4-tuple API: ``dones = terminated | truncated``; a finished env's last observation is in
``infos[i]["terminal_observation"]`` and ``infos[i]["TimeLimit.truncated"]`` is True when the
time limit (not a failure) ended it, so bootstrapping is right. The batched env resets finished
envs in the same step (``AutoresetMode.SAME_STEP``), which is SB3's convention.

Each info carries ``energy`` (J; for a finished env, its new episode's) and, when done,
``terminal_energy``. :class:`EnergyShaping` uses them.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from gymnasium.vector import AutoresetMode
from stable_baselines3.common.vec_env.base_vec_env import VecEnv, VecEnvWrapper

from riser_gym.vector import RiserVesselVectorEnv


class OneBatchVecEnv(VecEnv):
    """SB3's ``VecEnv`` API for a wrapper of one batched env (``self.venv``): attributes and methods
    are the batched env's, the same for every index."""

    venv: RiserVesselVectorEnv

    def step_async(self, actions: np.ndarray) -> None:
        self._actions = actions

    def close(self) -> None:
        self.venv.close()

    def get_images(self):
        return [self.venv.render()]

    def _indices(self, indices):
        if indices is None:
            return range(self.num_envs)
        if isinstance(indices, int):
            return [indices]
        return indices

    def get_attr(self, attr_name: str, indices=None) -> list[Any]:
        value = getattr(self.venv, attr_name)
        return [value for _ in self._indices(indices)]

    def set_attr(self, attr_name: str, value: Any, indices=None) -> None:
        setattr(self.venv, attr_name, value)

    def env_method(self, method_name: str, *method_args, indices=None, **method_kwargs) -> list[Any]:
        fn = getattr(self.venv, method_name)
        return [fn(*method_args, **method_kwargs) for _ in self._indices(indices)]

    def env_is_wrapped(self, wrapper_class, indices=None) -> list[bool]:
        return [False for _ in self._indices(indices)]


class RiserSB3VecEnv(OneBatchVecEnv):
    """``RiserSB3VecEnv(num_envs, **env_kwargs)`` or ``RiserSB3VecEnv(vector_env=...)``."""

    def __init__(self, num_envs: int = 8, vector_env: RiserVesselVectorEnv | None = None, **env_kwargs):
        self.venv = vector_env or RiserVesselVectorEnv(
            num_envs=num_envs, autoreset_mode="SAME_STEP", **env_kwargs
        )
        if self.venv.autoreset_mode != AutoresetMode.SAME_STEP:
            raise ValueError(
                f"vector_env has autoreset_mode={self.venv.autoreset_mode.name}; SB3 needs SAME_STEP"
            )
        super().__init__(
            self.venv.num_envs, self.venv.single_observation_space, self.venv.single_action_space
        )
        self._actions = None
        self.render_mode = None

    # ---- VecEnv API ---------------------------------------------------------------------
    def reset(self):
        seeds = self._seeds if any(s is not None for s in self._seeds) else None
        obs, infos = self.venv.reset(seed=seeds)
        self._reset_seeds()
        self.reset_infos = [{"energy": e} for e in infos["energy"].tolist()]
        return obs

    def step_wait(self):
        obs, rew, term, trunc, infos = self.venv.step(self._actions)
        dones = term | trunc
        out: list[dict[str, Any]] = [{"energy": e} for e in infos["energy"].tolist()]
        if dones.any():
            final = infos["final_obs"]
            for i in np.flatnonzero(dones):
                out[i]["terminal_observation"] = final[i]
                out[i]["TimeLimit.truncated"] = bool(trunc[i] and not term[i])
                out[i]["terminal_energy"] = float(infos["final_info"]["energy"][i])
                out[i]["diverged"] = bool(infos["final_info"]["diverged"][i])
        return obs, rew.astype(np.float32), dones, out


class EnergyShaping(VecEnvWrapper):
    """Potential-based reward shaping for training (Ng, Harada, Russell 1999).

    r' = r + gamma Phi(s') - Phi(s) with Phi = -coef E / energy_scale, E the total mechanical
    energy [J] and Phi = 0 after a failure. It leaves the optimal policy unchanged and credits
    energy removal at the step where it happens, which the slow deflection reward (37 s period,
    98 s axially) does not. Put it below ``VecMonitor``'s consumers with care: the benchmark
    and the shipped curves use the env's own reward.
    """

    def __init__(self, venv, coef: float = 1.0, gamma: float = 0.99, energy_scale: float = 1e6):
        super().__init__(venv)
        self.coef, self.gamma, self.scale = float(coef), float(gamma), float(energy_scale)
        self._phi = np.zeros(self.num_envs)

    def reset(self):
        obs = self.venv.reset()
        self._phi = -self.coef * np.array([i["energy"] for i in self.venv.unwrapped.reset_infos]) / self.scale
        return obs

    def step_wait(self):
        obs, rew, dones, infos = self.venv.step_wait()
        e_next = np.array([i.get("terminal_energy", i["energy"]) for i in infos])
        failed = np.array([bool(d and not i.get("TimeLimit.truncated", False)) for d, i in zip(dones, infos)])
        phi_next = np.where(failed, 0.0, -self.coef * e_next / self.scale)
        shaped = rew + self.gamma * phi_next - self._phi
        self._phi = -self.coef * np.array([i["energy"] for i in infos]) / self.scale
        return obs, shaped.astype(np.float32), dones, infos


N_PRIV = 15  # omega (3), u_h (3), u_f (3), fault flags (6)
#: layout of the privileged features. 2: u_h itself (a fraction in [0, 1]); 1: u_h / u_M (3.5e-7
#: for the paper's 0.7, a loss of effectiveness a teacher cannot tell from 0). A privileged run
#: records its layout in ``config.json["privileged_features"]``; a run without the record has 1.
PRIVILEGED_LAYOUT = 2
LAYOUTS = (1, 2)


def privileged_size(n_obs: int) -> int:
    """The size of a privileged observation (:class:`PrivilegedObs`) of an ``n_obs`` plain one."""
    return n_obs + N_PRIV + 3 * n_obs


def plain_size(frame: int) -> int:
    """The plain observation size of a privileged observation of ``frame`` values (the inverse
    of :func:`privileged_size`)."""
    n, rest = divmod(frame - N_PRIV, 4)
    if rest or n < 1:
        raise ValueError(f"frame={frame}; allowed: a privileged frame, 4 n + {N_PRIV} values for n >= 1")
    return n


def privileged_layout(config: dict) -> int:
    """The privileged-feature layout a run was trained with (1 where it is not recorded)."""
    layout = config.get("privileged_features", 1)
    if layout not in LAYOUTS:
        raise ValueError(f"privileged_features={layout!r} in a run's config.json; allowed: {LAYOUTS}")
    return int(layout)


def privileged_features(sim, layout: int = PRIVILEGED_LAYOUT) -> np.ndarray:
    """(n_envs, N_PRIV): omega, u_h (layout 1: u_h / u_M), u_f / u_M and the u_h, u_f fault flags
    of a Simulator."""
    scale = np.where(np.isfinite(sim.u_M) & (sim.u_M > 0), sim.u_M, 1.0)
    u_h = sim.fault_u_h if layout == 2 else sim.fault_u_h / scale
    return np.concatenate(
        [sim.omega, u_h, sim.fault_u_f / scale, sim.fault_active.reshape(sim.n_envs, 6)],
        axis=1,
    ).astype(np.float32)


def privileged_observation(obs: np.ndarray, features: np.ndarray, bound: float) -> np.ndarray:
    """(n, n_obs + N_PRIV + 3 n_obs): the observation, the privileged ``features`` (omega first) and
    omega_d * obs, clipped to +-``bound``."""
    outer = (features[:, :3, None] * obs[:, None, :]).reshape(len(obs), -1)
    return np.clip(np.concatenate([obs, features, outer], axis=1), -bound, bound).astype(np.float32)


class PrivilegedObs(VecEnvWrapper):
    """The observation plus what a teacher sees in training only: the control direction and the
    fault state (:func:`privileged_features`), and the products omega_d * obs (so that a change
    of direction is a linear change of the input). Sits directly on :class:`RiserSB3VecEnv`."""

    def __init__(self, venv: RiserSB3VecEnv, layout: int = PRIVILEGED_LAYOUT):
        from gymnasium import spaces

        if layout not in LAYOUTS:
            raise ValueError(f"layout={layout!r}; allowed: {LAYOUTS}")
        self.layout = layout
        n = venv.observation_space.shape[0]
        self.n_priv = privileged_size(n) - n
        b = float(np.max(venv.observation_space.high))
        space = spaces.Box(-b, b, (privileged_size(n),), np.float32)
        super().__init__(venv, observation_space=space)
        self._last = None

    def _features(self, obs: np.ndarray) -> np.ndarray:
        return privileged_observation(
            obs, privileged_features(self.venv.venv.sim, self.layout), self.observation_space.high[0]
        )

    def reset(self):
        obs = self._features(self.venv.reset())
        self._last = obs
        return obs

    def step_wait(self):
        obs, rew, dones, infos = self.venv.step_wait()
        prev = self._last
        aug = self._features(obs)
        for i in np.flatnonzero(dones):  # the finished episode's direction and faults: those of its last step
            t = np.asarray(infos[i]["terminal_observation"], np.float32)
            n = t.shape[0]
            infos[i]["terminal_observation"] = np.concatenate(
                [t, prev[i, n : n + N_PRIV], (prev[i, n : n + 3, None] * t[None, :]).ravel()]
            ).astype(np.float32)
        self._last = aug
        return aug, rew, dones, infos
