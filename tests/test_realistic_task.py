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
        limits=False,  # the statics alone (the clamp of a near-string has no stress meaning)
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


def _row(riser=None, **loads):
    from riser_gym import layout as Y
    from riser_gym.params import ActuatorParams, LoadParams, NumericsParams, TaskSettings

    row = np.zeros(Y.N_PARAM)
    Y.pack_params(
        row,
        riser or RiserParams(),
        LoadParams(**loads),
        NumericsParams(),
        TaskSettings(),
        ActuatorParams(),
        (1.0, 1.0, 1.0),
        (1.0, 1.0, 1.0),
    )
    return row


def _lift_frequency(row, a, b, node=20):
    """Shedding frequency [Hz] of the lift load at ``node`` over [a, b], from its zero crossings."""
    from riser_gym.physics.loads import distributed_loads

    x = np.zeros((3, 21))
    g0, g1 = np.zeros(21), np.zeros(21)
    lift = []
    for t in np.arange(a, b, 0.005):
        distributed_loads(t, row, 20, 50.0, 1000.0, g0, g1, x)
        lift.append(g1[node])
    lift = np.asarray(lift)
    return np.count_nonzero(np.sign(lift[1:]) != np.sign(lift[:-1])) / 2.0 / (b - a)


@pytest.mark.parametrize("window", [(190.0, 210.0), (600.0, 620.0)])
def test_consistent_shedding_frequency_is_the_strouhal_frequency(window):
    # f_q = St U(t) / D: its mean over the window by quadrature of U0(t) = 2 + 0.2 sin(0.1 t)
    a, b = window
    t = np.linspace(a, b, 20001)
    strouhal = np.trapezoid(0.2 * (2.0 + 0.2 * np.sin(0.1 * t)) / 0.5, t) / (b - a)
    for current in ("uniform", "paper"):  # the top node: s = 1 in both
        f = _lift_frequency(_row(current=current, shedding="consistent"), a, b)
        assert f == pytest.approx(strouhal, abs=0.05)  # 0.05 Hz: one crossing in 20 s
    # the paper's formula f_q(t) t drifts (issue 34: 1.375 Hz and 2.2 Hz against about 0.8 Hz)
    paper = _lift_frequency(_row(current="uniform"), a, b)
    assert paper > strouhal + 0.4


def test_consistent_lift_is_cross_flow_and_the_drag_in_line():
    # a load in a fixed horizontal direction moves the isotropic riser in that direction only; the
    # lift cross-flow (heading + 90 deg) and no axial load; the in-line A_D term along the heading
    th = math.radians(30.0)
    base = dict(
        scenario="free",
        initial_shape="rest",
        current="uniform",
        current_heading=30.0,
        shedding="consistent",
        distributed=True,
        U_amp=0.0,
        episode_seconds=20.0,
    )
    env = gym.make("RiserVessel-v0", C_D=0.0, **base)
    env.reset(seed=0)
    run(env, 10.0)
    x = env.unwrapped.sim.x[0]
    assert np.abs(x[0]).max() > 1e-4
    np.testing.assert_allclose(x[1], -x[0] / math.tan(th), rtol=1e-9, atol=1e-12)
    # no axial load: reversing the lift (beta0 + pi) reverses f and g and leaves h (the geometric
    # coupling, even in f and g) as it was
    env = gym.make("RiserVessel-v0", C_D=0.0, beta0=math.pi, **base)
    env.reset(seed=0)
    run(env, 10.0)
    x2 = env.unwrapped.sim.x[0]
    np.testing.assert_allclose(x2[:2], -x[:2], rtol=1e-6, atol=1e-9 * np.abs(x).max())
    np.testing.assert_allclose(x2[2], x[2], rtol=1e-6, atol=1e-9 * np.abs(x).max())
    env = gym.make("RiserVessel-v0", C_L=0.0, **base)
    env.reset(seed=0)
    run(env, 10.0)
    x = env.unwrapped.sim.x[0]
    np.testing.assert_allclose(x[1], x[0] * math.tan(th), rtol=1e-9, atol=1e-12)


def test_profile_tables_and_displaced_height():
    from riser_gym.physics.hydro import morison_drag
    from riser_gym.physics.loads import CURRENT_PROFILES, profile_factor

    row = _row(current="surface")
    depth, factor = CURRENT_PROFILES["surface"]
    for z in (0.0, 17.0, 500.0, 777.7, 950.0, 999.0, 1000.0, 1003.0):
        assert profile_factor(row, z) == pytest.approx(np.interp(1000.0 - z, depth, factor), rel=1e-14)
    assert profile_factor(_row(current="uniform"), 123.0) == 1.0
    # Morison drag of a node lifted by h = 60 m uses the current at z + h (heading 30 deg)
    row = _row(current="surface", current_heading=30.0, hydro="morison", U_bar=1.5, U_amp=0.0)
    x = np.zeros((3, 21))
    v = np.zeros((3, 21))
    x[2, 10:] = 60.0  # node 10 at 560 m (its axis stays vertical: nodes 9 and 11 bracket it)
    x[2, 9] = 30.0
    D = np.zeros((3, 21))
    morison_drag(x, v, 0.0, row, D)
    u = 1.5 * np.interp(1000.0 - 560.0, depth, factor)
    kappa = 0.5 * 1024.0 * 1.0 * 0.5 * 50.0
    np.testing.assert_allclose(
        D[:2, 10], kappa * u * u * np.array([math.cos(math.radians(30)), 0.5]), rtol=1e-12
    )


def test_uniform_current_static_offset_matches_the_string_with_a_dp_spring():
    # station keeping under a uniform current (Morison drag at rest, heading 0): the top offset of
    # the tensioned string with the DP spring (closed form), EI made negligible
    U = 0.8
    env = gym.make(
        "RiserVessel-v0",
        scenario="nominal~realistic",
        initial_shape="rest",
        current="uniform",
        U_bar=U,
        U_amp=0.0,
        A_D_ratio=0.0,
        C_L=0.0,
        vessel=False,
        EI=1e3,
        limits=False,  # the statics alone (the clamp of a near-string has no stress meaning)
        episode_seconds=900.0,
    )
    env.reset(seed=0)
    info = run(env, 900.0)
    K = RiserParams(dp_period=PRESET["dp_period"]).dp_gains()[0]
    q = 0.5 * 1024.0 * 1.0 * 0.5 * U * U
    f_l, _ = string_top_offset(0.0, q, K, PRESET["T"], PRESET["w_s"], 1000.0)
    assert f_l == pytest.approx(2.5568, abs=1e-4)
    assert info["top"][0] == pytest.approx(f_l, rel=3e-3)
    assert abs(info["top"][1]) < 1e-9


def test_static_start_matches_the_string_and_stays_still():
    from riser_gym.scenarios import build_config
    from riser_gym.statics import static_state

    # the solver against the closed form: uniform current, DP spring, vessel force, EI negligible
    U, F = 0.8, 1.0e5
    cfg = build_config(
        "nominal~realistic", current="uniform", U_bar=U, Theta_fg_mean=F, Theta_h_mean=0.0, EI=1e3
    )
    x = static_state(cfg.riser, cfg.loads, 20)
    K = cfg.riser.dp_gains()[0]
    f_l, C = string_top_offset(F, 0.5 * 1024.0 * 0.5 * U * U, K, PRESET["T"], PRESET["w_s"], 1000.0)
    assert x[0, -1] == pytest.approx(f_l, rel=2e-3)
    # the bottom (flex-joint) angle: T_b f'(0) = C at the bottom of the string; cell 0's slope is
    # C / T at its midpoint to first order
    T_mid = PRESET["T"] - PRESET["w_s"] * (1000.0 - 25.0)
    assert x[0, 1] / 50.0 == pytest.approx((C - 0.5 * 1024 * 0.5 * U * U * 25.0) / T_mid, rel=0.02)
    # no load at all: the straight riser, which stays exactly still
    env = gym.make("RiserVessel-v0", scenario="nominal~realistic", distributed=False, vessel=False)
    _, info = env.reset(seed=0)
    assert env.unwrapped.config.initial_shape == "static"
    assert np.all(env.unwrapped.sim.x == 0.0)
    info = run(env, 30.0)
    assert np.all(env.unwrapped.sim.x == 0.0) and np.all(info["dp_force"] == 0.0)
    # the mean loads alone (no fluctuation, shedding or wave force): the static start stays still
    env = gym.make(
        "RiserVessel-v0",
        scenario="nominal~realistic~stress",
        U_amp=0.0,
        A_D_ratio=0.0,
        C_L=0.0,
        Theta_fg_amp=0.0,
        Theta_h_amp=0.0,
    )
    env.reset(seed=0)
    x0 = env.unwrapped.sim.x[0].copy()
    assert np.abs(x0[:2]).max() > 5.0
    run(env, 60.0)
    assert np.abs(env.unwrapped.sim.x[0] - x0).max() < 1e-4


@pytest.mark.parametrize("n_cells, tol", [(20, 0.2), (100, 0.2)])
def test_flex_joint_angles_match_the_string(n_cells, tol):
    # static start under a uniform current with DP, the preset's bending stiffness: the bottom
    # angle is atan(C / T_b) and the top angle atan(|C - q l| / T_top) of the string (closed form)
    U = 0.8
    env = gym.make(
        "RiserVessel-v0",
        scenario="nominal~realistic",
        n_cells=n_cells,
        current="uniform",
        U_bar=U,
        vessel=False,
    )
    _, info = env.reset(seed=0)
    K = RiserParams(dp_period=PRESET["dp_period"]).dp_gains()[0]
    q = 0.5 * 1024.0 * 0.5 * U * U
    # the global balance: the bottom carries the current's load less the DP force (the string's
    # offset is not used: bending changes it)
    C = q * 1000.0 - K * np.hypot(*info["top"][:2])
    T_b = PRESET["T"] - PRESET["w_s"] * 1000.0
    # the kernel's estimate from the cell above the clamp's bending layer is low by up to 20 %
    assert info["angle_bottom"] == pytest.approx(math.degrees(math.atan(C / T_b)), rel=tol)
    assert info["angle_bottom"] < math.degrees(math.atan(C / T_b))
    assert info["angle_top"] == pytest.approx(
        math.degrees(math.atan(abs(C - q * 1000.0) / PRESET["T"])), rel=tol
    )
    assert info["limit"] == 0  # the lowest cell, at its midpoint dz / 2 (with the setdown strain)
    assert info["tension_min"] == pytest.approx(T_b + PRESET["w_s"] * 500.0 / n_cells, rel=0.01)
    assert info["offset_pct"] == pytest.approx(100 * np.hypot(*info["top"][:2]) / 1000.0, rel=1e-12)


def test_engineering_limits_end_the_episode():
    # the paper's 2 m/s current in f and g on the steel riser: beyond the bottom angle at once
    env = gym.make("RiserVessel-v0", scenario="nominal~realistic")
    _, info = env.reset(seed=0)
    assert info["angle_bottom"] > 9.0
    _, r, te, _, info = env.step(np.zeros(3, np.float32))
    assert te and info["unsafe"] and info["limit"] == 2  # layout.LIMIT_NAMES[2] == "angle_bottom"
    # a 2e6 N downward axial command compresses the bottom (effective tension <= 0)
    env = gym.make("RiserVessel-v0", scenario="nominal~realistic~operating")
    env.reset(seed=0)
    for _ in range(100):
        _, _, te, _, info = env.step(np.array([0.0, 0.0, -1.0], np.float32))
        if te:
            break
    assert te and info["limit"] == 3 and info["tension_min"] <= 0.0
    # an offset limit of 0.1 % of the depth ends the station-kept episode
    env = gym.make("RiserVessel-v0", scenario="nominal~realistic~operating", max_offset_pct=0.1)
    _, info = env.reset(seed=0)
    _, _, te, _, info = env.step(np.zeros(3, np.float32))
    assert te and info["limit"] == 6


# ---- the deepwater task in the benchmark (issue 34, item 6) -------------------------------------


def test_the_deepwater_scenarios_are_in_the_suite_and_run_their_own_length():
    from riser_gym.scenarios import BENCHMARK_SUITE, MISMATCH, REALISTIC_TASK, suite_episode_seconds

    assert set(REALISTIC_TASK) == {
        f"{base}~realistic~{case}" for base in ("nominal", "paper") for case in ("operating", "stress")
    }
    assert all(s in BENCHMARK_SUITE for s in REALISTIC_TASK)
    assert "paper~realistic" in BENCHMARK_SUITE and "paper~realistic" in MISMATCH  # beyond this riser
    assert not set(REALISTIC_TASK) & set(MISMATCH)
    for s in REALISTIC_TASK:
        assert suite_episode_seconds(s) == 400.0  # the scenario's own (four DP periods)
        assert suite_episode_seconds(s, 30) == 30.0  # a given length applies to every scenario
    for s in BENCHMARK_SUITE:
        if s not in REALISTIC_TASK:  # the paper's scenarios keep 200 s, and so do paper~realistic's rows
            assert suite_episode_seconds(s) == 200.0, s


def test_station_keeping_only_survives_the_benchmark_episode_with_a_score_reference():
    """ZeroControl (station keeping only) runs the whole 400 s of the operating case within the
    limits, so the benchmark's score has its reference there (the old ``paper~realistic`` had none)."""
    from agents.bench.jobs import Job, run_job
    from agents.bench.statistics import episode_scores, scored_scenarios
    from riser_gym.scenarios import suite_episode_seconds

    scen = "nominal~realistic~operating"
    m, _ = run_job(Job("zero", scen, 1, suite_episode_seconds(scen)))
    assert not m["terminated"] and m["duration"] == pytest.approx(400.0, abs=0.1)
    assert m["rms_f"] > 0 and m["rms_g"] > 0
    assert scored_scenarios([m], [scen]) == ([scen], [])
    assert episode_scores([m]) == {(scen, "zero", 1): 0.0}


def test_ftc_as_tuned_on_the_paper_compresses_the_riser_and_the_retuned_one_does_not():
    from baselines.controllers import make_controller

    ends = {}
    for name in ("ftc", "ftc-realistic"):
        env = gym.make("RiserVessel-v0", scenario="nominal~realistic~operating", episode_seconds=30.0)
        obs, info = env.reset(seed=0)
        pol = make_controller(name, env)
        pol.reset()
        t_min = np.inf
        while True:
            obs, _, te, tr, info = env.step(pol.predict(obs)[0])
            t_min = min(t_min, info["tension_min"])
            if te or tr:
                break
        ends[name] = (info["t"], te, info["limit"], t_min)
    t, te, limit, _ = ends["ftc"]
    assert te and limit == 3 and t < 3.0  # tension: the paper's 2e6 N axial bound is 60 % of T_top
    t, te, limit, t_min = ends["ftc-realistic"]
    assert not te and t == pytest.approx(30.0, abs=0.1) and t_min > 1e5


def test_observed_limit_quantities_are_the_info_over_the_limits_single_and_batched():
    """observe_limits appends angle_top, angle_bottom, offset_pct and stroke over their limits
    before the action, equal to info's; f/g swap leaves them; without the task it is refused."""
    from riser_gym import observation
    from riser_gym.vector import RiserVesselVectorEnv

    kw = dict(scenario="nominal~realistic~operating", observe_limits=True, include_action=True)
    env = gym.make("RiserVessel-v0", **kw)
    names = observation.names(20, include_action=True, observe_limits=True)
    assert env.observation_space.shape == (len(names),) == (19,)
    at = {n: names.index(n) for n in observation.LIMIT_QUANTITIES}
    obs, info = env.reset(seed=1)
    vec = RiserVesselVectorEnv(3, **kw)
    vobs, _ = vec.reset(seed=[1, 2, 3])
    np.testing.assert_array_equal(vobs[0], obs)
    rng = np.random.default_rng(0)
    for _ in range(40):
        a = rng.uniform(-1, 1, 3).astype(np.float32)
        obs, _, te, _, info = env.step(a)
        vobs, *_ = vec.step(np.stack([a, a, a]))
        assert not te
    np.testing.assert_array_equal(vobs[0], obs)
    limits = {"angle_top": 9.0, "angle_bottom": 9.0, "offset_pct": 5.0, "stroke": 7.5}
    for name, lim in limits.items():
        assert obs[at[name]] == np.float32(info[name] / lim) and obs[at[name]] > 0
    np.testing.assert_array_equal(obs[-3:], np.clip(a, -1, 1))
    perm = observation.swap_fg(20, include_action=True, observe_limits=True)
    assert all(perm[i] == i for i in at.values())
    plain = gym.make("RiserVessel-v0", scenario="nominal~realistic~operating", include_action=True)
    pobs, _ = plain.reset(seed=1)
    for _ in range(40):
        pobs, *_ = plain.step(np.zeros(3, np.float32))
    assert pobs.shape == (15,)
    with pytest.raises(InvalidArgument, match="observe_limits=True needs the engineering task"):
        gym.make("RiserVessel-v0", scenario="paper", observe_limits=True)


def test_the_realistic_recipe_trains_on_the_task_and_the_benchmark_gives_its_agent_its_observation(tmp_path):
    """ppo_realistic_fast.yml as shipped (fewer envs and steps): no energy shaping; the benchmark
    runs its agent with observe_limits (batched and one-episode rows equal) and refuses a scenario
    without the task."""
    import json

    from agents.bench.jobs import Job, run_batch, run_job
    from agents.training.config import CONFIG_DIR
    from agents.training.train import train

    out = train(
        None, out=tmp_path / "run", config=str(CONFIG_DIR / "ppo_realistic_fast.yml"), timesteps=1024,
        n_envs=32, eval_freq=0, checkpoint_freq=0, progress=False,
        env_kwargs={"scenario": "nominal~realistic~operating", "include_action": True,
                    "observe_limits": True, "episode_seconds": 2.0},
    )  # fmt: skip
    cfg = json.loads((out / "config.json").read_text())
    assert cfg["energy_shaping"] == 0.0 and cfg["env_kwargs"]["observe_limits"] is True
    jobs = [Job(str(out), "nominal~realistic~operating", s, 3.0) for s in (0, 1)]
    batched = run_batch(jobs)
    single = run_job(jobs[1])[0]
    row = batched[1][1]
    same = [
        row[k] == single[k] or (row[k] != row[k] and single[k] != single[k]) for k in single if k != "wall_s"
    ]
    assert all(same)  # NaN (no event in the episode) equals NaN
    assert np.isfinite(row["return"]) and row["duration"] > 2.9
    with pytest.raises(InvalidArgument, match="observe_limits=True needs the engineering task"):
        run_job(Job(str(out), "paper", 0, 1.0))
