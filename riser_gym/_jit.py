"""numba ``njit`` with an on-disk cache that falls back cleanly.

``cache=True`` makes numba raise at import when no cache directory is writable
(a read-only site-packages). We probe the package folder first and, failing
that, point ``NUMBA_CACHE_DIR`` at a per-user folder; only if none is writable
is caching switched off. Set ``RISER_GYM_NO_CACHE=1`` to disable it.
"""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

import numba


def _writable(path: Path) -> bool:
    try:
        path.mkdir(parents=True, exist_ok=True)
        with tempfile.NamedTemporaryFile(dir=path):
            pass
        return True
    except OSError:
        return False


def _cache_enabled() -> bool:
    if os.environ.get("RISER_GYM_NO_CACHE"):
        return False
    if os.environ.get("NUMBA_CACHE_DIR"):
        return _writable(Path(os.environ["NUMBA_CACHE_DIR"]))
    here = Path(__file__).resolve().parent
    if _writable(here / "__pycache__"):
        return True
    fallback = Path(os.environ.get("XDG_CACHE_HOME", Path.home() / ".cache")) / "riser_gym" / "numba"
    for cand in (fallback, Path(tempfile.gettempdir()) / f"riser_gym_numba_{os.getuid()}"):
        if _writable(cand):
            os.environ["NUMBA_CACHE_DIR"] = str(cand)
            # numba reads the variable at import time; update its live config too.
            numba.config.CACHE_DIR = str(cand)
            return True
    return False


CACHE = _cache_enabled()


def njit(*args, **kwargs):
    """``numba.njit`` with ``cache`` set by the probe above (serial, no fastmath)."""
    kwargs.setdefault("cache", CACHE)
    return numba.njit(*args, **kwargs)
