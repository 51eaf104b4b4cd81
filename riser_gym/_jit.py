"""numba ``njit`` with an on-disk cache in a folder only the current user can write.

numba unpickles the index files it finds in its cache folder, so a folder another user can write
would let them run code in this process. The cache therefore goes only to a folder that is owned
by the current user and writable by nobody else (created 0700), never relative to the working
directory:

* ``NUMBA_CACHE_DIR`` if the user set it (checked the same way);
* else ``$XDG_CACHE_HOME/riser_gym/numba/<tag>`` (``XDG_CACHE_HOME`` only if absolute, else
  ``~/.cache``), else ``$TMPDIR/riser_gym_numba_<uid>/<tag>``.

``<tag>`` hashes the package sources, the numba version and the numba flags that change the
generated code (``NUMBA_BOUNDSCHECK``, fastmath, debug), which numba's own cache key leaves out.
If no folder qualifies, caching is off, with one warning. ``RISER_GYM_NO_CACHE=1`` turns it off
silently. Nothing of this happens at import: :func:`ensure_cache` runs before the first compile.
"""

from __future__ import annotations

import hashlib
import os
import stat
import tempfile
import warnings
from pathlib import Path

import numba

_PKG = Path(__file__).resolve().parent


def unsafe_component(path: Path) -> str | None:
    """None if nobody but this user and root can change what ``path`` points to, else why not.

    Every component of the path as written and of the path its links resolve to is checked
    without following links (``lstat``): each must be owned by this user or root, and a folder
    must not be writable by group or others unless it is sticky (``/tmp``: others cannot rename
    or delete what is not theirs); otherwise a link or a parent could be swapped after the check."""
    if not hasattr(os, "getuid"):
        return None
    uid = os.getuid()
    path = Path(os.path.abspath(path))
    for p in dict.fromkeys([*reversed(path.parents), path, *reversed(Path(os.path.realpath(path)).parents)]):
        try:
            st = os.lstat(p)
        except OSError:
            continue  # not there yet: created below a checked parent
        if st.st_uid not in (uid, 0):
            kind = "link" if stat.S_ISLNK(st.st_mode) else "folder"
            return f"{kind} {p} is owned by uid {st.st_uid}, not by this user (uid {uid}) or root"
        sticky = st.st_mode & stat.S_ISVTX
        if stat.S_ISDIR(st.st_mode) and st.st_mode & (stat.S_IWGRP | stat.S_IWOTH) and not sticky:
            return f"folder {p} on its path is writable by other users (mode {stat.S_IMODE(st.st_mode):o}, not sticky)"
    return None


def private_dir(path: Path) -> str | None:
    """Create ``path`` (mode 0700) if missing; None if it is usable as a private cache folder,
    else the reason it is not (not owned by this user, writable by others, not a folder, a
    link or parent on its path that someone else could swap: :func:`unsafe_component`)."""
    why = unsafe_component(path)  # before anything is created below it
    if why:
        return why
    try:
        path.mkdir(mode=0o700, parents=True, exist_ok=True)
        st = os.stat(path)  # follows a symlink: the target is what numba would read
    except OSError as e:
        return f"cannot create it ({e.strerror})"
    why = unsafe_component(path)  # the links it may be made of now exist
    if why:
        return why
    if not stat.S_ISDIR(st.st_mode):
        return "not a folder"
    if hasattr(os, "getuid") and st.st_uid != os.getuid():
        return f"owned by uid {st.st_uid}, not by this user (uid {os.getuid()})"
    if st.st_mode & (stat.S_IWGRP | stat.S_IWOTH):
        return f"writable by other users (mode {stat.S_IMODE(st.st_mode):o})"
    if not os.access(path, os.W_OK | os.X_OK):
        return "not writable"
    return None


def code_flags() -> str:
    """The numba settings that change the compiled code but not numba's cache key."""
    c = numba.config
    return f"boundscheck={c.BOUNDSCHECK} debug={c.DEBUGINFO_DEFAULT} opt={c.OPT}"


def source_hash() -> str:
    h = hashlib.sha1(f"{numba.__version__} {code_flags()}".encode())
    for f in sorted(_PKG.rglob("*.py")):
        h.update(f.relative_to(_PKG).as_posix().encode())
        h.update(f.read_bytes())
    return h.hexdigest()[:16]


def _candidates() -> list[list[Path]]:
    """Each candidate: the folders that must be private, outermost first; the last is the cache."""
    if os.environ.get("NUMBA_CACHE_DIR"):
        d = Path(os.environ["NUMBA_CACHE_DIR"]).expanduser()
        return [[d]] if d.is_absolute() else []
    tag = source_hash()
    xdg = os.environ.get("XDG_CACHE_HOME", "")
    base = Path(xdg) if xdg and Path(xdg).is_absolute() else Path.home() / ".cache"
    out = [[base / "riser_gym", base / "riser_gym" / "numba", base / "riser_gym" / "numba" / tag]]
    if hasattr(os, "getuid"):
        tmp = Path(tempfile.gettempdir()) / f"riser_gym_numba_{os.getuid()}"
        out.append([tmp, tmp / tag])
    return [c for c in out if c[0].is_absolute()]


def _cache_dir() -> str | None:
    if os.environ.get("RISER_GYM_NO_CACHE"):
        return None
    reasons = []
    for chain in _candidates():
        for d in chain:  # outermost first: nothing is created inside a folder that failed
            why = private_dir(d)
            if why:
                reasons.append(f"{d}: {why}")
                break
        else:  # the real path: numba reads no link that is swapped later
            return os.path.realpath(chain[-1])
    if not reasons:
        reasons.append(f"NUMBA_CACHE_DIR={os.environ.get('NUMBA_CACHE_DIR')!r} is not an absolute path")
    warnings.warn(
        "riser_gym: numba caching is off (every new process compiles the kernel again); no "
        f"private cache folder: {'; '.join(reasons)}. Set NUMBA_CACHE_DIR to an absolute "
        "folder that only you can write.",
        RuntimeWarning,
        stacklevel=2,
    )
    return None


_DISPATCHERS: list = []
_STATE: dict = {}


def ensure_cache() -> str | None:
    """Choose the cache folder (once per process) and turn caching on for every riser_gym
    function; returns the folder or None (caching off). Called before the first compile (by
    :class:`~riser_gym.simulator.Simulator` and the actuator components), so importing riser_gym
    touches no folder. The folder becomes ``numba.config.CACHE_DIR`` for the process."""
    if "dir" not in _STATE:
        _STATE["dir"] = _cache_dir()
        if _STATE["dir"] is not None:
            numba.config.CACHE_DIR = _STATE["dir"]
    if _STATE["dir"] is not None:
        while _DISPATCHERS:
            _DISPATCHERS.pop().enable_caching()
    return _STATE["dir"]


def njit(*args, **kwargs):
    """``numba.njit`` with ``error_model="numpy"``; on-disk caching is switched on by :func:`ensure_cache` before first use
    (not for ``parallel=True`` functions and their callers marked ``cache=False``, which compile
    in every process)."""
    if args and callable(args[0]) and len(args) == 1 and not kwargs:
        return njit()(args[0])

    cache = kwargs.pop("cache", True)
    # a float division by zero gives inf/nan (caught as a divergence) instead of raising, and
    # loops with divisions can vectorise
    kwargs.setdefault("error_model", "numpy")

    def wrap(fn):
        disp = numba.njit(**kwargs)(fn)
        if kwargs.get("parallel") or cache is False:
            # never cached: a cached parallel kernel loaded by a later process crashed it
            # (segfault in the batched env's parallel step, seen here with numba 0.68.1); a caller
            # of a parallel function passes cache=False, its code embeds the parallel one
            return disp
        _DISPATCHERS.append(disp)
        if _STATE.get("dir"):
            ensure_cache()
        return disp

    return wrap


#: numba's threading layers, fastest fork-safe first (TBB: fork-safe and thread-safe; workqueue:
#: fork-safe, no speed-up on small machines; GNU OpenMP: fast, but a child forked after it ran dies)
THREADING_PRIORITY = ["tbb", "workqueue", "omp"]


def load_tbb() -> str | None:
    """Make numba's TBB layer loadable; the library's path, or None where there is none.

    numba's ``tbbpool`` extension links ``libtbb.so.12`` with no search path of its own, and the
    ``tbb`` wheel (``pip install tbb``) puts that library in ``<sys.prefix>/lib``, which the
    dynamic loader does not search in a virtual environment: there numba reports TBB as missing
    although it is installed. Loading the library from there first (globally) lets numba's
    extension find it. Nothing happens where the loader already finds it or there is none."""
    import ctypes
    import sys

    for prefix in dict.fromkeys([sys.prefix, sys.base_prefix, os.environ.get("CONDA_PREFIX", "")]):
        if not prefix:
            continue
        lib = Path(prefix) / "lib" / "libtbb.so.12"
        if lib.is_file():
            try:
                ctypes.CDLL(str(lib), mode=getattr(ctypes, "RTLD_GLOBAL", 0))
            except OSError:
                continue
            return str(lib)
    return None


def prefer_fork_safe_threads() -> None:
    """Before numba's first parallel launch: TBB first (loaded by :func:`load_tbb` where the
    ``tbb`` wheel is installed), then the fork-safe ``workqueue``, GNU OpenMP last, unless the
    user chose a layer (``NUMBA_THREADING_LAYER`` or ``NUMBA_THREADING_LAYER_PRIORITY``). Once a
    layer is running it stays for the process."""
    from numba.np.ufunc import parallel as npp

    if os.environ.get("NUMBA_THREADING_LAYER") or os.environ.get("NUMBA_THREADING_LAYER_PRIORITY"):
        return
    if getattr(npp, "_is_initialized", False) or numba.config.THREADING_LAYER != "default":
        return
    load_tbb()
    numba.config.THREADING_LAYER_PRIORITY = list(THREADING_PRIORITY)
