"""Physics verified against independent facts: energy, analytic period, statics, symmetry."""

import numpy as np
import pytest

from riser_gym.initial import initial_state
from riser_gym.params import NumericsParams, RiserParams
from riser_gym.simulator import SimulationDiverged, Simulator, fundamental_period
from riser_gym.verification import energy_history, free_simulator, measured_period, static_top


def test_energy_conserved_without_loads_and_damping():
    rel = energy_history(100_000)
    assert np.abs(rel).max() < 1e-5
    # no trend: the mean error of the last tenth equals that of the first tenth (to noise)
    n = len(rel) // 10
    assert abs(rel[-n:].mean() - rel[:n].mean()) < 1e-7
    slope = np.polyfit(np.arange(len(rel)), rel, 1)[0] * len(rel)
    assert abs(slope) < 1e-7


def test_energy_never_increases_with_damping():
    rel = energy_history(9_000, c=50.0)
    assert np.all(np.diff(rel) <= 1e-12)
    assert rel[-1] < -0.1


def test_fundamental_period_matches_analytic_root():
    T_exact = fundamental_period(RiserParams())
    assert T_exact == pytest.approx(37.19, abs=0.01)
    err20 = abs(measured_period(20) / T_exact - 1)
    assert err20 <= 1e-4


def test_period_converges_at_second_order():
    T_exact = fundamental_period(RiserParams())
    errs = [abs(measured_period(n) / T_exact - 1) for n in (5, 10, 20)]
    r1, r2 = errs[0] / errs[1], errs[1] / errs[2]
    assert 3.0 < r1 < 5.0 and 3.0 < r2 < 5.0, errs


def test_static_axial_deflection():
    r, F = RiserParams(), 1e5
    # exact in the discrete model too: EA e = F in every cell
    assert static_top((0.0, 0.0, F), c=1.2e3)[2] == pytest.approx(F * r.l / r.EA, rel=1e-9)


def test_static_transverse_deflection():
    r, F = RiserParams(), 1e4
    # EI correction: the clamp's bending layer sqrt(EI/T) = 2 cm is far below dz = 50 m; the
    # discrete bending term changes the top deflection by O(EI / (T dz l)) ~ 1e-8 relative.
    assert static_top((F, 0.0, 0.0))[0] == pytest.approx(F * r.l / r.T, rel=1e-4)


def test_static_transverse_shape_is_straight():
    r, F = RiserParams(c=3.2e3), 1e4
    sim = free_simulator(riser=r)
    sim.set_state(0, *initial_state("rest", 0.0, 20, r.l))
    sim.run(np.array([[F, 0.0, 0.0]]), 20000)
    np.testing.assert_allclose(sim.x[0, 0], F * sim.z() / r.T, rtol=1e-4, atol=1e-9)


def test_swapping_f_and_g_swaps_the_solution_exactly():
    sims = []
    for swap in (False, True):
        sim = Simulator(1, NumericsParams())
        sim.configure(0)  # the paper's loads: Gamma_f = Gamma_g, Theta_f = Theta_g
        x0 = np.zeros((3, 21))
        x0[0] = initial_state("paper", 3.0, 20, 1000.0)[0][0]
        x0[1] = initial_state("smooth", -1.5, 20, 1000.0)[0][0]
        x0[2] = initial_state("paper", 0.5, 20, 1000.0)[0][0]
        if swap:
            x0 = x0[[1, 0, 2]]
        sim.set_state(0, x0, np.zeros_like(x0))
        sims.append(sim)
    rng = np.random.default_rng(0)
    for _ in range(500):
        u = rng.uniform(-1e6, 1e6, 3)
        sims[0].step(u.reshape(1, 3))
        sims[1].step(u[[1, 0, 2]].reshape(1, 3))
    np.testing.assert_array_equal(sims[0].x[0], sims[1].x[0][[1, 0, 2]])
    np.testing.assert_array_equal(sims[0].v[0], sims[1].v[0][[1, 0, 2]])


def test_rest_stays_at_rest():
    sim = free_simulator()
    sim.set_state(0, *initial_state("rest", 0.0, 20, 1000.0))
    sim.run(np.zeros((1, 3)), 1000)
    assert np.all(sim.x[0] == 0.0) and np.all(sim.v[0] == 0.0)


def test_stiffer_system_stays_stable_without_manual_change():
    base = free_simulator(20)
    stiff = free_simulator(100, RiserParams(T=1.1e9, c=0.0))
    assert stiff.substeps() > 4 * base.substeps()
    x0, v0 = initial_state("paper", 4.0, 100, 1000.0)
    stiff.set_state(0, x0, v0)
    E0 = stiff.energy_of()
    stiff.run(np.zeros((1, 3)), 2000)
    assert abs(stiff.energy[0] / E0 - 1) < 1e-4


def test_substeps_follow_a_stiffening_state():
    sim = free_simulator(20, control_period=0.6)
    sim.set_state(0, *initial_state("rest", 0.0, 20, 1000.0))
    n0 = sim.substeps()
    x = np.zeros((3, 21))
    x[2] = np.linspace(0, 1000.0, 21) * 5.0  # a huge axial strain raises T + EA e by 70 %
    sim.set_state(0, x, np.zeros_like(x))
    assert sim.substeps() >= 1.25 * n0


def test_divergence_is_detected_and_state_is_finite():
    sim = free_simulator(20, divergence_bound=5.0)
    sim.set_state(0, *initial_state("rest", 0.0, 20, 1000.0))
    with pytest.raises(SimulationDiverged, match="diverged"):
        sim.run(np.array([[5e8, 0.0, 0.0]]), 100)
    assert np.all(np.isfinite(sim.x)) and np.abs(sim.x).max() <= 5.0
    assert sim.status[0] == 1


def test_snapshot_restore_is_exact():
    sim = Simulator(1)
    sim.set_state(0, *initial_state("paper", 4.0, 20, 1000.0))
    cmd = np.array([[3e5, -2e5, 1e5]])
    sim.run(cmd, 50)
    snap = sim.snapshot(0)
    sim.run(cmd, 100)
    x1 = sim.x[0].copy()
    sim.restore(0, snap)
    sim.run(cmd, 100)
    np.testing.assert_array_equal(sim.x[0], x1)
