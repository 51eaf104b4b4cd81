"""Checks of the simulator against independent facts (used by the tests and the physics report).

python -m riser_gym.verification      # prints the numbers quoted in the README
"""

from __future__ import annotations

import numpy as np

from riser_gym.initial import initial_state
from riser_gym.params import ActuatorParams, LoadParams, NumericsParams, RiserParams
from riser_gym.simulator import Simulator, fundamental_period


def free_simulator(
    n_cells: int = 20, riser: RiserParams | None = None, cfl: float = 0.9, **numerics
) -> Simulator:
    """One env with no loads and an ideal actuator (command = force on the vessel, N)."""
    sim = Simulator(1, NumericsParams(n_cells=n_cells, cfl_safety=cfl, **numerics))
    sim.configure(
        0, riser or RiserParams(), loads=LoadParams.none(), actuators=ActuatorParams.ideal(), action_scale=1.0
    )
    return sim


def energy_history(n_substeps: int = 100_000, n_cells: int = 20, c: float = 0.0) -> np.ndarray:
    """Relative energy error E(t)/E(0) - 1 at every control step, from the paper's shape, no force."""
    r = RiserParams(c=c)
    sim = free_simulator(n_cells, r)
    sim.set_state(0, *initial_state("paper", 4.0, n_cells, r.l))
    E0 = sim.energy_of()
    zero = np.zeros((1, 3))
    out, subs = [], 0
    while subs < n_substeps:
        sim.step(zero)
        subs += int(sim.substeps_taken[0])
        out.append(sim.energy[0])
    return np.asarray(out) / E0 - 1.0


def measured_period(n_cells: int, cfl: float = 0.05, amplitude: float = 0.01, periods: int = 8) -> float:
    """Transverse fundamental period [s] from a least-squares fit of the top's zero crossings.

    Small amplitude (linear regime), f only, no damping; a small CFL fraction makes the time
    error negligible next to the spatial one.
    """
    r = RiserParams(c=0.0)
    sim = free_simulator(n_cells, r, cfl=cfl)
    sim.set_state(0, *initial_state("paper", (amplitude, 0.0, 0.0), n_cells, r.l))
    zero = np.zeros((1, 3))
    n = int(periods * fundamental_period(r) / sim.numerics.control_period)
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
