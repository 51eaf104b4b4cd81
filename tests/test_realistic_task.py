"""The deepwater task (issue 34): station keeping, consistent vortex shedding, a current profile
with a heading, the static start and the engineering limits, each against a closed form."""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest

import riser_gym  # noqa: F401
from riser_gym.params import InvalidArgument, RiserParams
from riser_gym.presets import realistic

PRESET = realistic()


def string_top_offset(F, q, K, T_top, w_s, l):
    """Static top offset of a tensioned string (T(z) = T_top - w_s (l - z), bending neglected),
    clamped at z = 0, under a top force F, a uniform load q per length and a top spring K:
    T f' = C - q z, T(l) f'(l) = F - K f(l) (so C = F + q l - K f(l)), f(l) = C a - q b with
    a = int dz / T = ln(T_top / T_b) / w_s and b = int z dz / T = (l - T_b a) / w_s.
    Returns (f(l), C): C = T_b f'(0) is the shear at the bottom."""
    T_b = T_top - w_s * l
    a = math.log(T_top / T_b) / w_s
    b = (l - T_b * a) / w_s
    f_l = ((F + q * l) * a - q * b) / (1.0 + K * a)
    return f_l, F + q * l - K * f_l


def run(env, seconds, action=(0.0, 0.0, 0.0)):
    a = np.asarray(action, np.float32)
    info = None
    for _ in range(int(round(seconds / 0.06))):
        _, _, te, tr, info = env.step(a)
        assert not te, info
        if tr:
            break
    return info


def test_dp_gains_follow_vessel_mass_and_period():
    r = RiserParams(dp_period=100.0, dp_damping=0.7)
    w = 2 * math.pi / 100.0
    assert r.dp_gains() == pytest.approx((9.6e6 * w * w, 2 * 0.7 * 9.6e6 * w), rel=1e-15)
    assert RiserParams().dp_gains() == (0.0, 0.0)
    with pytest.raises(InvalidArgument, match=r"dp_period=0.5 is invalid; allowed: 0 \(no station keeping\)"):
        RiserParams(dp_period=0.5)
    with pytest.raises(InvalidArgument, match="dp_force_max=0.0 is invalid; allowed: a real number in"):
        RiserParams(dp_force_max=0.0)


def test_station_keeping_static_offset_matches_the_string_with_a_dp_spring():
    # a constant vessel force F, no current: the top settles where the riser's lateral stiffness
    # plus the DP spring K_p balance F (closed form of the tensioned string, EI made negligible)
    F = 1.0e5
    env = gym.make(
        "RiserVessel-v0",
        scenario="nominal~realistic",
        initial_shape="rest",
        distributed=False,
        Theta_fg_amp=0.0,
        Theta_h_amp=0.0,
        Theta_fg_mean=F,
        Theta_h_mean=0.0,
        dp_period=100.0,
        dp_lag=5.0,
        dp_force_max=1e6,
        EI=1e3,
        episode_seconds=900.0,
    )
    env.reset(seed=0)
    info = run(env, 900.0)
    K = RiserParams(dp_period=100.0).dp_gains()[0]
    f_l, _ = string_top_offset(F, 0.0, K, PRESET["T"], PRESET["w_s"], 1000.0)
    assert f_l == pytest.approx(2.525064, rel=1e-6)  # 2.5 m; without DP it would be 170 m
    assert info["top"][:2] == pytest.approx([f_l, f_l], rel=2e-3)
    assert info["dp_force"] == pytest.approx([-K * f_l] * 2, rel=2e-3)


def test_station_keeping_force_limit_and_lag():
    # the thrusters follow the limited PD command through the exact first-order lag of a held
    # command; the paper's plant has no DP force
    from riser_gym import layout as Y
    from riser_gym.physics.station import dp_start, dp_update

    riser = RiserParams(dp_period=100.0, dp_lag=5.0, dp_force_max=2e5)
    row = np.zeros(Y.N_PARAM)
    from riser_gym.params import ActuatorParams, LoadParams, NumericsParams, TaskSettings

    Y.pack_params(
        row, riser, LoadParams(), NumericsParams(), TaskSettings(), ActuatorParams(), (1, 1, 1), (1, 1, 1)
    )
    x = np.zeros((3, 21))
    v = np.zeros((3, 21))
    info = np.zeros(Y.N_INFO)
    dp_start(x, v, row, info)
    assert list(info[Y.info_slice("dp_force")]) == [0.0, 0.0]
    kp, kd = riser.dp_gains()
    x[0, 20], v[1, 20] = 1.0, 0.1  # command -K_p (f) and -K_d * 0.1 (g): within the limit
    a = math.exp(-0.06 / 5.0)
    f = dp_update(x, v, row, info)
    assert f == pytest.approx(((-kp) * (1 - a), (-kd * 0.1) * (1 - a)), rel=1e-12)
    x[0, 20], v[1, 20] = 100.0, 10.0  # commands beyond the limit
    for _ in range(5000):
        f = dp_update(x, v, row, info)
    assert f[0] == pytest.approx(-2e5, rel=1e-12) and f[1] == pytest.approx(-2e5, rel=1e-12)
    env = gym.make("RiserVessel-v0")
    _, info = env.reset(seed=0)
    assert np.all(info["dp_force"] == 0.0)
    _, _, _, _, info = env.step(np.ones(3, np.float32))
    assert np.all(info["dp_force"] == 0.0)
