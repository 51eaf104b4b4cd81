"""A learned controller for the unknown control direction: sign-equivariant lift + learned sign estimator.

The plant is symmetric in the control direction: the force reaching the vessel under gain
omega_d and command a_d equals the force under +1 and command omega_d a_d (saturation and the
hysteresis quantizer are odd, u_h scales), except for the bias fault u_f, whose sign the gain
flips too (100 N in the paper scenario, 5e-5 u_M; with u_f = 0 the two trajectories are
bitwise equal, ``tests/test_sign_adaptive.py``). So a policy trained with the direction known
(``ppo_known``, omega = +1) controls any direction s once its commands are multiplied by s and
the actions in its observation (``include_action``) are multiplied by s too. The riser is also
symmetric in f and g (same loads and stiffness in both transverse directions), and the shipped
known-direction policy controls f better than g (0.17 m vs 0.50 m RMS), so with ``mirror_fg``
the g command is the policy's f command for the f/g-swapped observation (a second frame stack).

What is left is to know s. The estimator (:func:`make_estimator`) learns it from the recent
history of the observations (12 boundary values and the last action): for each transition of
the last ``window`` steps a shared MLP embeds (obs_{t-1}, obs_t - obs_{t-1}, a_{t-1}), the
embeddings are averaged over the window and an MLP gives one logit per direction for
omega_d = +1. It is trained by supervised learning with DAgger (Ross et al. 2011): rollouts of
the lifted policy driven by the current estimate (plus random wrong-sign segments), labelled
with the true omega, aggregated over iterations. Only the paper scenario is used for training
(seeds from 10_000 on, disjoint from the benchmark's); flips of omega in time (``sign_flip``)
are not in the training data. This is the adaptation-module idea of RMA (Kumar et al. 2021)
applied to the sign of the control gain.

With a privileged teacher as the base (a run of ``privileged: true``,
:class:`agents.policy.vec_env.PrivilegedObs`) there is no lift: the estimate takes omega's place in
the teacher's input (omega, the fault features, omega_d * obs), so the teacher's own learned use
of omega acts on the estimate. That is RMA's second phase, the adaptation module regressing the
privileged variable the teacher was trained with. The fault features are fed as their values at
reset of the teacher's training env; this is allowed only for teachers trained on ``paper``,
where they are the same at every step of every episode, so omega is the one privileged variable
the teacher ever saw vary.

    riser-gym train-sign --out runs/sign_adaptive   # agents.training.sign_estimator
"""

from __future__ import annotations

import os
import pickle
from pathlib import Path

import numpy as np

from agents.policy.agent import TrainedAgent, agent_name, is_path, model_dir
from agents.policy.serialization import check_tensors
from riser_gym import observation
from riser_gym.policy import BatchedPolicy

N_OBS = observation.N_BOUNDARY  # boundary observation; the env's obs[12:15] is the last clipped action
# the observation with f and g exchanged (boundary values, then the action)
_SWAP_FG = observation.swap_fg(include_action=True)


def _torch():
    import torch

    return torch


def make_estimator(hidden: int = 64):
    """Transition embedding (27 -> hidden -> hidden, ReLU), mean over the window, MLP -> 3 logits."""
    torch = _torch()
    nn = torch.nn

    class SignEstimator(nn.Module):
        def __init__(self):
            super().__init__()
            self.embed = nn.Sequential(
                nn.Linear(2 * N_OBS + 3, hidden), nn.ReLU(), nn.Linear(hidden, hidden), nn.ReLU()
            )
            self.head = nn.Sequential(nn.Linear(hidden, hidden), nn.ReLU(), nn.Linear(hidden, 3))
            self.register_buffer("mean", torch.zeros(2 * N_OBS + 3))
            self.register_buffer("std", torch.ones(2 * N_OBS + 3))

        def forward(self, trans, valid):
            """trans (n, window, 27) transitions, valid (n, window) mask -> logits (n, 3)."""
            return self.pool(self.embedding(trans), valid)

        def embedding(self, trans):
            """The embedding of each transition (..., 27) -> (..., hidden)."""
            return self.embed((trans - self.mean) / self.std)

        def pool(self, h, valid):
            """Logits (n, 3) from the embeddings h (n, window, hidden) and the mask (n, window)."""
            w = valid.unsqueeze(-1).to(h.dtype)
            pooled = (h * w).sum(1) / w.sum(1).clamp(min=1.0)
            return self.head(pooled)

    return SignEstimator()


def transitions(prev_obs: np.ndarray, obs: np.ndarray) -> np.ndarray:
    """(n, 27): boundary obs before a step, its change over the step (standardised separately:
    the change is what the action moves) and the action of the step (obs[12:15])."""
    return np.concatenate(
        [prev_obs[:, :N_OBS], obs[:, :N_OBS] - prev_obs[:, :N_OBS], obs[:, N_OBS : N_OBS + 3]], axis=1
    )


def resolve_ref(folder: str | Path, ref: str) -> str:
    """A sign agent's ``base``/``estimator`` entry: a shipped name, or a path; a relative path names
    a folder beside ``folder`` (``../ppo_known_seed1``) if there is one, else is taken from the
    working directory (a run trained with ``--base runs/...``)."""
    if is_path(ref) and not Path(ref).expanduser().is_absolute() and (Path(folder) / ref).is_dir():
        return os.path.normpath(Path(folder) / ref)
    return ref


#: the most envs one ``predict`` of a sign-adaptive agent is sized for (its window buffer)
MAX_BATCH = 1024


def check_estimator_size(config: dict, where) -> tuple[int, int]:
    """``(window, hidden)`` of a sign estimator's config, bounded before anything is allocated:
    the window buffer (``window`` x 27 transitions x ``hidden`` embeddings, 4 bytes each, for
    :data:`MAX_BATCH` envs) and the MLP (3 x ``hidden``^2 weights, 16 bytes each) within half the
    machine's memory (:func:`agents.policy.limits.memory_budget`)."""
    from agents.policy.limits import check_count, memory_budget

    budget = memory_budget()
    rule = "half the machine's memory for the estimator's MLP"
    hidden = check_count(f"{where}: hidden", config.get("hidden"), 1, max(1, int((budget / 48) ** 0.5)), rule)
    rule = f"half the machine's memory for the window buffer of {MAX_BATCH} envs"
    window = check_count(
        f"{where}: window", config.get("window"), 1, max(1, budget // (4 * MAX_BATCH * (27 + hidden))), rule
    )
    return window, hidden


class SignAdaptiveAgent(BatchedPolicy):
    """The lifted known-direction policy driven by the learned sign estimate (``predict``/``reset``).

    ``sign_override``, when set, maps the estimate (n, 3) to the signs used instead (exploration
    while collecting data). ``last_estimate`` and ``last_sign`` hold those of the last ``predict``.
    """

    def __init__(self, run: str | Path = "ppo_sign", trust_pickle: bool = False):
        torch = _torch()
        self.run = model_dir(run)
        from agents.policy.serialization import read_config, read_file

        self.config = read_config(self.run)
        self.window, hidden = check_estimator_size(self.config, self.run)
        self.base = TrainedAgent(resolve_ref(self.run, self.config["base"]), trust_pickle=trust_pickle)
        self.estimator = make_estimator(hidden)
        source = (
            model_dir(resolve_ref(self.run, self.config["estimator"]))
            if "estimator" in self.config
            else self.run
        )
        import io

        try:
            state = torch.load(
                io.BytesIO(read_file(source / "estimator.pt")), map_location="cpu", weights_only=True
            )
        except (RuntimeError, EOFError, pickle.UnpicklingError) as e:  # weights_only refuses code
            raise ValueError(f"{source / 'estimator.pt'} is not a tensor file ({type(e).__name__})") from None
        if not isinstance(state, dict) or not all(isinstance(v, torch.Tensor) for v in state.values()):
            raise ValueError(f"{source / 'estimator.pt'} holds no state dict of tensors")
        check_tensors(self.estimator, state, str(source / "estimator.pt"))
        self.estimator.load_state_dict(state)
        self.estimator.eval()
        self.env_kwargs = dict(self.base.env_kwargs)
        self.env_kwargs.pop("omega", None)
        self.name = agent_name(self.base.config, "_sign")  # sac_sign, sac_sign_sbx
        self.sign_override = None
        self.privileged = bool(self.base.config.get("privileged", False))
        self.mirror = bool(self.config.get("mirror_fg", False)) and not self.privileged
        if self.privileged:
            from agents.policy.vec_env import privileged_observation

            self._features, self._bound = teacher_features(self.base.config)
            self._observe = privileged_observation
        self.reset()

    obs_dtype = np.float32

    def reset(self, n_envs: int | None = None):
        self.base.reset()
        self.last_estimate = self.last_sign = None
        super().reset(n_envs)

    def _check(self, batch):
        if batch.shape[1] != N_OBS + 3:
            raise ValueError(
                f"observation has {batch.shape[1]} values; this agent needs the boundary "
                "observation with include_action=True (15 values)"
            )

    #: embed each transition once and keep the embeddings of the window (set by fixed-order
    #: inference, :mod:`agents.policy.fixed_order`, where a row's embedding does not depend on the
    #: batch it is computed in, so this gives the window's recomputation bit for bit)
    incremental = False

    def _begin(self, n: int):
        self._trans = np.zeros((n, self.window, 2 * N_OBS + 3), np.float32)
        self._count = np.zeros(n, np.int64)
        self._prev = None
        self._emb = None

    def _embed(self, trans: np.ndarray) -> np.ndarray:
        torch = _torch()
        with torch.no_grad():
            return self.estimator.embedding(torch.from_numpy(np.ascontiguousarray(trans))).numpy()

    def _update_embeddings(self, start, moved):
        """The window's embeddings after :meth:`_act` changed ``_trans`` (incremental mode)."""
        if self._emb is None or start.any():
            zero = self._embed(np.zeros((1, self._trans.shape[2]), np.float32))[0]
            if self._emb is None:
                self._emb = np.broadcast_to(zero, (*self._trans.shape[:2], zero.size)).copy()
            self._emb[start] = zero
        if moved.any():
            self._emb[moved, :-1] = self._emb[moved, 1:]
            self._emb[moved, -1] = self._embed(self._trans[moved, -1])

    def estimate(self) -> np.ndarray:
        """Sign estimate (n, 3) in {-1, +1} from the current history (+1 with no history)."""
        torch = _torch()
        k = np.minimum(self._count, self.window)
        valid = np.arange(self.window)[None, :] >= (self.window - k)[:, None]
        with torch.no_grad():
            if self.incremental and self._emb is not None:
                logits = self.estimator.pool(torch.from_numpy(self._emb), torch.from_numpy(valid)).numpy()
            else:
                logits = self.estimator(torch.from_numpy(self._trans), torch.from_numpy(valid)).numpy()
        return np.where((logits >= 0.0) | (k == 0)[:, None], 1.0, -1.0).astype(np.float32)

    def _act(self, batch, start, deterministic):
        n = batch.shape[0]
        self._trans[start] = 0.0
        self._count[start] = 0
        moved = ~start  # none on the first call, so self._prev exists when used
        if moved.any():
            self._trans[moved, :-1] = self._trans[moved, 1:]
            self._trans[moved, -1] = transitions(self._prev[moved], batch[moved])
            self._count[moved] += 1
        if self.incremental:
            self._update_embeddings(start, moved)
        self._prev = batch.copy()
        est = self.estimate()
        s = est if self.sign_override is None else np.asarray(self.sign_override(est), np.float32)
        self.last_estimate, self.last_sign = est, s
        if self.privileged:  # the estimate in omega's place in the teacher's input; no lift
            features = np.repeat(self._features[None], n, axis=0)
            features[:, :3] = s
            aug = self._observe(batch, features, self._bound)
            a, _ = self.base.predict(aug, episode_start=start, deterministic=deterministic)
            return np.asarray(a, np.float32).reshape(n, 3)
        lifted = batch.copy()
        lifted[:, N_OBS : N_OBS + 3] *= s  # the action the plant "saw", in the omega = +1 frame
        if self.mirror:  # g from the f channel of the f/g-swapped observation (second stack)
            both = np.concatenate([lifted, lifted[:, _SWAP_FG]])
            a2, _ = self.base.predict(
                both, episode_start=np.concatenate([start, start]), deterministic=deterministic
            )
            a2 = np.asarray(a2, np.float32)
            a = np.stack([a2[:n, 0], a2[n:, 0], a2[:n, 2]], axis=1)
        else:
            a, _ = self.base.predict(lifted, episode_start=start, deterministic=deterministic)
        return np.asarray(a, np.float32).reshape(n, 3) * s


def teacher_features(config: dict) -> tuple[np.ndarray, float]:
    """The privileged features (:func:`agents.policy.vec_env.privileged_features`) at reset of a
    privileged teacher's training env, and its observation bound; refused unless that env is plain
    ``paper``, where the fault features never change."""
    from agents.policy.vec_env import RiserSB3VecEnv, privileged_features, privileged_layout

    ekw = dict(config["env_kwargs"])
    if ekw.get("scenario") != "paper" or not set(ekw) <= {"scenario", "include_action", "episode_seconds"}:
        raise ValueError(
            f"base: a privileged teacher trained with env_kwargs={ekw!r}; allowed: one trained on "
            "scenario 'paper' with no other setting but include_action and episode_seconds (its "
            "fault features never change, so omega is the one to estimate)"
        )
    venv = RiserSB3VecEnv(1, **ekw)
    venv.seed(0)
    venv.reset()
    features = privileged_features(venv.venv.sim, privileged_layout(config))[0].copy()
    bound = float(np.max(venv.observation_space.high))
    venv.close()
    return features, bound


# ---- training (DAgger) ------------------------------------------------------------------------
