"""A PPO policy that is equivariant to the sign of each control direction by its architecture.

The plant's symmetry (:mod:`agents.policy.sign_lift`): the gain omega_d and the command a_d reach
the vessel as their product (saturation and the quantizer are odd; only the bias fault breaks
it), so the plant with omega_d and commands a_d behaves as the plant with -omega_d and commands
-a_d, and its observation differs only in the sign of the past actions a_d it holds
(``include_action``). With omega_d drawn +1 or -1 alike, some best policy of the observation
history (a stochastic one, see below) is therefore equivariant under the group G = {+1, -1}^3
that multiplies the action entries of direction d in every stacked frame by s_d and the action
by s_d.

:class:`SignEquivariantPolicy` averages SB3's actor-critic MLP over G (the 8 sign patterns):
mean(o) = 1/8 sum_s s * mu(s.o) and value(o) = 1/8 sum_s V(s.o). So pi(s.o) = s * pi(o) and
V(s.o) = V(o) hold for every parameter value, from the first update on, up to rounding (the 8
terms are summed in another order; the Gaussian's standard deviation does not depend on the
observation); nothing about omega is given to it. A consequence: where the observation holds
no nonzero past action (an episode's start) every flip leaves it unchanged, so the mean action
is 0 there; the deterministic policy never leaves that state (it is the zero controller), only
the sampled one does. The observation normalisation must commute with the flips: training
keeps the running mean of the action entries at 0 (:class:`ZeroMeanAt`), so they are only
scaled. The policy learns from reward and observations alone, as the other end-to-end recipes.
"""

from __future__ import annotations

import itertools

import numpy as np
import torch as th
from stable_baselines3.common.distributions import DiagGaussianDistribution
from stable_baselines3.common.policies import ActorCriticPolicy
from stable_baselines3.common.running_mean_std import RunningMeanStd

from riser_gym.observation import N_ACTION

#: the group's elements: the 8 sign patterns over the directions (f, g, h)
SIGNS = np.array(list(itertools.product((1.0, -1.0), repeat=N_ACTION)), np.float32)


def flip_index(frame_size: int, frame_stack: int) -> list[list[int]]:
    """For each direction, the indices of its past action in a ``VecFrameStack`` observation of
    ``frame_stack`` frames of ``frame_size`` values, each ending with the last action."""
    if frame_size <= N_ACTION:
        raise ValueError(f"frame_size={frame_size}; allowed: more than the {N_ACTION} action values")
    return [[f * frame_size + frame_size - N_ACTION + d for f in range(frame_stack)] for d in range(N_ACTION)]


def check_saved_flip_index(config: dict) -> None:
    """Refuse a saved run whose ``SignEquivariantPolicy`` flips other observation entries than the
    past actions of its env's observation layout (``config.json``: policy, frame_stack,
    env_kwargs); a mismatch would give a policy that is not equivariant, silently."""
    spec = config.get("policy", {})
    if spec.get("policy_class") != "SignEquivariantPolicy":
        return
    acts = config.get("env_kwargs", {}).get("include_action")
    if not acts:
        raise ValueError(
            f"a SignEquivariantPolicy run with include_action={acts!r} in its env_kwargs; allowed: "
            "include_action=True (the policy flips the past actions in the observation)"
        )
    stack = int(config.get("frame_stack", 1))
    n_obs = int(np.prod(spec["observation_space"]["shape"]))
    expected = flip_index(n_obs // stack, stack) if n_obs % stack == 0 else None
    saved = spec.get("kwargs", {}).get("flip_index")
    if saved != expected:
        raise ValueError(
            f"flip_index={saved!r} of the saved SignEquivariantPolicy does not match its "
            f"observation ({n_obs} values, frame_stack={stack}); allowed: {expected!r}, the past "
            "actions of each frame"
        )


def _lists(x) -> bool:
    return isinstance(x, (list, tuple)) and all(isinstance(ix, (list, tuple)) for ix in x)


class SignEquivariantPolicy(ActorCriticPolicy):
    """SB3's ``MlpPolicy`` for PPO averaged over the sign flips of the directions (module doc).

    ``flip_index[d]``: the observation indices that change sign with direction d (its past
    actions, :func:`flip_index`). Gaussian actions without gSDE only.
    """

    def __init__(self, observation_space, action_space, lr_schedule, flip_index=None, **kwargs):
        n_obs, n_act = int(np.prod(observation_space.shape)), int(np.prod(action_space.shape))
        flat = [i for ix in flip_index for i in ix] if _lists(flip_index) else None
        if (
            flat is None
            or n_act != N_ACTION
            or len(flip_index) != n_act
            or not all(flip_index)
            or not all(type(i) is int and 0 <= i < n_obs for i in flat)
            or len(set(flat)) != len(flat)
        ):
            raise ValueError(
                f"flip_index={flip_index!r} for {n_act} actions; allowed: {N_ACTION} actions and "
                f"{N_ACTION} non-empty lists of distinct integer observation indices in [0, {n_obs})"
            )
        index = [list(ix) for ix in flip_index]
        if kwargs.get("use_sde"):
            raise ValueError("use_sde=True; allowed: False (SignEquivariantPolicy has Gaussian actions)")
        if not np.allclose(action_space.low, -action_space.high):
            raise ValueError(f"action_space {action_space}; allowed: bounds symmetric about 0")
        self.flip_index = index
        super().__init__(observation_space, action_space, lr_schedule, **kwargs)
        obs_signs = np.ones((len(SIGNS), n_obs), np.float32)
        for g, s in enumerate(SIGNS):
            for d, ix in enumerate(index):
                obs_signs[g, ix] = s[d]
        self.register_buffer("obs_signs", th.as_tensor(obs_signs), persistent=False)
        self.register_buffer("act_signs", th.as_tensor(SIGNS), persistent=False)

    def _get_constructor_parameters(self) -> dict:
        return {**super()._get_constructor_parameters(), "flip_index": self.flip_index}

    def _mean_and_value(self, obs: th.Tensor) -> tuple[th.Tensor, th.Tensor]:
        """The action mean and the value of ``obs`` (batch, n_obs), averaged over the group."""
        n = obs.shape[0]
        orbit = (obs.float().reshape(1, n, -1) * self.obs_signs[:, None, :]).reshape(len(SIGNS) * n, -1)
        features = self.extract_features(orbit)
        if self.share_features_extractor:
            latent_pi, latent_vf = self.mlp_extractor(features)
        else:
            latent_pi = self.mlp_extractor.forward_actor(features[0])
            latent_vf = self.mlp_extractor.forward_critic(features[1])
        mean = self.action_net(latent_pi).reshape(len(SIGNS), n, -1) * self.act_signs[:, None, :]
        value = self.value_net(latent_vf).reshape(len(SIGNS), n, 1)
        return mean.mean(0), value.mean(0)

    def _distribution(self, mean: th.Tensor):
        if not isinstance(self.action_dist, DiagGaussianDistribution):
            raise TypeError(
                f"{type(self.action_dist).__name__}: SignEquivariantPolicy needs Gaussian actions"
            )
        return self.action_dist.proba_distribution(mean, self.log_std)

    def forward(self, obs: th.Tensor, deterministic: bool = False):
        mean, values = self._mean_and_value(obs)
        distribution = self._distribution(mean)
        actions = distribution.get_actions(deterministic=deterministic)
        log_prob = distribution.log_prob(actions)
        return actions.reshape((-1, *self.action_space.shape)), values, log_prob

    def evaluate_actions(self, obs: th.Tensor, actions: th.Tensor):
        mean, values = self._mean_and_value(obs)
        distribution = self._distribution(mean)
        return values, distribution.log_prob(actions), distribution.entropy()

    def get_distribution(self, obs: th.Tensor):
        return self._distribution(self._mean_and_value(obs)[0])

    def predict_values(self, obs: th.Tensor) -> th.Tensor:
        return self._mean_and_value(obs)[1]


class ZeroMeanAt(RunningMeanStd):
    """A ``RunningMeanStd`` whose mean stays 0 at ``index``: those entries are only scaled by the
    normalisation, which then commutes with their sign flips."""

    def __init__(self, rms: RunningMeanStd, index):
        super().__init__(shape=np.shape(rms.mean))
        self.mean, self.var = np.array(rms.mean, np.float64), np.array(rms.var, np.float64)
        self.count = float(rms.count)
        self.index = np.asarray(index, int).ravel()
        self.mean[self.index] = 0.0

    def update_from_moments(self, batch_mean, batch_var, batch_count) -> None:
        super().update_from_moments(batch_mean, batch_var, batch_count)
        self.mean[self.index] = 0.0

    def copy(self) -> ZeroMeanAt:
        return ZeroMeanAt(self, self.index)


def pin_action_means(vn, index) -> None:
    """Keep the running observation mean of the ``VecNormalize`` ``vn`` at 0 at ``index``."""
    vn.obs_rms = ZeroMeanAt(vn.obs_rms, index)
