"""Station keeping of the vessel: a dynamic-positioning (DP) loop that is part of the plant.

A PD on the vessel's transverse offset (f_l, g_l) towards the well (offset 0), its gains from the
vessel mass and a stated natural period (``RiserParams.dp_gains``), run at the control period: the
command c = clip(-K_p x_l - K_d v_l, -F_max, F_max) per direction, and the thrusters follow it
through a first-order lag, exact for the held command: F <- c + (F - c) exp(-period / lag). The
thruster force F acts on the vessel over the period, on top of the controller's force.
"""

from __future__ import annotations

from riser_gym._jit import njit
from riser_gym.layout import I, P


@njit(inline="always")
def dp_command(x, v, p, d):
    """The DP loop's force command [N] in direction d (0: f, 1: g) for the state (x, v)."""
    N = x.shape[1] - 1
    c = -p[P.dp_kp] * x[d, N] - p[P.dp_kd] * v[d, N]
    fmax = p[P.dp_force_max]
    return min(fmax, max(-fmax, c))


@njit
def dp_start(x, v, p, info):
    """Thrusters in steady state at (x, v): F = the command (at a reset)."""
    for d in range(2):
        info[I.dp_force + d] = dp_command(x, v, p, d) if p[P.dp_period] > 0.0 else 0.0


@njit
def dp_update(x, v, p, info):
    """Advance the thrusters one control period towards the command of the state (x, v) at its
    start; returns the thruster forces (f, g) [N] held over the period."""
    a = p[P.dp_decay]
    for d in range(2):
        c = dp_command(x, v, p, d)
        info[I.dp_force + d] = c + (info[I.dp_force + d] - c) * a
    return info[I.dp_force], info[I.dp_force + 1]
