"""numba ``njit`` with an on-disk cache that is keyed on the package sources and falls back cleanly.

numba's cache is keyed on each function's own source file, not on the module-level constants it
imports (the column layout) nor on jit flags, and ``cache=True`` raises at import when no cache
directory is writable (a read-only site-packages). So riser_gym never caches next to its sources:
it caches in ``$XDG_CACHE_HOME/riser_gym/numba/<hash of the package sources>`` (else a folder in
the temp dir), which a source change invalidates as a whole; if no folder is writable, caching is
off. ``NUMBA_CACHE_DIR`` set by the user is respected; ``RISER_GYM_NO_CACHE=1`` disables caching.
Note: this sets ``numba.config.CACHE_DIR`` for the process.
"""

from __future__ import annotations

import hashlib
import os
import tempfile
from pathlib import Path

import numba

_PKG = Path(__file__).resolve().parent


def _writable(path: Path) -> bool:
    try:
        path.mkdir(parents=True, exist_ok=True)
        with tempfile.NamedTemporaryFile(dir=path):
            pass
        return True
    except OSError:
        return False


def source_hash() -> str:
    h = hashlib.sha1(numba.__version__.encode())
    for f in sorted(_PKG.rglob("*.py")):
        h.update(f.relative_to(_PKG).as_posix().encode())
        h.update(f.read_bytes())
    return h.hexdigest()[:16]


def _cache_dir() -> str | None:
    if os.environ.get("RISER_GYM_NO_CACHE"):
        return None
    if os.environ.get("NUMBA_CACHE_DIR"):
        d = Path(os.environ["NUMBA_CACHE_DIR"])
        return str(d) if _writable(d) else None
    tag = source_hash()
    roots = [Path(os.environ.get("XDG_CACHE_HOME", Path.home() / ".cache")) / "riser_gym" / "numba",
             Path(tempfile.gettempdir()) / f"riser_gym_numba_{os.getuid()}"]
    for root in roots:
        if _writable(root / tag):
            return str(root / tag)
    return None


CACHE_DIR = _cache_dir()
CACHE = CACHE_DIR is not None
if CACHE:
    numba.config.CACHE_DIR = CACHE_DIR


def njit(*args, **kwargs):
    """``numba.njit`` with ``cache`` set by the probe above (serial unless asked otherwise)."""
    kwargs.setdefault("cache", CACHE)
    return numba.njit(*args, **kwargs)
