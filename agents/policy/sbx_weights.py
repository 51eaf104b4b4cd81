"""An SBX (JAX) SAC's weights in SB3's torch ``SACPolicy``: the saved agent needs neither JAX nor SBX.

The layers are the same (ReLU, log std clipped to [-20, 2], tanh squash); :func:`torch_policy`
copies the actor's, the critics' and the target critics' kernels and biases.
"""

from __future__ import annotations

import numpy as np


def is_sbx(model) -> bool:
    return type(model).__module__.startswith("sbx.")


def _linear(layer, dense: dict, index: int | None = None) -> None:
    import torch

    k, b = np.asarray(dense["kernel"]), np.asarray(dense["bias"])
    if index is not None:
        k, b = k[index], b[index]
    with torch.no_grad():
        layer.weight.copy_(torch.as_tensor(k.T.copy()))
        layer.bias.copy_(torch.as_tensor(b.copy()))


def _dense_layers(params: dict) -> list[dict]:
    return [params[f"Dense_{i}"] for i in range(len(params))]


def torch_policy(model):
    """SB3's torch ``SACPolicy`` holding the weights of the SBX SAC ``model`` (actor, critics and
    target critics); in eval mode, on the CPU."""
    from stable_baselines3.sac.policies import SACPolicy

    pol = model.policy
    pi, qf = list(pol.net_arch_pi), list(pol.net_arch_qf)
    net_arch = pi if pi == qf else {"pi": pi, "qf": qf}
    tp = SACPolicy(
        model.observation_space, model.action_space, lr_schedule=lambda _: 0.0, net_arch=net_arch,
        n_critics=pol.n_critics,
    )  # fmt: skip
    actor = _dense_layers(pol.actor_state.params["params"])
    hidden = [m for m in tp.actor.latent_pi if hasattr(m, "weight")]
    for layer, dense in zip([*hidden, tp.actor.mu, tp.actor.log_std], actor, strict=True):
        _linear(layer, dense)
    for critic, params in (
        (tp.critic, pol.qf_state.params),
        (tp.critic_target, pol.qf_state.target_params),
    ):
        dense = _dense_layers(params["params"]["VmapContinuousCritic_0"])
        for i, q in enumerate(critic.q_networks):
            layers = [m for m in q if hasattr(m, "weight")]
            for layer, d in zip(layers, dense, strict=True):
                _linear(layer, d, i)
    tp.set_training_mode(False)
    return tp
