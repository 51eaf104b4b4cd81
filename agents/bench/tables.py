"""The benchmark's tables: per-episode rows to summaries (mean and 95 % t-interval) and Markdown."""

from __future__ import annotations

import math

import numpy as np

from agents.bench.registry import label

METRICS = (
    "rms_f",
    "rms_g",
    "rms_h",
    "vib_rms_f",
    "peak_top_after_t0",
    "settling_time",
    "control_energy",
    "peak_u_over_uM",
    "saturation_fraction",
    "quantizer_events_per_s",
    "return",
    "terminated",
)


def t_interval(x) -> tuple[float, float]:
    """Mean and half-width of the 95 % Student-t interval (nan half-width for one sample)."""
    from scipy import stats

    x = np.asarray([v for v in x if v is not None and np.isfinite(v)], dtype=float)
    if len(x) == 0:
        return float("nan"), float("nan")
    if len(x) == 1:
        return float(x[0]), float("nan")
    half = stats.t.ppf(0.975, len(x) - 1) * x.std(ddof=1) / math.sqrt(len(x))
    return float(x.mean()), float(half)


def summarize(rows: list[dict]) -> dict:
    out = {}
    for r in rows:
        out.setdefault((r["scenario"], r["controller"]), []).append(r)
    summary = {}
    for (scen, ctrl), rs in out.items():
        s = {"n": len(rs)}
        for k in METRICS:
            vals = [float(r[k]) for r in rs]
            s[k] = t_interval(vals)
        s["diverged"] = sum(bool(r["diverged"]) for r in rs)
        summary[f"{scen}|{ctrl}"] = s
    return summary


def _fmt(m, h, digits=3):
    if not np.isfinite(m):
        return "n/a"
    return f"{m:.{digits}g}" if not np.isfinite(h) else f"{m:.{digits}g} ± {h:.2g}"


def markdown(summary: dict, scenarios, controllers, labels: dict | None = None) -> str:
    cols = [
        ("rms_f", "RMS f [m]"),
        ("rms_g", "RMS g [m]"),
        ("rms_h", "RMS h [m]"),
        ("vib_rms_f", "vib. RMS f [m]"),
        ("peak_top_after_t0", "peak top [m]"),
        ("settling_time", "settling [s]"),
        ("control_energy", "ctrl energy [N² s]"),
        ("peak_u_over_uM", "peak \\|u\\|/u_M"),  # "|" escaped: a table cell
        ("saturation_fraction", "sat. frac."),
        ("quantizer_events_per_s", "quant. ev/s"),
        ("return", "return"),
        ("terminated", "terminated"),
    ]
    lines = []
    for scen in scenarios:
        lines.append(f"\n### {scen}\n")
        lines.append("| controller | " + " | ".join(c[1] for c in cols) + " |")
        lines.append("|---" * (len(cols) + 1) + "|")
        for ctrl in controllers:
            s = summary.get(f"{scen}|{ctrl}")
            if s is None:
                continue
            cells = [_fmt(*s[k]) for k, _ in cols]
            lines.append(f"| {label(ctrl, labels)} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def compact_markdown(rows: list[dict], scenarios, controllers, labels: dict | None = None) -> str:
    """Scenario x controller: mean transverse RMS (f, g) over the riser and t >= 100 s [m],
    mean RMS h, and how many episodes terminated (their RMS counts only if they reached 100 s)."""
    head = "| scenario | " + " | ".join(label(c, labels) for c in controllers) + " |"
    lines = [head, "|---" * (len(controllers) + 1) + "|"]
    for scen in scenarios:
        cells = []
        for c in controllers:
            rs = [r for r in rows if r["scenario"] == scen and r["controller"] == c]
            fg = [0.5 * (r["rms_f"] + r["rms_g"]) for r in rs if np.isfinite(r["rms_f"])]
            hh = [r["rms_h"] for r in rs if np.isfinite(r["rms_h"])]
            term = sum(bool(r["terminated"]) for r in rs)
            txt = (f"{np.mean(fg):.2f} / {np.mean(hh):.2f}" if fg else "-") + (
                f" ({term}/{len(rs)} failed)" if term else ""
            )
            cells.append(txt)
        lines.append(f"| {scen} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"
