"""Static equilibrium of the riser under the mean loads (the ``initial_shape="static"`` start).

The mean loads are those of the loads record at t = 0 without their oscillating parts: the steady
current U_bar (no fluctuation U_amp, no vortex shedding A_D and C_L), the mean vessel
disturbances (no Theta amplitudes), Morison drag at rest where ``hydro="morison"``, and the station
keeping's spring -K_p x_l (within its force limit). The equilibrium x solves R(x) = 0, R the
nodal force of the kernel's own discrete model (``internal_forces``, ``distributed_loads``,
``morison_drag``), by Newton's method with a finite-difference Jacobian and a load ramp.
"""

from __future__ import annotations

import functools

import numpy as np

from riser_gym import layout as Y
from riser_gym.params import ActuatorParams, LoadParams, NumericsParams, RiserParams, TaskSettings


class NoEquilibrium(RuntimeError):
    """Raised when the mean loads have no static equilibrium the solver can find (for instance
    a mean load beyond the station keeping's force limit: the vessel drifts off)."""


def mean_loads(loads: LoadParams) -> LoadParams:
    """The loads record of the mean loads (what :func:`static_state` balances)."""
    return loads.replace(U_amp=0.0, A_D_ratio=0.0, C_L=0.0, Theta_fg_amp=0.0, Theta_h_amp=0.0)


def _residual_fn(riser: RiserParams, loads: LoadParams, n_cells: int):
    from riser_gym.physics.forces import internal_forces
    from riser_gym.physics.hydro import morison_drag
    from riser_gym.physics.loads import distributed_loads, vessel_disturbance
    from riser_gym.physics.station import dp_command

    row = np.zeros(Y.N_PARAM)
    numerics = NumericsParams(n_cells=n_cells)
    Y.pack_params(
        row, riser, mean_loads(loads), numerics, TaskSettings(), ActuatorParams(), (1, 1, 1), (1, 1, 1)
    )
    N = n_cells
    F = np.zeros((3, N + 1))
    D = np.zeros((3, N + 1))
    g0, g1 = np.zeros(N + 1), np.zeros(N + 1)
    v = np.zeros((3, N + 1))
    th_fg, th_h = vessel_disturbance(0.0, row)
    mix = row[Y.P.load_general] != 0.0 and row[Y.P.distributed] != 0.0
    k = [row[getattr(Y.P, c)] for c in ("k_ff", "k_gf", "k_fh", "k_gh", "k_hh")]
    morison = row[Y.P.hydro] == Y.HYDRO_MORISON

    def residual(x, lam=1.0):
        internal_forces(x, N, row, F, False)
        distributed_loads(0.0, row, N, row[Y.P.dz], row[Y.P.l], g0, g1, x)
        R = F.copy()
        if mix:
            R[0] += k[0] * g0 + k[2] * g1
            R[1] += k[1] * g0 + k[3] * g1
            R[2] += k[4] * g1
        else:
            R[0] += g0
            R[1] += g0
            R[2] += g1
        if morison:
            morison_drag(x, v, 0.0, row, D)
            R += D
        R[0, N] += th_fg
        R[1, N] += th_fg
        R[2, N] += th_h
        if lam != 1.0:  # ramp the loads (not the structure's own forces)
            R = F + lam * (R - F)
        if row[Y.P.dp_period] > 0.0:
            R[0, N] += dp_command(x, v, row, 0)
            R[1, N] += dp_command(x, v, row, 1)
        R[:, 0] = 0.0
        return R

    return residual


@functools.lru_cache(maxsize=64)
def static_state(riser: RiserParams, loads: LoadParams, n_cells: int, tol: float = 1e-9) -> np.ndarray:
    """The static equilibrium x (3, n_cells + 1) [m] under the mean loads (module docstring);
    NoEquilibrium if Newton's method does not converge. The result is read-only (cached)."""
    residual = _residual_fn(riser, loads, n_cells)
    N = n_cells
    n = 3 * N
    x = np.zeros((3, N + 1))
    # the force on node i depends on nodes i-2..i+2 only (bending stencil, Morison tangents): the
    # Jacobian's columns come from 5 x 3 perturbations of every 5th node at once (a colouring)
    nodes = np.arange(1, N + 1)
    for lam in (0.5, 1.0):
        for _ in range(60):
            R = residual(x, lam)[:, 1:].ravel()
            J = np.zeros((n, n))
            for d in range(3):
                for c in range(5):
                    cols = nodes[(nodes - 1) % 5 == c]
                    h = 1e-6 * np.maximum(1.0, np.abs(x[d, cols]))
                    xp = x.copy()
                    xp[d, cols] += h
                    dR = (residual(xp, lam)[:, 1:] - R.reshape(3, N)) / 1.0
                    for jc, hc in zip(cols, h):
                        rows = np.arange(max(1, jc - 2), min(N, jc + 2) + 1)
                        for e in range(3):
                            J[e * N + rows - 1, d * N + jc - 1] = dR[e, rows - 1] / hc
            try:
                dx = np.linalg.solve(J, -R)
            except np.linalg.LinAlgError:
                raise NoEquilibrium("the static problem is singular") from None
            x[:, 1:] += dx.reshape(3, N)
            if not np.all(np.isfinite(x)) or np.abs(x).max() > 1e5:
                break
            if np.abs(dx).max() < tol:
                break
        else:
            raise NoEquilibrium(f"Newton's method did not converge at load factor {lam}")
        if not np.all(np.isfinite(x)) or np.abs(x).max() > 1e5:
            raise NoEquilibrium(
                "no static equilibrium under the mean loads (a mean load beyond the station "
                f"keeping's limit dp_force_max={riser.dp_force_max:g} N, or no station keeping)"
            )
    x.setflags(write=False)
    return x
