"""The plant models beyond the paper's: exact stretch energy, depth-varying tension, Morison loads,
the realistic preset and the scenario modifiers, each checked against an independent fact."""

import math

import gymnasium as gym
import numpy as np
import pytest

import riser_gym  # noqa: F401  (registers the env)
from riser_gym.errors import InvalidArgument
from riser_gym.initial import initial_state
from riser_gym.params import LoadParams, RiserParams
from riser_gym.physics.forces import internal_forces
from riser_gym.physics.hydro import morison_drag
from riser_gym.presets import realistic
from riser_gym.scenarios import MODIFIERS, build_config
from riser_gym.simulator import fundamental_period
from riser_gym.verification import energy_history, free_simulator, measured_period, static_equilibrium

#: OpenSees 3.7.1 (corotational trusses with the initial stress T, tip mass M, 1000 elements;
#: benchmarks/opensees_crosscheck.py), the independent reference: axial top displacement [m]
OPENSEES_H_TOP_FORCE = 3.977e-6  # top force F_f = 1e4 N
OPENSEES_H_UNIFORM_LOAD = 1.326e-4  # uniform q_f = 100 N/m


@pytest.mark.parametrize("n_cells", [20, 100])
def test_exact_statics_match_the_independent_fe_code(n_cells):
    r = RiserParams(strain="exact")
    h_F = static_equilibrium(r, n_cells, top_force=(1e4, 0.0, 0.0))[2, -1]
    h_q = static_equilibrium(r, n_cells, q=(100.0, 0.0, 0.0))[2, -1]
    assert h_F == pytest.approx(OPENSEES_H_TOP_FORCE, rel=0.02)
    assert h_q == pytest.approx(OPENSEES_H_UNIFORM_LOAD, rel=0.02)


@pytest.mark.parametrize("n_cells", [20, 100])
def test_paper_statics_keep_the_paper_models_axial_shortening(n_cells):
    # paper model: EA e = 0 in every cell, so h' = -f'^2/2 with f' = F/T: h_l = -l (F/T)^2 / 2
    r, F = RiserParams(), 1e4
    x = static_equilibrium(r, n_cells, top_force=(F, 0.0, 0.0))
    assert x[2, -1] == pytest.approx(-r.l * (F / r.T) ** 2 / 2, rel=1e-3)


def test_exact_top_force_statics_match_the_closed_form():
    # uniform cells (no bending): chord force N = sqrt(F^2 + T^2) along the resultant, stretch
    # lambda = 1 + (N - T)/EA; N - T = F^2 / (N + T) without cancellation
    r, F = RiserParams(strain="exact", EI=1e-3), 1e4
    N = math.hypot(F, r.T)
    stretch = F * F / (N + r.T) / r.EA  # lambda - 1
    x = static_equilibrium(r, 20, top_force=(F, 0.0, 0.0))
    assert x[0, -1] == pytest.approx(r.l * (1.0 + stretch) * F / N, rel=1e-9)
    # h_l = l (lambda T / N - 1) = l (stretch T - (N - T)) / N
    assert x[2, -1] == pytest.approx(r.l * (stretch * r.T - F * F / (N + r.T)) / N, rel=1e-6)


@pytest.mark.parametrize("strain", ["paper", "exact"])
def test_forces_are_the_gradient_of_the_energy_with_a_depth_varying_tension(strain):
    rng = np.random.default_rng(0)
    r = RiserParams(strain=strain, w_s=1e4)
    sim = free_simulator(10, r)
    p = sim.P[0]
    x = np.zeros((3, 11))
    x[:, 1:] = rng.normal(0.0, [[2.0], [2.0], [0.05]], size=(3, 10))
    F = np.zeros_like(x)
    internal_forces(x, 10, p, F, False)
    for d, j in [(0, 3), (1, 7), (2, 5), (2, 10), (0, 10)]:
        e = 1e-5
        xp, xm = x.copy(), x.copy()
        xp[d, j] += e
        xm[d, j] -= e
        Vp = internal_forces(xp, 10, p, np.zeros_like(x), True)[0]
        Vm = internal_forces(xm, 10, p, np.zeros_like(x), True)[0]
        assert -(Vp - Vm) / (2 * e) == pytest.approx(F[d, j], rel=1e-5, abs=1e-3)


def test_exact_energy_is_conserved_as_tightly_as_the_paper_model():
    paper = energy_history(100_000)
    exact = energy_history(100_000, riser=RiserParams(c=0.0, strain="exact"))
    assert np.abs(exact).max() < 1e-5
    assert np.abs(exact).max() <= 1.5 * np.abs(paper).max()
    n = len(exact) // 10
    assert abs(exact[-n:].mean() - exact[:n].mean()) < 1e-7


@pytest.mark.parametrize(
    "riser, loads",
    [
        (RiserParams(c=0.0, w_s=2e5), None),  # T(z) from 2.75e8 N at the top to 7.5e7 N at the clamp
        (RiserParams(c=0.0, strain="exact", w_s=2e5), None),
        (RiserParams(c=0.0), LoadParams(hydro="morison", C_D=0.0, distributed=False, vessel=False)),
    ],
    ids=["paper-w_s", "exact-w_s", "added-mass"],
)
def test_energy_is_conserved_with_weight_and_with_added_mass(riser, loads):
    # bounded (the Verlet error, 1.8e-4 with this steep T(z) at cfl_safety 0.9) and no drift; with
    # added mass the reported kinetic energy must count it, else E(t) would swing by far more
    rel = energy_history(50_000, riser=riser, loads=loads)
    assert np.abs(rel).max() < 5e-4
    n = len(rel) // 10
    assert abs(rel[-n:].mean() - rel[:n].mean()) < 1e-6


def test_exact_and_paper_models_share_their_small_amplitude_periods():
    # the two energies agree to second order in the slopes: the same linearised modes
    paper = measured_period(20)
    exact = measured_period(20, riser=RiserParams(c=0.0, strain="exact"))
    assert exact == pytest.approx(paper, rel=1e-6)


def test_depth_varying_tension_matches_the_analytic_static_shape():
    # T(z) = T0 + w_s z, so f'(z) = F / T(z) and f(l) = (F / w_s) ln(T(l) / T(0))
    r, F = RiserParams(T=2.0e6, w_s=1.5e3, EI=1e-3), 1e4
    f_top = F / r.w_s * math.log(r.T / (r.T - r.w_s * r.l))
    x = static_equilibrium(r, 100, top_force=(F, 0.0, 0.0))
    assert x[0, -1] == pytest.approx(f_top, rel=1e-4)
    np.testing.assert_allclose(r.tension([0.0, r.l]), [r.T - r.w_s * r.l, r.T])


def test_a_submerged_weight_beyond_the_top_tension_is_refused_with_the_names():
    with pytest.raises(InvalidArgument, match=r"w_s=3000.*T=2e\+06.*l=1000.*bottom tension"):
        RiserParams(T=2.0e6, w_s=3000.0)
    with pytest.raises(InvalidArgument, match="strain='exakt'.*did you mean 'exact'"):
        RiserParams(strain="exakt")
    with pytest.raises(InvalidArgument, match="hydro"):
        LoadParams(hydro="potential")
    # a randomisation that could draw a compressed riser is refused when the env is made
    with pytest.raises(InvalidArgument, match="randomize=.*bottom tension"):
        build_config("paper~realistic", randomize={"T": 0.3})
    build_config("paper~realistic", randomize=True)  # the default ranges keep it in tension


def test_morison_drag_in_still_water_only_removes_energy():
    loads = LoadParams(hydro="morison", distributed=False, vessel=False)
    rel = energy_history(20_000, loads=loads)
    free = energy_history(20_000)
    # the Verlet energy fluctuation of the conservative run bounds any rise
    assert np.diff(rel).max() <= np.abs(free).max()
    assert rel[-1] < -0.5


def test_morison_drag_is_the_relative_velocity_formula_on_a_straight_riser():
    U, rho, C_D, D = 1.5, 1024.0, 1.2, 0.5
    loads = LoadParams(hydro="morison", U_bar=U, U_amp=0.0, rho_s=rho, C_D=C_D, D=D, vessel=False)
    sim = free_simulator(10, RiserParams(), loads=loads)
    x, v = np.zeros((3, 11)), np.zeros((3, 11))
    v[0, 4] = 0.5  # this node moves downstream in f
    Dr = np.zeros((3, 11))
    morison_drag(x, v, 0.0, sim.P[0], Dr)
    dz, z = 100.0, np.arange(11) * 100.0
    u = U * z / 1000.0  # the current's profile
    w = np.stack([u - v[0], u - v[1], np.zeros(11)])  # normal to a vertical axis: horizontal
    length = np.r_[0.0, np.full(9, dz), dz / 2]
    expect = 0.5 * rho * C_D * D * length * np.hypot(w[0], w[1]) * w
    np.testing.assert_allclose(Dr, expect, rtol=1e-12, atol=1e-12)


def test_added_mass_lowers_the_frequencies_as_the_string_formula_predicts():
    # a light vessel, so that the riser's own mass sets the fundamental period
    loads = LoadParams(hydro="morison", C_D=0.0, distributed=False, vessel=False)
    m_a = loads.added_mass
    assert m_a == pytest.approx(1.0 * 1024.0 * math.pi * 0.25**2)
    r = RiserParams(c=0.0, M=2e4)
    heavy = RiserParams(c=0.0, M=2e4, m=r.m + m_a)
    with_added_mass = measured_period(20, riser=r, loads=loads)
    # transversely the added mass is riser mass: the same discrete motion as a heavier riser
    assert with_added_mass == pytest.approx(measured_period(20, riser=heavy), rel=1e-6)
    analytic = fundamental_period(heavy) / fundamental_period(r)  # beta tan beta = (m + m_a) l / M
    assert analytic > 1.5
    assert with_added_mass / measured_period(20, riser=r) == pytest.approx(analytic, rel=1e-3)


def test_morison_substep_rule_is_stable_and_converges_in_time():
    def top_history(cfl):
        sim = free_simulator(100, RiserParams(), cfl=cfl, loads=LoadParams(hydro="morison", U_bar=3.0))
        sim.set_state(0, *initial_state("paper", 4.0, 100, 1000.0))
        out = []
        for _ in range(500):  # 30 s
            sim.step(np.zeros((1, 3)))
            out.append(sim.x[0, :, -1].copy())
        return np.asarray(out), sim

    coarse, sim = top_history(0.9)
    fine, _ = top_history(0.3)
    assert np.all(np.isfinite(coarse)) and int(sim.status[0]) == 0
    np.testing.assert_allclose(coarse, fine, atol=2e-3 * np.abs(fine).max())


def test_modifiers_compose_and_keywords_still_come_last():
    cfg = build_config("sign_flip~realistic")
    pre = realistic()
    assert cfg.riser.EA == pre["EA"] and cfg.riser.w_s == pre["w_s"] and cfg.riser.strain == "exact"
    assert cfg.loads.hydro == "morison" and cfg.actuators.omega_flip_time[0] == 100.0
    assert build_config("paper~exact~morison").loads.hydro == "morison"
    assert build_config("paper~realistic", T=4e6).riser.T == 4e6
    with pytest.raises(InvalidArgument, match="'morrison'.*did you mean 'morison'"):
        build_config("paper~morrison")
    with pytest.raises(InvalidArgument, match="scenario='papr'.*did you mean 'paper'"):
        build_config("papr~exact")
    with pytest.raises(InvalidArgument, match="repeats a modifier"):
        build_config("paper~exact~exact")
    # the benchmark's randomised suite names are scenarios too
    assert build_config("paper~rand").randomize == build_config("paper", randomize=True).randomize
    assert set(MODIFIERS) == {"exact", "morison", "realistic", "operating", "stress"}


@pytest.mark.parametrize("scenario", ["paper~exact", "paper~morison", "paper~realistic"])
def test_modified_plants_run_finite_episodes_and_pass_check_env(scenario):
    from gymnasium.utils.env_checker import check_env

    env = gym.make("RiserVessel-v0", scenario=scenario, episode_seconds=6.0, randomize=True)
    check_env(env.unwrapped, skip_render_check=True)
    for seed in range(3):
        obs, _ = env.reset(seed=seed)
        done = False
        while not done:
            obs, r, te, tr, info = env.step(env.action_space.sample())
            assert np.all(np.isfinite(obs)) and np.isfinite(r)
            done = te or tr
