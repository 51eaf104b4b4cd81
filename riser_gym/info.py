"""The ``info`` of the envs, read from the kernel's info block (positions in :mod:`riser_gym.layout`).

:func:`info_arrays` gives the info of all envs of a simulator as arrays with a leading env axis
(the vector env); :func:`info_and_reward` gives one env's info dict per step (the single env).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from riser_gym import layout as Y

_TOP = slice(Y.I_TOP, Y.I_TOP + 3)
_CMD, _SAT, _QNT, _APP = (slice(Y.I_LAST + 3 * k, Y.I_LAST + 3 * k + 3) for k in range(4))
_FLAGS = slice(Y.I_FAULT, Y.I_FAULT + 6)
_OMEGA = slice(Y.I_FAULT + 6, Y.I_FAULT + 9)
_COUNTS = slice(Y.I_EVENTS, Y.I_SATN + 3)
_T, _E, _MAXD, _REW, _RR, _RT, _RE, _NSUB, _STATUS = (Y.I_T, Y.I_ENERGY, Y.I_MAXD, Y.I_REW, Y.I_REW + 1,
                                                      Y.I_REW + 2, Y.I_REW + 3, Y.I_NSUB, Y.I_STATUS)
_DIVERGED, _UNSAFE = float(Y.DIVERGED), float(Y.UNSAFE)


def info_arrays(info: np.ndarray) -> dict[str, np.ndarray]:
    """The info of all envs from their info blocks ``info`` (n_envs, N_INFO), as fresh arrays."""
    c = info.copy()
    n = c[:, _COUNTS].astype(np.int64)
    on = c[:, _FLAGS] > 0
    st = c[:, _STATUS]
    return {
        "t": c[:, _T], "energy": c[:, _E], "top": c[:, _TOP], "max_deflection": c[:, _MAXD],
        "u_command": c[:, _CMD], "u_saturated": c[:, _SAT], "u_quantized": c[:, _QNT],
        "u_applied": c[:, _APP], "quantizer_events": n[:, :3], "saturated_samples": n[:, 3:],
        "fault_u_h_active": on[:, :3], "fault_u_f_active": on[:, 3:], "omega": c[:, _OMEGA],
        "reward_riser": c[:, _RR], "reward_top": c[:, _RT], "reward_effort": c[:, _RE],
        "substeps": c[:, _NSUB].astype(np.int64), "diverged": st == _DIVERGED, "unsafe": st == _UNSAFE,
    }


_POS = (_TOP, _CMD, _SAT, _QNT, _APP, _COUNTS, _FLAGS, _OMEGA, _NSUB, _STATUS, _DIVERGED, _UNSAFE)
assert (_T, _E, _MAXD, _REW, _RR, _RT, _RE) == tuple(range(7))  # the leading scalars, read in one go


def info_and_reward(info_row: np.ndarray) -> tuple[dict[str, Any], float]:
    """One env's info dict (keys and units: the env docstring) and its reward before any
    termination cost, from its info block ``info_row``.

    Scalars are Python numbers; the arrays are fresh every call (views of one new copy of the
    block, never of the simulator's state), as Gymnasium asks. This runs once per env step, so
    it binds the positions locally and allocates as little as it can (one copy, two dtype
    conversions, the views, nine Python scalars).
    """
    TOP, CMD, SAT, QNT, APP, COUNTS, FLAGS, OMEGA, NSUB, STATUS, DIV, UNSAFE = _POS
    c = info_row.copy()
    t, energy, maxd, reward, r_riser, r_top, r_effort = c[:7].tolist()
    st = c.item(STATUS)
    n = c[COUNTS].astype(int)
    on = c[FLAGS].astype(bool)  # the flags are exactly 0.0 or 1.0
    return {
        "t": t, "energy": energy, "top": c[TOP], "max_deflection": maxd,
        "u_command": c[CMD], "u_saturated": c[SAT], "u_quantized": c[QNT], "u_applied": c[APP],
        "quantizer_events": n[:3], "saturated_samples": n[3:],
        "fault_u_h_active": on[:3], "fault_u_f_active": on[3:], "omega": c[OMEGA],
        "reward_riser": r_riser, "reward_top": r_top, "reward_effort": r_effort,
        "substeps": int(c.item(NSUB)), "diverged": st == DIV, "unsafe": st == UNSAFE,
    }, reward
