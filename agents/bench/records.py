"""The benchmark's episode records: one CSV line per episode (``episodes.csv``), its header, the
key that identifies an episode, and reading a file of them back (the journal a resume continues)."""

from __future__ import annotations

import csv
import io
import math
import os
import stat
from pathlib import Path

from agents.bench.jobs import Job


def episode_key(job_or_row) -> tuple[str, str, int]:
    if isinstance(job_or_row, Job):
        return job_or_row.scenario, job_or_row.controller, job_or_row.seed
    return job_or_row["scenario"], job_or_row["controller"], int(job_or_row["seed"])


def csv_line(values) -> str:
    buf = io.StringIO()
    csv.writer(buf).writerow(values)  # ends in "\r\n", as csv.DictWriter wrote episodes.csv before
    return buf.getvalue()


def episode_fields(m: dict) -> list[str]:
    first = ["controller", "scenario", "seed", "omega"]
    return first + [k for k in m if k not in first]


def episode_line(fields_: list[str], m: dict) -> str:
    return csv_line(" ".join(f"{v:+.0f}" for v in m[k]) if k == "omega" else m[k] for k in fields_)


def parse_value(key: str, text: str):
    if key in ("controller", "scenario"):
        return text
    if key == "seed":
        return int(text)
    if key == "omega":
        return [float(v) for v in text.split()]
    if text in ("True", "False"):
        return text == "True"
    try:
        return float(text)
    except ValueError:
        return text


def parse_line(header: list[str], line: str) -> dict:
    return {k: parse_value(k, v) for k, v in zip(header, next(csv.reader([line])))}


def _lines(path: Path) -> list[str]:
    with open(path, newline="", errors="replace") as f:
        lines = f.read().splitlines(keepends=True)
    if lines and not lines[-1].endswith("\n"):
        lines.pop()  # a partial last line: the write an interrupt cut short
    return lines


def _key_of(header: list[str], line: str):
    """The episode key of ``line``, or None if it has none (a damaged line)."""
    try:
        return episode_key(parse_line(header, line))
    except (KeyError, ValueError, TypeError, csv.Error):
        return None


def read_episodes(path: Path) -> tuple[str | None, dict]:
    """Header line and ``{(scenario, controller, seed): line}`` of the complete lines of an
    episodes.csv (a partial last line, and a line without a readable key, are dropped);
    ``(None, {})`` if there is none (or the path is not a regular file: it is never opened)."""
    try:
        if not stat.S_ISREG(os.lstat(path).st_mode):
            return None, {}
    except OSError:
        return None, {}
    lines = _lines(path)
    if not lines:
        return None, {}
    try:
        header = next(csv.reader([lines[0]]))
    except csv.Error:
        return None, {}
    keyed = ((_key_of(header, ln), ln) for ln in lines[1:])
    return lines[0], {k: ln for k, ln in keyed if k is not None}


#: the first columns of every episodes.csv, in this order
KEY_COLUMNS = ("controller", "scenario", "seed", "omega")


def row_problem(header: list[str], line: str, keys=None) -> str | None:
    """None if ``line`` is a valid episode row under ``header``, else what is wrong with it: a
    line that is not CSV (a NUL byte), another number of fields than the header, a seed that is
    not an integer, an omega that is not numbers, a metric that is neither ``True``/``False``
    nor a number (``nan`` is one: an undefined metric such as a settling time never reached;
    ``inf`` is not: no metric is infinite), or, with ``keys``, an episode not among them."""
    try:
        values = next(csv.reader([line]))
    except (csv.Error, StopIteration) as e:
        return f"not a CSV line ({e})"
    if len(values) != len(header):
        return f"{len(values)} fields, the header has {len(header)}"
    row = dict(zip(header, values))
    if not row["controller"] or not row["scenario"]:
        return "an empty controller or scenario"
    try:
        int(row["seed"])
        omega = [float(v) for v in row["omega"].split()]
    except ValueError:
        return f"seed {row['seed']!r} or omega {row['omega']!r} is not a number"
    if not omega or not all(math.isfinite(v) for v in omega):
        return f"omega {row['omega']!r} is not finite numbers"
    for k in header[len(KEY_COLUMNS) :]:
        v = row[k]
        if v in ("True", "False"):
            continue
        try:
            x = float(v)
        except ValueError:
            return f"{k}={v!r} is not a number"
        if math.isinf(x):
            return f"{k}={v!r} is infinite"
    if keys is not None and episode_key(parse_line(header, line)) not in keys:
        return "not an episode of this run"
    return None


def header_problem(header: list[str]) -> str | None:
    """None if ``header`` is a valid episodes.csv header, else what is wrong with it."""
    if tuple(header[: len(KEY_COLUMNS)]) != KEY_COLUMNS:
        return f"its first columns are not {','.join(KEY_COLUMNS)}"
    if len(set(header)) < len(header) or not all(h.strip() for h in header):
        return "a column name is empty or repeated"
    return None


def check_episodes(path: Path, keys=None) -> tuple[str | None, dict, list[str], list[str]]:
    """An episodes.csv validated line by line for a resume: ``(header line, {key: line} of the
    valid rows, the invalid lines, why they are invalid)``. A header that is invalid makes every
    line invalid (the header itself included); a key seen twice keeps its last valid line. The
    file is read only if it is a regular file (not a symlink, a FIFO or a device)."""
    try:
        if not stat.S_ISREG(os.lstat(path).st_mode):
            raise ValueError("not a regular file")
    except FileNotFoundError:
        return None, {}, [], []
    lines = _lines(path)
    if not lines:
        return None, {}, [], []
    try:
        header = next(csv.reader([lines[0]]))
        why = header_problem(header)
    except csv.Error as e:
        why = f"not a CSV line ({e})"
    if why:
        return None, {}, lines, [f"header: {why}"]
    done, bad, reasons = {}, [], []
    for ln in lines[1:]:
        why = row_problem(header, ln, keys)
        if why is None:
            k = episode_key(parse_line(header, ln))
            if k in done:
                bad.append(done[k])
                reasons.append(f"{k}: a repeated episode")
            done[k] = ln
        else:
            bad.append(ln)
            reasons.append(why)
    return lines[0], done, bad, reasons
