"""Reference controllers verified inside the env."""

import gymnasium as gym
import numpy as np
import pytest

import riser_gym  # noqa: F401
from baselines.controllers import (
    FTC_PARAMS,
    AdaptiveFTC,
    BoundaryPD,
    NussbaumOverflow,
    PlantInfo,
    ZeroControl,
    nussbaum,
)
from riser_gym.metrics import episode_metrics, rollout


def env_for(omega, **kw):
    return gym.make("RiserVessel-v0", scenario="paper", omega=omega, **kw)


def test_policy_interface_single_and_batched():
    obs = np.zeros(12, np.float32)
    for c in (ZeroControl(), BoundaryPD(), AdaptiveFTC()):
        a, state = c.predict(obs)
        assert a.shape == (3,) and a.dtype == np.float32 and state is None
        a, _ = c.predict(np.zeros((4, 15)), episode_start=np.ones(4, bool))
        assert a.shape == (4, 3)


def test_controller_sees_only_the_observation():
    # identical observations give identical actions whatever the hidden omega / faults are
    c1, c2 = AdaptiveFTC(), AdaptiveFTC()
    e1, e2 = env_for((1, 1, 1)), env_for((-1, -1, -1), u_h=0.2)
    o1, _ = e1.reset(seed=0)
    o2, _ = e2.reset(seed=0)
    assert np.array_equal(o1, o2)
    assert np.array_equal(c1.predict(o1)[0], c2.predict(o2)[0])


def test_table1_gain_overflows_within_seconds():
    env = env_for((1, 1, 1))
    c = AdaptiveFTC(PlantInfo.from_env(env), "table1")
    with pytest.raises(NussbaumOverflow, match="overflows") as e:
        rollout(c, env, seed=0)
    assert c.t.max() < 5.0
    assert "k =" in str(e.value)


def test_nussbaum_safeguard_keeps_gain_finite_and_signed():
    k = np.array([0.0, 2.0, 800.0, 802.0])
    n = nussbaum(k, k_cap=12.0)
    assert np.all(np.isfinite(n))
    assert n[0] == 1.0 and n[1] < 0 and abs(n[2]) == pytest.approx(np.exp(12.0))
    assert np.sign(n[2]) == -np.sign(n[3])  # the sign search continues past the cap


def test_d_hat_update_is_stable_for_stiff_leakage():
    g = FTC_PARAMS["tuned"]
    from dataclasses import replace

    c = AdaptiveFTC(params=replace(g, kappa=(1e6, 1e6, 1e6)))  # kappa sigma dt = 6e4 >> 2
    obs = np.zeros(12)
    obs[2] = 0.5  # velocity
    for _ in range(200):
        c.predict(obs)
    assert np.all(np.isfinite(c.D)) and np.all(np.abs(c.D) < 10.0)


@pytest.fixture(scope="module")
def zero_runs():
    return {om: episode_metrics(rollout(ZeroControl(), env_for((om,) * 3), seed=0)) for om in (1, -1)}


@pytest.mark.parametrize("om", [1, -1])
def test_tuned_ftc_suppresses_vibration_inside_the_bounds(om, zero_runs):
    env = env_for((om,) * 3)
    c = AdaptiveFTC(PlantInfo.from_env(env), "tuned")
    tr = rollout(c, env, seed=0)
    m, z = episode_metrics(tr), zero_runs[om]
    assert not tr.terminated
    assert np.abs(tr.u_saturated).max() <= 2e6 and np.abs(tr.u_command).max() <= 2e6
    for d in "fg":  # vibration about the mean deflection, t in [100, 200] s
        assert m[f"vib_rms_{d}"] <= 0.2 * z[f"vib_rms_{d}"]


@pytest.mark.parametrize("om", [1, -1])
def test_tuned_ftc_cuts_total_rms_by_80_percent(om, zero_runs):
    env = env_for((om,) * 3)
    m = episode_metrics(rollout(AdaptiveFTC(PlantInfo.from_env(env), "tuned"), env, seed=0))
    for d in "fg":
        assert m[f"rms_{d}"] <= 0.2 * zero_runs[om][f"rms_{d}"]


def test_boundary_pd_exceeds_the_saturation_bound():
    env = env_for((1, 1, 1))
    tr = rollout(BoundaryPD(PlantInfo.from_env(env)), env, seed=0)
    assert np.abs(tr.u_desired).max() > 2e6  # commands as issued (the env clips the action)
    assert np.abs(tr.u_command).max() <= 2e6
    assert np.abs(tr.u_saturated).max() <= 2e6


def test_ftc_realistic_is_a_named_baseline_with_its_own_label_and_colour():
    from agents.bench.registry import DEFAULT_CONTROLLERS, LABELS
    from baselines.controllers import BASELINE_NAMES, make_controller
    from baselines.figures import CONTROLLER_COLORS

    assert "ftc-realistic" in BASELINE_NAMES and "ftc-realistic" in DEFAULT_CONTROLLERS
    assert make_controller("ftc-realistic").gains == FTC_PARAMS["realistic"]
    assert make_controller("ftc").gains == FTC_PARAMS["tuned"]  # the paper's design stays the default
    assert LABELS["ftc-realistic"] != LABELS["ftc"]
    assert CONTROLLER_COLORS["ftc-realistic"] not in {
        CONTROLLER_COLORS["ftc"],
        CONTROLLER_COLORS["ftc-table1"],
    }


def test_the_design_bound_caps_the_command_and_none_keeps_the_plants():
    from dataclasses import replace

    rng = np.random.default_rng(0)
    obs = rng.uniform(-1, 1, (50, 12)).astype(np.float32)
    tuned = FTC_PARAMS["tuned"]
    ref = AdaptiveFTC(PlantInfo(), tuned)
    same = AdaptiveFTC(PlantInfo(), replace(tuned, u_M=PlantInfo().u_M))
    capped = AdaptiveFTC(PlantInfo(), replace(tuned, u_M=(8e5, 8e5, 1e4)))
    for c in (ref, same, capped):
        c.reset()
        c.predict(obs)
    a = ref.predict(obs)[0]
    assert np.array_equal(same.predict(obs)[0], a)  # u_M=None is the plant's bound, bit for bit
    capped.predict(obs)
    u = capped.last_command
    assert np.all(np.abs(u[:, :2]) <= 8e5) and np.all(np.abs(u[:, 2]) <= 1e4)
    assert np.abs(ref.last_command[:, 2]).max() > 1e5  # the paper's design does command more
