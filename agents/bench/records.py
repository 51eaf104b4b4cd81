"""The benchmark's episode records: one CSV line per episode (``episodes.csv``), its header, the
key that identifies an episode, and reading a file of them back (the journal a resume continues)."""

from __future__ import annotations

import csv
import io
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


def read_episodes(path: Path) -> tuple[str | None, dict]:
    """Header line and ``{(scenario, controller, seed): line}`` of the complete lines of an
    episodes.csv (a partial last line is dropped); ``(None, {})`` if there is none."""
    if not path.exists():
        return None, {}
    with open(path, newline="") as f:
        lines = f.read().splitlines(keepends=True)
    if lines and not lines[-1].endswith("\n"):
        lines.pop()
    if not lines:
        return None, {}
    header = next(csv.reader([lines[0]]))
    return lines[0], {episode_key(parse_line(header, ln)): ln for ln in lines[1:]}
