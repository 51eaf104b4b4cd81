"""An asymmetric actor-critic for PPO: the critic sees what a teacher sees, the actor does not.

In training the observation is the privileged one of :class:`agents.policy.vec_env.PrivilegedObs`
(each stacked frame: the plain observation, omega and the fault state, omega_d * observation).
:class:`AsymmetricActorCriticPolicy`'s value network takes all of it; its action network takes
only the plain observation of each frame (``actor_index``), selected inside the network, so the
actions do not depend on the privileged entries for any parameter value. The value only shapes
the advantages of training (Pinto et al., "Asymmetric Actor Critic for Image-Based Robot
Learning", 2018); the agent acts on the plain env, learning the direction from reward and its
observation history alone. :class:`agents.policy.agent.TrainedAgent` fills the privileged entries
with zeros, which the actor never reads.
"""

from __future__ import annotations

import torch as th
from stable_baselines3.common.policies import ActorCriticPolicy
from stable_baselines3.common.torch_layers import FlattenExtractor, MlpExtractor

from agents.policy.vec_env import plain_size

NAME = "AsymmetricActorCriticPolicy"  # its name in a YAML's ``policy`` and in config.json


def actor_index(frame: int, frame_stack: int) -> list[int]:
    """The indices of the plain observation in each of ``frame_stack`` privileged frames of
    ``frame`` values (a ``VecFrameStack`` observation, oldest frame first)."""
    n = plain_size(frame)
    return [f * frame + i for f in range(frame_stack) for i in range(n)]


def is_asymmetric(config: dict) -> bool:
    """Whether a run's ``config.json`` is one of :class:`AsymmetricActorCriticPolicy`."""
    return config.get("policy", {}).get("policy_class") == NAME


def check_saved_actor_index(config: dict) -> None:
    """Refuse a saved asymmetric run whose actor reads other entries than the plain observation
    of each frame (``config.json``: policy, frame_stack); a mismatch would give an agent that
    reads the zeros standing in for omega, silently."""
    if not is_asymmetric(config):
        return
    spec = config["policy"]
    stack = int(config.get("frame_stack", 1))
    n_in = int(spec["observation_space"]["shape"][0])
    saved = spec.get("kwargs", {}).get("actor_index")
    try:
        expected = actor_index(n_in // stack, stack) if n_in % stack == 0 else None
    except ValueError:
        expected = None
    if expected is None or saved != expected:
        raise ValueError(
            f"actor_index of the saved {NAME} does not match its observation ({n_in} values, "
            f"frame_stack={stack}); allowed: {expected!r}, the plain observation of each frame"
        )


class AsymmetricMlpExtractor(th.nn.Module):
    """SB3's ``MlpExtractor`` with the actor's network on ``features[:, actor_index]`` only."""

    def __init__(self, feature_dim: int, actor_index: list[int], net_arch, activation_fn, device):
        super().__init__()
        self.actor_index = list(actor_index)
        actor = MlpExtractor(len(self.actor_index), net_arch, activation_fn, device)
        critic = MlpExtractor(feature_dim, net_arch, activation_fn, device)
        self.policy_net, self.value_net = actor.policy_net, critic.value_net
        self.latent_dim_pi, self.latent_dim_vf = actor.latent_dim_pi, critic.latent_dim_vf
        self.register_buffer("_index", th.as_tensor(self.actor_index, dtype=th.long), persistent=False)

    def forward(self, features: th.Tensor) -> tuple[th.Tensor, th.Tensor]:
        return self.forward_actor(features), self.forward_critic(features)

    def forward_actor(self, features: th.Tensor) -> th.Tensor:
        return self.policy_net(features.index_select(1, self._index))

    def forward_critic(self, features: th.Tensor) -> th.Tensor:
        return self.value_net(features)


class AsymmetricActorCriticPolicy(ActorCriticPolicy):
    """SB3's ``MlpPolicy`` for PPO whose actor reads only ``actor_index`` of the (flat)
    observation (:func:`actor_index`), the critic all of it. Gaussian actions without gSDE."""

    def __init__(self, observation_space, action_space, lr_schedule, actor_index=None, **kwargs):
        n_in = int(observation_space.shape[0]) if len(observation_space.shape) == 1 else -1
        index = list(actor_index) if isinstance(actor_index, (list, tuple)) else None
        if (
            n_in < 1
            or not index
            or not all(type(i) is int and 0 <= i < n_in for i in index)
            or len(set(index)) != len(index)
        ):
            raise ValueError(
                f"actor_index={actor_index!r}; allowed: a non-empty list of distinct integer "
                f"indices into the flat observation, in [0, {n_in})"
            )
        if kwargs.get("use_sde"):
            raise ValueError(f"use_sde=True; allowed: False ({NAME} has Gaussian actions)")
        if kwargs.get("share_features_extractor") is False:
            raise ValueError(f"share_features_extractor=False; allowed: True ({NAME} shares the flat input)")
        extractor = kwargs.get("features_extractor_class", FlattenExtractor)
        if extractor is not FlattenExtractor:
            raise ValueError(
                f"features_extractor_class={getattr(extractor, '__name__', extractor)!r}; allowed: "
                f"FlattenExtractor ({NAME} selects the actor's entries of the flat observation)"
            )
        self.actor_index = index
        super().__init__(observation_space, action_space, lr_schedule, **kwargs)

    def _build_mlp_extractor(self) -> None:
        self.mlp_extractor = AsymmetricMlpExtractor(
            self.features_dim, self.actor_index, self.net_arch, self.activation_fn, self.device
        )

    def _get_constructor_parameters(self) -> dict:
        return {**super()._get_constructor_parameters(), "actor_index": self.actor_index}
