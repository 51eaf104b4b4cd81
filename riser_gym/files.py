"""Safe output files for long jobs: atomic replacement, appends that never follow a symlink,
and output folders that are refused when they already hold results.

Every writer here replaces or appends to a path itself, never the target of a symlink planted
at that path: :func:`atomic_write` writes a temporary file in the same folder and renames it over
the path (a symlink there is replaced, not followed); :func:`append_line` opens with
``O_NOFOLLOW``. :func:`prepare_out_dir` refuses a folder that is a symlink.
"""

from __future__ import annotations

import os
import shutil
import tempfile
from collections.abc import Iterable
from pathlib import Path

__all__ = ["OutputExists", "append_line", "atomic_write", "prepare_out_dir", "save_figure"]


class OutputExists(ValueError):
    """An output folder already holds results and neither resume nor force was asked for."""


def _no_symlink(path: Path, what: str) -> None:
    if path.is_symlink():
        raise ValueError(
            f"{what} {path} is a symlink; riser-gym does not write through symlinks (give the real folder)"
        )


def atomic_write(path: str | Path, data: bytes | str) -> Path:
    """Write ``data`` to ``path`` all at once: readers see the old file or the new one, never a part.

    A symlink at ``path`` is replaced by the new file (its target is untouched).
    """
    path = Path(path)
    _no_symlink(path.parent, "folder")
    raw = data.encode() if isinstance(data, str) else data
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(raw)
            f.flush()
            os.fsync(f.fileno())
        os.chmod(tmp, 0o644)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path


def append_line(path: str | Path, line: str) -> None:
    """Append one line (newline added) with a single write and fsync; refuses a symlink at ``path``."""
    path = Path(path)
    flags = os.O_WRONLY | os.O_APPEND | os.O_CREAT | getattr(os, "O_NOFOLLOW", 0)
    try:
        fd = os.open(path, flags, 0o644)
    except OSError as e:
        if path.is_symlink():
            raise ValueError(f"{path} is a symlink; riser-gym does not write through symlinks") from None
        raise e
    try:
        os.write(fd, (line.rstrip("\n") + "\n").encode())
        os.fsync(fd)
    finally:
        os.close(fd)


def save_figure(fig, path: str | Path, **kwargs) -> Path:
    """``fig.savefig`` through :func:`atomic_write` (format from the suffix of ``path``)."""
    import io

    path = Path(path)
    buf = io.BytesIO()
    fig.savefig(buf, format=path.suffix.lstrip(".") or "png", **kwargs)
    return atomic_write(path, buf.getvalue())


def prepare_out_dir(
    out: str | Path,
    *,
    resume: bool = False,
    force: bool = False,
    outputs: Iterable[str] = (),
    what: str = "--out",
) -> Path:
    """Create or check an output folder before a long job writes to it.

    A folder that holds files is refused (:class:`OutputExists`) unless ``resume`` (keep them) or
    ``force`` (delete the job's own ``outputs``, glob patterns relative to the folder, first; other
    files are left alone). A symlink, a file, or a folder that cannot be created is a ValueError.
    """
    out = Path(out)
    _no_symlink(out, what)
    if out.exists() and not out.is_dir():
        raise ValueError(f"{what} {out} is a file; allowed: a folder (it is created if missing)")
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise ValueError(f"{what} {out} cannot be created: {e.strerror}") from None
    if not os.access(out, os.W_OK | os.X_OK):
        raise ValueError(f"{what} {out} is not writable")
    if resume:
        return out
    if force:
        for pattern in outputs:
            for p in out.glob(pattern):
                if p.is_dir() and not p.is_symlink():
                    shutil.rmtree(p)
                else:
                    p.unlink()
        return out
    if any(out.iterdir()):
        raise OutputExists(
            f"{what} {out} already holds files; pass --resume to continue that run, --force to "
            f"replace its results, or {what} NEWDIR (a new or empty folder) for a new run"
        )
    return out


def subplots(nrows: int = 1, ncols: int = 1, figsize=None, **kwargs):
    """``(fig, axes)`` like ``pyplot.subplots``, on a ``matplotlib.figure.Figure`` that belongs to no
    pyplot window (no backend is chosen or changed; write it with :func:`save_figure`)."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=figsize)
    return fig, fig.subplots(nrows, ncols, **kwargs)
