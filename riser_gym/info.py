"""The ``info`` of the envs, read from the kernel's info block (positions in :mod:`riser_gym.layout`).

Two levels (the env's ``info=`` argument):

* ``"standard"`` (default): time, energy, top displacement, peak deflection, commanded and applied
  force, quantizer events, the fault state (effectiveness u_h(t), bias u_f(t), omega(t)), the
  reward terms, the termination reason;
* ``"full"``: also the saturated and quantized commands, the saturation counts, the fault
  schedules' on/off flags and the substeps.

The single env builds a dict every step, and each entry costs time (the standard info is about
1.7 us of a 5.3 us step, the full one 3.3 us), so the diagnostics that only a study of the
actuator chain needs are opt-in.
:func:`info_arrays` gives the info of all envs of a simulator as arrays with a leading env axis
(the vector env); :func:`info_and_reward` one env's dict (the single env).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from riser_gym import layout as Y

INFO_LEVELS = ("standard", "full")
#: the keys that ``info="full"`` adds to the standard ones
FULL_ONLY = ("u_saturated", "u_quantized", "saturated_samples", "fault_u_h_active", "fault_u_f_active",
             "substeps")

_TOP = slice(Y.I_TOP, Y.I_TOP + 3)
_CMD, _SAT, _QNT, _APP = (slice(Y.I_LAST + 3 * k, Y.I_LAST + 3 * k + 3) for k in range(4))
_FLAGS = slice(Y.I_FAULT, Y.I_FAULT + 6)
_OMEGA = slice(Y.I_FAULT + 6, Y.I_FAULT + 9)
_UH, _UF = slice(Y.I_FAULTV, Y.I_FAULTV + 3), slice(Y.I_FAULTV + 3, Y.I_FAULTV + 6)
_EVENTS = slice(Y.I_EVENTS, Y.I_EVENTS + 3)
_SATN = slice(Y.I_SATN, Y.I_SATN + 3)
_T, _E, _MAXD, _REW, _RR, _RT, _RE, _NSUB, _STATUS = (Y.I_T, Y.I_ENERGY, Y.I_MAXD, Y.I_REW, Y.I_REW + 1,
                                                      Y.I_REW + 2, Y.I_REW + 3, Y.I_NSUB, Y.I_STATUS)
_DIVERGED, _UNSAFE = float(Y.DIVERGED), float(Y.UNSAFE)


def info_arrays(info: np.ndarray, level: str = "standard") -> dict[str, np.ndarray]:
    """The info of all envs from their info blocks ``info`` (n_envs, N_INFO), as fresh arrays."""
    c = info.copy()
    st = c[:, _STATUS]
    out = {
        "t": c[:, _T], "energy": c[:, _E], "top": c[:, _TOP], "max_deflection": c[:, _MAXD],
        "u_command": c[:, _CMD], "u_applied": c[:, _APP],
        "quantizer_events": c[:, _EVENTS].astype(np.int64),
        "fault_u_h": c[:, _UH], "fault_u_f": c[:, _UF], "omega": c[:, _OMEGA],
        "reward_riser": c[:, _RR], "reward_top": c[:, _RT], "reward_effort": c[:, _RE],
        "diverged": st == _DIVERGED, "unsafe": st == _UNSAFE,
    }
    if level == "full":
        on = c[:, _FLAGS] > 0
        out.update(u_saturated=c[:, _SAT], u_quantized=c[:, _QNT],
                   saturated_samples=c[:, _SATN].astype(np.int64), fault_u_h_active=on[:, :3],
                   fault_u_f_active=on[:, 3:], substeps=c[:, _NSUB].astype(np.int64))
    return out


_POS = (_TOP, _CMD, _APP, _EVENTS, _UH, _UF, _OMEGA, _STATUS, _DIVERGED, _UNSAFE)
assert (_T, _E, _MAXD, _REW, _RR, _RT, _RE) == tuple(range(7))  # the leading scalars, read in one go


def info_and_reward(info_row: np.ndarray) -> tuple[dict[str, Any], float]:
    """One env's standard info dict (keys and units: the env docstring) and its reward before any
    termination cost, from its info block ``info_row``.

    Scalars are Python numbers; the arrays are fresh every call (views of one new copy of the
    block, never of the simulator's state), as Gymnasium asks. This runs once per env step, so
    it binds the positions locally and allocates as little as it can.
    """
    return _standard(info_row.copy())


def _standard(c: np.ndarray) -> tuple[dict[str, Any], float]:
    TOP, CMD, APP, EVENTS, UH, UF, OMEGA, STATUS, DIV, UNSAFE = _POS
    t, energy, maxd, reward, r_riser, r_top, r_effort = c[:7].tolist()
    st = c.item(STATUS)
    return {
        "t": t, "energy": energy, "top": c[TOP], "max_deflection": maxd,
        "u_command": c[CMD], "u_applied": c[APP], "quantizer_events": c[EVENTS].astype(int),
        "fault_u_h": c[UH], "fault_u_f": c[UF], "omega": c[OMEGA],
        "reward_riser": r_riser, "reward_top": r_top, "reward_effort": r_effort,
        "diverged": st == DIV, "unsafe": st == UNSAFE,
    }, reward


def full_info_and_reward(info_row: np.ndarray) -> tuple[dict[str, Any], float]:
    """:func:`info_and_reward` plus the keys in :data:`FULL_ONLY` (``info="full"``)."""
    c = info_row.copy()
    info, reward = _standard(c)
    on = c[_FLAGS].astype(bool)  # the flags are exactly 0.0 or 1.0
    info.update(u_saturated=c[_SAT], u_quantized=c[_QNT], saturated_samples=c[_SATN].astype(int),
                fault_u_h_active=on[:3], fault_u_f_active=on[3:], substeps=int(c.item(_NSUB)))
    return info, reward
