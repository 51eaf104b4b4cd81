"""Gymnasium conformance, scenarios, bad input, determinism of RiserVessel-v0."""

import pickle
import subprocess
import sys
import warnings

import gymnasium as gym
import numpy as np
import pytest

import riser_gym
from riser_gym.env import RiserVesselEnv
from riser_gym.scenarios import SCENARIOS


def test_registered_with_time_limit():
    env = gym.make("RiserVessel-v0")
    assert env.spec.max_episode_steps == 3333
    env.reset(seed=0)
    n = 0
    while True:
        _, _, term, trunc, info = env.step(np.zeros(3, np.float32))
        n += 1
        if term or trunc:
            break
    assert trunc and not term and n == 3333 and info["t"] == pytest.approx(199.98)
    short = gym.make("RiserVessel-v0", episode_seconds=3.0)
    assert short.spec.max_episode_steps == 50


def test_a_longer_time_limit_is_refused_at_the_first_reset_a_shorter_one_honoured():
    """gym.make(..., max_episode_steps=K) adds a TimeLimit the env would outrun silently if K were
    longer than its own episode; the first reset refuses it, naming the episode_seconds to pass."""
    from riser_gym.errors import InvalidArgument

    env = gym.make("RiserVessel-v0", max_episode_steps=5000)
    with pytest.raises(InvalidArgument, match=r"max_episode_steps=5000 .*episode_seconds=300 for 5000"):
        env.reset(seed=0)
    with pytest.raises(InvalidArgument, match="max_episode_steps=5000"):  # every reset, until fixed
        env.reset(seed=0)
    env = gym.make("RiserVessel-v0", max_episode_steps=50, episode_seconds=60.0)
    env.reset(seed=0)
    n, trunc = 0, False
    while not trunc:
        *_, trunc, _ = env.step(np.zeros(3, np.float32))
        n += 1
    assert n == 50  # the shorter limit is Gymnasium's TimeLimit, honoured
    env = gym.make("RiserVessel-v0", max_episode_steps=5000, episode_seconds=300.0)
    env.reset(seed=0)  # the env's own episode is as long: accepted
    assert env.spec.max_episode_steps == 5000


def test_make_without_import_in_fresh_process():
    code = (
        "import gymnasium as gym, sys; env = gym.make('riser_gym:RiserVessel-v0'); env.reset(seed=0);"
        "env.step(env.action_space.sample()); sys.exit(1 if 'torch' in sys.modules else 0)"
    )
    subprocess.run([sys.executable, "-c", code], check=True)


def test_import_does_not_import_torch():
    code = "import sys, riser_gym; sys.exit(1 if 'torch' in sys.modules else 0)"
    subprocess.run([sys.executable, "-c", code], check=True)


@pytest.mark.parametrize("observation", ["boundary", "full"])
def test_gymnasium_check_env_no_warnings(observation):
    from gymnasium.utils.env_checker import check_env

    env = RiserVesselEnv(observation=observation)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(env, skip_render_check=True)


def test_sb3_check_env():
    pytest.importorskip("stable_baselines3")
    from stable_baselines3.common.env_checker import check_env

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(RiserVesselEnv(), warn=True)


def rollout(env, seed, n, actions_seed=1):
    rng = np.random.default_rng(actions_seed)
    obs, _ = env.reset(seed=seed)
    out = [obs]
    for _ in range(n):
        o, r, te, tr, info = env.step(rng.uniform(-1, 1, 3).astype(np.float32))
        out.append(np.concatenate([o, [r, info["energy"]]]))
    return np.concatenate(out)


def test_same_seed_same_trajectory_bitwise():
    kw = dict(scenario="paper", randomize=True)
    a = rollout(gym.make("RiserVessel-v0", **kw), 7, 300)
    b = rollout(gym.make("RiserVessel-v0", **kw), 7, 300)
    c = rollout(gym.make("RiserVessel-v0", **kw), 8, 300)
    assert np.array_equal(a, b)
    assert not np.array_equal(a, c)


def test_omega_sign_drawn_from_seed_in_paper_scenario():
    env = gym.make("RiserVessel-v0")
    signs = set()
    for s in range(12):
        env.reset(seed=s)
        signs.add(tuple(env.unwrapped.episode_params["omega"]))
    assert len(signs) > 2
    env = gym.make("RiserVessel-v0", omega=(-1, 1, 1))
    env.reset(seed=3)
    assert env.unwrapped.episode_params["omega"] == (-1.0, 1.0, 1.0)


@pytest.mark.parametrize("scenario", sorted(SCENARIOS))
def test_every_scenario_runs_a_full_episode(scenario):
    env = gym.make("RiserVessel-v0", scenario=scenario)
    env.action_space.seed(0)
    obs, info = env.reset(seed=0)
    assert env.observation_space.contains(obs)
    steps = 0
    while True:
        obs, r, te, tr, info = env.step(env.action_space.sample())
        steps += 1
        assert env.observation_space.contains(obs) and np.isfinite(r)
        assert np.isfinite(info["energy"]) and np.all(np.isfinite(info["u_applied"]))
        if te or tr:
            break
    assert tr and not te and steps == 3333


STANDARD_INFO = {
    "t",
    "energy",
    "top",
    "max_deflection",
    "u_command",
    "u_applied",
    "quantizer_events",
    "fault_u_h",
    "fault_u_f",
    "omega",
    "reward_riser",
    "reward_top",
    "reward_effort",
    "dp_force",
    "angle_top",
    "angle_bottom",
    "tension_min",
    "stress_ratio",
    "stroke",
    "offset_pct",
    "limit",
    "reward_angle_mean",
    "reward_angle_peak",
    "diverged",
    "unsafe",
}


def test_info_levels_standard_and_full():
    from gymnasium.utils.env_checker import data_equivalence

    from riser_gym.info import FULL_ONLY

    envs = {lvl: gym.make("RiserVessel-v0", info=lvl) for lvl in ("standard", "full")}
    out = {}
    for lvl, env in envs.items():
        _, info0 = env.reset(seed=2)
        for _ in range(5):
            _, _, _, _, info = env.step(np.array([0.9, -0.4, 1.0], np.float32))
        out[lvl] = (info0, info)
    for k in (0, 1):
        std, full = out["standard"][k], out["full"][k]
        assert set(std) == STANDARD_INFO
        assert set(full) == STANDARD_INFO | set(FULL_ONLY)
        assert data_equivalence(std, {key: full[key] for key in std}, exact=True)
    full = out["full"][1]
    assert full["substeps"] >= 1 and full["saturated_samples"].dtype.kind == "i"
    assert np.all(np.abs(full["u_saturated"]) <= 2e6)
    with pytest.raises(ValueError, match="info='verbose' is unknown; allowed: \\['standard', 'full'\\]"):
        gym.make("RiserVessel-v0", info="verbose")


def test_info_fault_state_follows_the_schedules_from_reset_on():
    # paper: u_h = 0.7 and u_f = 100 N from t = 0 (already in the reset info); intermittent_fault:
    # u_h = 0.3 on for 10 s in every 20 s; "full" adds the on/off flags
    env = gym.make("RiserVessel-v0", scenario="paper", omega=(-1, 1, 1), info="full")
    _, info = env.reset(seed=0)
    for _ in range(3):
        np.testing.assert_array_equal(info["fault_u_h"], [0.7] * 3)
        np.testing.assert_array_equal(info["fault_u_f"], [100.0] * 3)
        assert info["fault_u_h_active"].all() and info["fault_u_f_active"].all()
        np.testing.assert_array_equal(info["omega"], [-1, 1, 1])
        _, _, _, _, info = env.step(np.zeros(3, np.float32))
    env = gym.make("RiserVessel-v0", scenario="intermittent_fault", info="full")
    _, info = env.reset(seed=0)
    seen = set()
    for _ in range(int(25 / 0.06)):
        _, _, _, _, info = env.step(np.zeros(3, np.float32))
        on = info["fault_u_h_active"]
        np.testing.assert_array_equal(info["fault_u_h"], np.where(on, 0.3, 1.0))
        np.testing.assert_allclose(
            info["u_applied"], info["fault_u_h"] * info["u_quantized"] + info["fault_u_f"]
        )
        seen.add(bool(on[0]))
    assert seen == {True, False}


def test_info_contents():
    env = gym.make("RiserVessel-v0", scenario="paper", omega=(1, 1, 1), info="full")
    env.reset(seed=0)
    _, r, _, _, info = env.step(np.array([0.5, -1.5, 0.0], np.float32))
    assert STANDARD_INFO <= set(info)
    assert info["t"] == pytest.approx(0.06)
    np.testing.assert_allclose(info["u_command"], [1e6, -2e6, 0.0])  # clipped to [-1, 1] first
    q = riser_gym.actuators.HysteresisQuantizer()
    np.testing.assert_allclose(info["u_applied"], [0.7 * q(1e6) + 100, 0.7 * -q(2e6) + 100, 100.0])
    assert info["saturated_samples"].tolist() == [0, 1, 0]
    assert r == pytest.approx(-(info["reward_riser"] + info["reward_top"] + 0.01 * info["reward_effort"]))
    assert info["reward_effort"] == pytest.approx((0.25 + 1.0) / 3)


@pytest.mark.parametrize("bad", [[np.nan, 0, 0], [0, np.inf, 0], [0, 0], [[0, 0, 0]], "abc", None])
def test_bad_actions_rejected_and_state_untouched(bad):
    env = gym.make("RiserVessel-v0")
    env.reset(seed=0)
    env.step(np.zeros(3, np.float32))
    sim = env.unwrapped.sim
    before = sim.snapshot(0)
    with pytest.raises(ValueError, match="action"):
        env.unwrapped.step(bad)
    assert np.array_equal(sim.snapshot(0), before)


@pytest.mark.parametrize(
    "kw,match",
    [
        (dict(scenario="nope"), "scenario='nope' is unknown; allowed"),
        (dict(Tension=1.0), r"unknown parameter\(s\) \['Tension'\].*; allowed"),
        (dict(T=-1.0), "T=-1.0 is invalid"),
        (dict(n_cells=2), "n_cells"),
        (dict(rho=1.5), "rho"),
        (dict(observation="pixels"), "observation"),
        (dict(randomize={"Q": 0.1}), "randomize key 'Q'"),
        (dict(u_M=float("inf")), "action_scale"),
        (dict(episode_seconds=0.0), "episode_seconds"),
    ],
)
def test_bad_kwargs_raise_clear_errors(kw, match):
    with pytest.raises(ValueError, match=match):
        RiserVesselEnv(**kw)


def test_kwargs_override_parameters():
    env = RiserVesselEnv(T=8.11e7, c=0.0, u_M=1e6, rho=0.8, omega=(-1, 1, 1), n_cells=30)
    cfg = env.config
    assert cfg.riser.T == 8.11e7 and cfg.riser.c == 0.0 and cfg.actuators.u_M == (1e6,) * 3
    assert cfg.actuators.rho == 0.8 and cfg.numerics.n_cells == 30 and cfg.action_scale == (1e6,) * 3
    obs, _ = env.reset(seed=0)
    assert obs.shape == (12,)
    assert RiserVesselEnv(observation="full", n_cells=30).observation_space.shape == (12 + 180,)


def test_termination_is_terminated_with_finite_observation():
    env = gym.make("RiserVessel-v0", scenario="free", max_displacement=6.0)
    obs, _ = env.reset(seed=0)
    for _ in range(3333):
        obs, r, te, tr, info = env.step(np.ones(3, np.float32))
        if te or tr:
            break
    assert te and not tr and info["unsafe"] and not info["diverged"]
    assert np.all(np.isfinite(obs)) and info["max_deflection"] > 6.0
    assert r < -100.0  # the early-termination cost


def test_divergence_terminates_and_is_reported():
    env = gym.make(
        "RiserVessel-v0", scenario="free", action_scale=1e12, divergence_bound=100.0, max_displacement=1e4
    )
    obs, _ = env.reset(seed=0)
    for _ in range(200):
        obs, r, te, tr, info = env.step(np.ones(3, np.float32))
        if te:
            break
    assert te and info["diverged"] and np.all(np.isfinite(obs))


def test_randomization_draws_from_seed():
    env = gym.make("RiserVessel-v0", randomize=True)
    env.reset(seed=1)
    p1 = env.unwrapped.episode_params["riser"]
    env.reset(seed=1)
    assert env.unwrapped.episode_params["riser"] == p1
    env.reset(seed=2)
    assert env.unwrapped.episode_params["riser"] != p1
    assert 0.8 * 2.75e8 <= p1.T <= 1.2 * 2.75e8


def test_pickle_roundtrip_continues_identically():
    env = gym.make("RiserVessel-v0")
    env.reset(seed=4)
    for _ in range(10):
        env.step(np.full(3, 0.3, np.float32))
    clone = pickle.loads(pickle.dumps(env))
    for k in range(5):  # the clone's views (info, obs, sim.x) follow its own simulator state
        a = env.step(np.full(3, -0.2 * k, np.float32))
        b = clone.step(np.full(3, -0.2 * k, np.float32))
        assert (
            np.array_equal(a[0], b[0])
            and a[1] == b[1]
            and a[4]["t"] == b[4]["t"] == pytest.approx(0.06 * (11 + k))
        )
        np.testing.assert_array_equal(a[4]["top"], b[4]["top"])
        np.testing.assert_array_equal(env.unwrapped.sim.x, clone.unwrapped.sim.x)
    assert np.array_equal(clone.unwrapped.sim.x[0, :, -1], b[4]["top"])


def test_render_rgb_array():
    env = gym.make("RiserVessel-v0", render_mode="rgb_array")
    env.reset(seed=0)
    env.step(np.array([1.0, -0.5, 0.2], np.float32))
    img = env.render()
    assert img.dtype == np.uint8 and img.ndim == 3 and img.shape[2] == 3
    assert img.std() > 10  # a picture, not a blank canvas
    env.close()


def test_step_infos_are_fresh_and_strided_actions_accepted():
    from gymnasium.utils.passive_env_checker import data_shares_objects

    env = gym.make("RiserVessel-v0")
    obs0, info0 = env.reset(seed=0)
    wide = np.zeros((3, 2), np.float32)
    wide[:, 0] = [0.5, -0.5, 0.2]
    obs1, _, _, _, info1 = env.step(wide[:, 0])  # a non-contiguous view
    obs2, _, _, _, info2 = env.step(np.array([0.5, -0.5, 0.2], np.float32))
    assert not data_shares_objects(info1, info2) and not data_shares_objects(info0, info1)
    assert not data_shares_objects(obs1, obs2)
    np.testing.assert_allclose(info1["u_command"], [1e6, -1e6, 4e5])
    assert info2["quantizer_events"].dtype.kind == "i" and info2["fault_u_h"].dtype == np.float64


def test_compiled_kernel_path_equals_dispatcher_for_both_dtypes():
    # the env calls the kernel compiled for its action dtype directly (Simulator.compiled_act);
    # it must advance exactly like the dispatched kernel (Simulator.act), for float32 and float64
    rng = np.random.default_rng(5)
    actions = rng.uniform(-1.3, 1.3, (40, 3))
    for dtype in (np.float32, np.float64):
        env, ref = gym.make("RiserVessel-v0"), gym.make("RiserVessel-v0")
        env.reset(seed=9)
        ref.reset(seed=9)
        for a in actions.astype(dtype):
            env.step(a)
            assert ref.unwrapped.sim.act(a)
        assert np.array_equal(env.unwrapped.sim.S, ref.unwrapped.sim.S)
        assert np.array_equal(env.unwrapped.sim.obs, ref.unwrapped.sim.obs)
        assert set(env.unwrapped._acts) == {np.dtype(dtype)}
