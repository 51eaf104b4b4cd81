"""Checks of the simulator against independent facts (used by the tests and the physics report).

python -m riser_gym.verification      # prints the numbers quoted in the README
"""

from __future__ import annotations

import numpy as np

from riser_gym.initial import initial_state
from riser_gym.params import ActuatorParams, LoadParams, NumericsParams, RiserParams
from riser_gym.physics.forces import internal_forces
from riser_gym.simulator import Simulator, fundamental_period


def free_simulator(
    n_cells: int = 20,
    riser: RiserParams | None = None,
    cfl: float = 0.9,
    loads: LoadParams | None = None,
    **numerics,
) -> Simulator:
    """One env with no loads (unless ``loads``) and an ideal actuator (command = force on the vessel, N)."""
    sim = Simulator(1, NumericsParams(n_cells=n_cells, cfl_safety=cfl, **numerics))
    sim.configure(
        0,
        riser or RiserParams(),
        loads=loads or LoadParams.none(),
        actuators=ActuatorParams.ideal(),
        action_scale=1.0,
    )
    return sim


def energy_history(
    n_substeps: int = 100_000,
    n_cells: int = 20,
    c: float = 0.0,
    riser: RiserParams | None = None,
    loads: LoadParams | None = None,
) -> np.ndarray:
    """Relative energy error E(t)/E(0) - 1 at every control step, from the paper's shape, no force
    (``riser``: the paper's with damping c unless given; ``loads``: none unless given)."""
    r = riser or RiserParams(c=c)
    sim = free_simulator(n_cells, r, loads=loads)
    sim.set_state(0, *initial_state("paper", 4.0, n_cells, r.l))
    E0 = sim.energy_of()
    zero = np.zeros((1, 3))
    out, subs = [], 0
    while subs < n_substeps:
        sim.step(zero)
        subs += int(sim.substeps_taken[0])
        out.append(sim.energy[0])
    return np.asarray(out) / E0 - 1.0


def measured_period(
    n_cells: int,
    cfl: float = 0.05,
    amplitude: float = 0.01,
    periods: int = 8,
    riser: RiserParams | None = None,
    loads: LoadParams | None = None,
) -> float:
    """Transverse fundamental period [s] from a least-squares fit of the top's zero crossings.

    Small amplitude (linear regime), f only, no damping (``riser``: the paper's with c = 0 unless
    given); a small CFL fraction makes the time error negligible next to the spatial one.
    """
    r = riser or RiserParams(c=0.0)
    sim = free_simulator(n_cells, r, cfl=cfl, loads=loads)
    sim.set_state(0, *initial_state("paper", (amplitude, 0.0, 0.0), n_cells, r.l))
    zero = np.zeros((1, 3))
    m_t = r.m + (loads.added_mass if loads else 0.0)  # the window: ``periods`` analytic periods
    n = int(periods * fundamental_period(r.replace(m=m_t)) / sim.numerics.control_period)
    top, ts = np.empty(n), np.empty(n)
    for k in range(n):
        sim.step(zero)
        top[k], ts[k] = sim.x[0, 0, -1], sim.t[0]
    i = np.flatnonzero(np.sign(top[1:]) != np.sign(top[:-1]))
    tc = ts[i] - top[i] * (ts[i + 1] - ts[i]) / (top[i + 1] - top[i])
    return 2.0 * float(np.polyfit(np.arange(len(tc)), tc, 1)[0])


def static_top(force, seconds: float = 1200.0, c: float = 3.2e3, n_cells: int = 20) -> np.ndarray:
    """Top displacement (f, g, h) [m] after holding a constant top force (3,) [N] with damping c."""
    r = RiserParams(c=c)
    sim = free_simulator(n_cells, r)
    sim.set_state(0, *initial_state("rest", 0.0, n_cells, r.l))
    sim.run(np.asarray(force, dtype=float).reshape(1, 3), int(seconds / sim.numerics.control_period))
    return sim.x[0, :, -1].copy()


def force_jacobian(x: np.ndarray, p: np.ndarray, step: float = 1e-6) -> np.ndarray:
    """dF/dx of the discrete internal forces at the state x (3, N + 1) for the free nodes 1..N,
    by central differences: (3N, 3N), rows and columns ordered (f_1..f_N, g_1..g_N, h_1..h_N);
    ``p``: the env's packed parameter row (``Simulator.P[b]``)."""
    N = x.shape[1] - 1
    J = np.empty((3 * N, 3 * N))
    Fp, Fm = np.zeros_like(x), np.zeros_like(x)
    for i in range(3 * N):
        d, j = divmod(i, N)
        xp, xm = x.copy(), x.copy()
        xp[d, j + 1] += step
        xm[d, j + 1] -= step
        internal_forces(xp, N, p, Fp, False)
        internal_forces(xm, N, p, Fm, False)
        J[:, i] = (Fp[:, 1:] - Fm[:, 1:]).ravel() / (2 * step)
    return J


def static_equilibrium(
    riser: RiserParams, n_cells: int = 20, top_force=(0.0, 0.0, 0.0), q=(0.0, 0.0, 0.0), tol: float = 1e-13
) -> np.ndarray:
    """The static shape x (3, N + 1) [m] under a top force (3,) [N] and a uniform load q (3,) [N/m]
    (lumped: q dz per node, q dz / 2 at the top), by Newton's method on the discrete internal
    forces (:func:`force_jacobian`); independent of the time integrator."""
    sim = free_simulator(n_cells, riser)
    p, N, dz = sim.P[0], n_cells, riser.l / n_cells
    ext = np.zeros((3, N + 1))
    ext[:, 1:N] = np.asarray(q, dtype=float)[:, None] * dz
    ext[:, N] = np.asarray(q, dtype=float) * dz / 2 + np.asarray(top_force, dtype=float)
    x, F = np.zeros((3, N + 1)), np.zeros((3, N + 1))

    def residual(xx):
        internal_forces(xx, N, p, F, False)
        return (F + ext)[:, 1:].ravel()

    for _ in range(50):
        dx = np.linalg.solve(force_jacobian(x, p), -residual(x))
        x[:, 1:] += dx.reshape(3, N)
        if np.abs(dx).max() <= tol * max(1.0, np.abs(x).max()):
            return x
    raise RuntimeError("static_equilibrium: Newton did not converge in 50 iterations")


def report() -> None:
    r = RiserParams()
    rel = energy_history()
    n = len(rel) // 10
    print(
        f"energy, no loads/damping/force, 1e5 substeps (n_cells 20): max |E/E0 - 1| = {np.abs(rel).max():.2e}, "
        f"drift (last tenth - first tenth) = {rel[-n:].mean() - rel[:n].mean():.1e}"
    )
    T = fundamental_period(r)
    print(f"analytic fundamental period (beta tan beta = m l / M): {T:.6f} s")
    prev = None
    for nc in (5, 10, 20, 40):
        err = abs(measured_period(nc) / T - 1)
        ratio = f", ratio {prev / err:.2f}" if prev else ""
        print(f"  n_cells {nc:3d}: period {measured_period(nc):.6f} s, relative error {err:.2e}{ratio}")
        prev = err
    F = 1e5
    h = static_top((0, 0, F), c=1.2e3)[2]
    print(
        f"static axial: h_l = {h:.9f} m vs F l / EA = {F * r.l / r.EA:.9f} m (rel {abs(h / (F * r.l / r.EA) - 1):.1e})"
    )
    F = 1e4
    f = static_top((F, 0, 0))[0]
    print(
        f"static transverse: f_l = {f:.9f} m vs F l / T = {F * r.l / r.T:.9f} m (rel {abs(f / (F * r.l / r.T) - 1):.1e})"
    )


if __name__ == "__main__":
    report()
