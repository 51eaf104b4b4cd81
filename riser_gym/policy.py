"""The controller interface: the :class:`Policy` protocol every controller of the benchmark follows
(SB3's ``predict``), and :class:`BatchedPolicy`, the one base that handles a single observation or
a batch and the episode starts, so a controller writes only what it does with a batch."""

from __future__ import annotations

from typing import Any, Protocol, runtime_checkable

import numpy as np


@runtime_checkable
class Policy(Protocol):
    """Anything the benchmark can run: a baseline, a trained agent, an SB3 model, your own class.

    ``predict`` takes one observation (n_obs,) or a batch (n, n_obs) and returns the action(s) in
    [-1, 1] (the same leading shape) and a recurrent state (or None); ``episode_start`` (n,) marks
    the envs whose episode starts with this observation. ``reset()`` forgets every episode.
    """

    def predict(self, obs, state: Any = None, episode_start=None, deterministic: bool = True): ...

    def reset(self) -> None: ...


class BatchedPolicy:
    """Base for controllers with per-env memory: ``predict`` converts the observation to a batch,
    tracks the batch size and the episode starts, and calls the subclass's hooks:

    * ``_begin(n)``: a batch of n envs starts (forget everything, allocate per-env state);
    * ``_act(batch, start, deterministic) -> actions (n, 3)``: ``start`` (n,) bool marks the envs
      whose episode starts now (all of them after ``_begin``).
    """

    #: dtype the observations are converted to
    obs_dtype = np.float64

    def reset(self, n_envs: int | None = None) -> None:
        """Forget every episode; with ``n_envs``, start a batch of that size now."""
        self._batch = None
        if n_envs is not None:
            self._batch = int(n_envs)
            self._begin(self._batch)

    def _begin(self, n: int) -> None:
        pass

    def _act(self, batch: np.ndarray, start: np.ndarray, deterministic: bool) -> np.ndarray:
        raise NotImplementedError

    def _check(self, batch: np.ndarray) -> None:
        """Raise ValueError for an observation this controller cannot use (override)."""

    def predict(self, obs, state=None, episode_start=None, deterministic=True):
        obs = np.asarray(obs, dtype=self.obs_dtype)
        single = obs.ndim == 1
        batch = obs.reshape(1, -1) if single else obs
        self._check(batch)
        n = batch.shape[0]
        if n != getattr(self, "_batch", None):
            self._batch = n
            self._begin(n)
            start = np.ones(n, bool)
        elif episode_start is None:
            start = np.zeros(n, bool)
        else:
            start = np.broadcast_to(np.asarray(episode_start, bool), (n,))
        action = self._act(batch, start, deterministic)
        return (action[0] if single else action), state
