"""Initial shapes of the riser (all three directions), clamp compatible where stated."""

from __future__ import annotations

import numpy as np

INITIAL_SHAPES = ("paper", "rest", "smooth")


def initial_state(kind: str, amplitude, n_cells: int, l: float):
    """(x0, v0), each (3, n_cells + 1), at rest.

    ``kind``:
      * ``"paper"``: x = A z / l (the paper's 4 z / l with A = 4 m);
      * ``"rest"``: x = 0;
      * ``"smooth"``: x = A (1 - cos(pi z / (2 l))): zero slope at the clamp, zero curvature at the top.
    ``amplitude`` [m] is a scalar or one value per direction (f, g, h).
    """
    if kind not in INITIAL_SHAPES:
        raise ValueError(f"initial_shape={kind!r} is unknown; allowed: {list(INITIAL_SHAPES)}")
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
