"""Initial shapes of the riser (all three directions), clamp compatible where stated."""

from __future__ import annotations

import numpy as np

INITIAL_SHAPES = ("paper", "rest", "smooth", "static")


def initial_state(kind: str, amplitude, n_cells: int, l: float, riser=None, loads=None):
    """(x0, v0), each (3, n_cells + 1), at rest.

    ``kind``:
      * ``"paper"``: x = A z / l (the paper's 4 z / l with A = 4 m);
      * ``"rest"``: x = 0;
      * ``"smooth"``: x = A (1 - cos(pi z / (2 l))): zero slope at the clamp, zero curvature at the top;
      * ``"static"``: the static equilibrium under the mean loads of ``riser`` and ``loads``
        (:func:`riser_gym.statics.static_state`; ``amplitude`` is not used).
    ``amplitude`` [m] is a scalar or one value per direction (f, g, h).
    """
    if kind not in INITIAL_SHAPES:
        raise ValueError(f"initial_shape={kind!r} is unknown; allowed: {list(INITIAL_SHAPES)}")
    if kind == "static":
        from riser_gym.statics import static_state

        x0 = np.array(static_state(riser, loads, int(n_cells)))
        return x0, np.zeros_like(x0)
    amp = np.broadcast_to(np.asarray(amplitude, dtype=np.float64), (3,))
    if not np.all(np.isfinite(amp)):
        raise ValueError(f"initial_amplitude={amplitude!r} must be finite")
    z = np.linspace(0.0, l, n_cells + 1)
    if kind == "paper":
        shape = z / l
    elif kind == "smooth":
        shape = 1.0 - np.cos(0.5 * np.pi * z / l)
    else:
        shape = np.zeros_like(z)
    x0 = amp[:, None] * shape[None, :]
    return x0, np.zeros_like(x0)
