"""The benchmark's figures: ``bars.png`` (RMS per scenario and controller) and ``timeseries_<scenario>.png``.

Drawn for a reader: one colour per controller, the same in every figure (Okabe-Ito, colour-blind
safe: :data:`baselines.figures.CONTROLLER_COLORS`); failed (terminated) episodes drawn as hatched,
labelled bars instead of numbers; the scenario's events (sign flip of omega, fault windows, a stuck
actuator's onset) read from the scenario's parameters and marked on every panel they concern;
omega written as what it is ("+1 → −1 at 100 s"); chattering forces as a min-max band with a
moving mean (one row per controller) instead of overlaid traces.

``draw_*`` return the matplotlib figure (for tests and notebooks); ``plot_*`` write it with
:func:`riser_gym.files.save_figure` and return the path.
"""

from __future__ import annotations

import math
import textwrap
from dataclasses import dataclass, field

import numpy as np

from baselines.figures import DIRS, controller_color, fault_text, moving_min_max_mean, omega_text
from riser_gym.files import save_figure, subplots
from riser_gym.metrics import RMS_START, rms_start

#: metrics drawn in bars.png, one panel each
BAR_METRICS = (("rms_f", "RMS f [m]"), ("rms_g", "RMS g [m]"), ("rms_h", "RMS h [m]"))
FAILED_HATCH = "////"
PARTIAL_HATCH = "xx"
#: moving window of the force envelope [s]
FORCE_WINDOW = 2.0


def _label(ctrl: str) -> str:
    from agents.bench.registry import label

    return label(ctrl)


# ---- scenario events ----------------------------------------------------------------------------


@dataclass
class Events:
    """What happens when in one scenario, per direction (f, g, h)."""

    flips: list = field(default_factory=lambda: [math.inf] * 3)  # omega_flip_time per direction [s]
    windows: list = field(default_factory=lambda: [[], [], []])  # [(t_on, t_off, label)] per direction
    onsets: list = field(default_factory=lambda: [[], [], []])  # [(t, label)]: open-ended faults
    notes: list = field(default_factory=list)  # constant conditions, as text
    omega: tuple | None = None  # fixed omega, None: drawn at reset
    u_M: tuple = (math.inf,) * 3


def _schedule_windows(s, t_end: float) -> list[tuple[float, float]]:
    out = [(a, min(b, t_end)) for a, b in s.windows if a < t_end]
    if s.period > 0:
        k = 0
        while True:
            a = s.start + k * s.period
            if a >= t_end or k > 10_000:
                break
            out.append((a, min(a + s.on_time, t_end)))
            k += 1
    return sorted(out)


def scenario_events(scenario: str | dict, t_end: float = 200.0) -> Events:
    """The events of a benchmark scenario (a name of ``SCENARIO_SUITE`` or ``SCENARIOS``, or env kwargs).

    A loss of effectiveness active all episode (the paper's u_h = 0.7) is a note, not a window.
    """
    from riser_gym.scenarios import BENCHMARK_SUITE as SCENARIO_SUITE
    from riser_gym.scenarios import build_config

    if isinstance(scenario, str):
        kw = dict(SCENARIO_SUITE.get(scenario, {"scenario": scenario}))
    else:
        kw = dict(scenario)
    keep = {k: v for k, v in kw.items() if k not in ("include_action",)}
    act = build_config(**keep).actuators
    ev = Events(omega=act.omega, u_M=tuple(act.u_M))
    # only what happens inside the plotted time is marked; a later flip is a note
    flips = [float(t) for t in act.omega_flip_time]
    ev.flips = [t if t < t_end else math.inf for t in flips]
    late = sorted({t for t in flips if math.isfinite(t) and t >= t_end})
    for d in range(3):
        s, uh = act.u_h_schedule[d], act.u_h[d]
        if uh >= 1.0:
            continue
        wins = _schedule_windows(s, t_end)
        what = "stuck (u_h = 0)" if uh == 0 else f"u_h = {uh:g}"
        if wins == [(0.0, t_end)]:
            continue  # all episode: a note (below)
        for a, b in wins:
            if b >= t_end and a > 0 and s.period == 0:
                ev.onsets[d].append((a, f"{DIRS[d]} actuator {what} from {a:g} s"))
            ev.windows[d].append((a, b, what))
    units = {"T": " N", "M": " kg"}
    ev.notes = [
        f"{k} = {v:.4g}{units.get(k, '')} (held-out physics)"
        for k, v in keep.items()
        if k != "scenario" and isinstance(v, (int, float))
    ] + fault_text(act, t_end)
    ev.notes += [f"ω flips at {t:g} s, after the plotted {t_end:g} s" for t in late]
    return ev


def mark_events(ax, ev: Events, d: int, text: bool = False, t_end: float | None = None) -> None:
    """Shade direction ``d``'s fault windows and draw its flip/onset lines on ``ax`` (gid "event:...");
    a label near the end of the axis (``t_end``) is written to the left of its line."""

    def side(t):
        left = t_end is not None and t > 0.6 * t_end
        return dict(xytext=(-3, -3), ha="right") if left else dict(xytext=(3, -3), ha="left")

    for a, b, _ in ev.windows[d]:
        ax.axvspan(a, b, color="0.55", alpha=0.18, lw=0, zorder=0, gid="event:fault")
    for t, lab in ev.onsets[d]:
        ax.axvline(t, color="#882255", ls=":", lw=1.3, zorder=3, gid="event:onset")
        if text:
            ax.annotate(
                lab,
                (t, 1.0),
                xycoords=("data", "axes fraction"),
                textcoords="offset points",
                va="top",
                fontsize=7,
                color="#882255",
                **side(t),
            )
    t = ev.flips[d]
    if math.isfinite(t):
        ax.axvline(t, color="k", ls="-.", lw=1.1, zorder=3, gid="event:flip")
        if text:
            ax.annotate(
                f"ω flips at {t:g} s",
                (t, 1.0),
                xycoords=("data", "axes fraction"),
                textcoords="offset points",
                va="top",
                fontsize=7,
                **side(t),
            )


def event_handles(ev: Events) -> list:
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch

    h = []
    if any(math.isfinite(t) for t in ev.flips):
        h.append(Line2D([], [], color="k", ls="-.", lw=1.1, label="sign flip of ω"))
    if any(ev.windows[d] for d in range(3)):
        by = {}
        for d in range(3):
            for lab in dict.fromkeys(w[2] for w in ev.windows[d]):
                by.setdefault(lab, []).append(DIRS[d])
        labs = [lab + ("" if len(ds) == 3 else f" ({', '.join(ds)})") for lab, ds in by.items()]
        h.append(Patch(color="0.55", alpha=0.3, label="fault active: " + "; ".join(labs)))
    if any(ev.onsets[d] for d in range(3)):
        h.append(Line2D([], [], color="#882255", ls=":", lw=1.3, label="fault onset"))
    return h


# ---- bars.png -----------------------------------------------------------------------------------


def _cells(summary, rows, scenarios, controllers, key):
    """(scenario, controller) -> (values of the episodes that did not fail, failed k, n)."""
    cells = {}
    for s in scenarios:
        for c in controllers:
            if rows is not None:
                rs = [r for r in rows if r["scenario"] == s and r["controller"] == c]
                if not rs:
                    continue
                ok = [
                    float(r[key]) for r in rs if not _truthy(r["terminated"]) and np.isfinite(float(r[key]))
                ]
                cells[s, c] = (ok, sum(_truthy(r["terminated"]) for r in rs), len(rs))
            else:
                e = summary.get(f"{s}|{c}")
                if e is None:
                    continue
                n = int(e["n"])
                k = int(round(float(e["terminated"][0]) * n)) if np.isfinite(e["terminated"][0]) else 0
                m = float(e[key][0])
                cells[s, c] = ([m] if k < n and np.isfinite(m) else [], k, n)
    return cells


def _truthy(v) -> bool:
    if isinstance(v, str):
        return v.strip().lower() in ("true", "1", "yes")
    return bool(v)


def draw_bars(summary, scenarios, controllers, rows=None, seconds=None, max_cols=6):
    """Figure of bars.png: one panel per scenario and direction (rows f, g, h; at most ``max_cols``
    scenarios a row of panels), one bar per controller, each panel on its own scale, so that a
    scenario of 20-35 m does not flatten one of 0.2-1.5 m.

    Bar: mean RMS over the episodes that did not fail, its value written above it (dots: each
    episode, when ``rows`` are given); a failed cell (every episode terminated) is a hatched bar to
    the top marked "failed n/n", a cell with some failures is hatched and marked "k/n failed".
    Returns the figure; ``fig.failed_cells`` lists (scenario, controller, k, n) for every cell with
    a failure, ``fig.panels`` maps (scenario, metric) to its axes.
    """
    from matplotlib.patches import Patch

    scenarios, controllers = list(scenarios), list(controllers)
    nc, ns = len(controllers), len(scenarios)
    blocks = math.ceil(ns / max(1, max_cols))
    ncols = max(1, math.ceil(ns / blocks))  # rows of panels as even as they can be (7: 4 + 3)
    panel_w = max(2.2, 0.24 * nc + 0.7)
    # legend entries of about 0.09 in a character at 8.5 pt, in as many columns (<= 5) as fit
    entry_w = 0.6 + 0.075 * max(len(_label(c)) for c in [*controllers, "some failed: mean of the others"])
    legend_cols = max(1, min(5, int((panel_w * ncols + 1.0) / entry_w)))
    legend_rows = math.ceil((nc + 2) / legend_cols)
    head = 1.3 + 0.25 * legend_rows  # inches above the panels: title, note, legend
    height = 2.3 * 3 * blocks + head + 0.3
    fig, axes = subplots(3 * blocks, ncols, figsize=(panel_w * ncols + 1.0, height), squeeze=False)
    cells = {key: _cells(summary, rows, scenarios, controllers, key) for key, _ in BAR_METRICS}
    failed_cells, panels = [], {}
    label_size = 8 if nc <= 8 else 7.5
    rotation = 0 if nc <= 6 else 90  # value labels across a wide bar, along a narrow one
    for j, s in enumerate(scenarios):
        block, col = divmod(j, ncols)
        for d, (key, ylab) in enumerate(BAR_METRICS):
            ax = axes[3 * block + d, col]
            panels[s, key] = ax
            here = {c: cells[key][s, c] for c in controllers if (s, c) in cells[key]}
            tops = [max(v[0]) for v in here.values() if v[0]]
            top = max(tops) if tops else 1.0
            for i, c in enumerate(controllers):
                if c not in here:
                    continue
                col_c = controller_color(c, controllers)
                vals, k, n = here[c]
                if d == 0 and k:
                    failed_cells.append((s, c, k, n))
                if not vals:  # every episode failed: no number to draw
                    ax.bar(i, 1.35 * top, 0.8, color="white", edgecolor=col_c, hatch=FAILED_HATCH, lw=1.0,
                           gid="failed")  # fmt: skip
                    ax.text(i, 0.6 * top, f"failed {k}/{n}", rotation=90, ha="center", va="center",
                            fontsize=label_size, color="k", gid="failed",
                            bbox=dict(boxstyle="square,pad=0.15", fc="white", ec="none", alpha=0.9))  # fmt: skip
                    continue
                m = float(np.mean(vals))
                ax.bar(i, m, 0.8, color=col_c, edgecolor="white", lw=0.5, hatch=PARTIAL_HATCH if k else None,
                       gid="failed" if k else None)  # fmt: skip
                if rows is not None and len(vals) > 1:
                    ax.plot(np.full(len(vals), i), vals, "o", ms=2.5, mfc="white", mec="k", mew=0.6, zorder=4)
                lab = f"{m:.2g}" + (f"\n{k}/{n} failed" if k else "")
                ax.text(i, max(m, max(vals)) + 0.05 * top, lab, rotation=rotation, ha="center", va="bottom",
                        fontsize=label_size, color="k" if not k else "#882255",
                        gid="failed" if k else None)  # fmt: skip
            ax.set_ylim(0, top * (1.75 if any(v[1] for v in here.values()) else 1.45))
            ax.set_xlim(-0.6, nc - 0.4)
            ax.set_xticks([])
            ax.tick_params(labelsize=8)
            ax.grid(axis="y", color="0.9", lw=0.6)
            ax.set_axisbelow(True)
            if col == 0:
                ax.set_ylabel(ylab)
            if d == 0:
                ax.set_title(s, fontsize=10, fontweight="bold")
    for j in range(ns, blocks * ncols):  # empty places of the last row of panels
        block, col = divmod(j, ncols)
        for d in range(3):
            axes[3 * block + d, col].remove()
    handles = [Patch(color=controller_color(c, controllers), label=_label(c)) for c in controllers]
    handles.append(Patch(fc="white", ec="0.3", hatch=FAILED_HATCH, label="every episode failed (no RMS)"))
    handles.append(Patch(fc="0.55", ec="white", hatch=PARTIAL_HATCH, label="some failed: mean of the others"))
    n_ep = sorted({v[2] for v in cells["rms_f"].values()})
    seeds = (
        f"{n_ep[0]} seed{'s' if n_ep[0] != 1 else ''}" if len(n_ep) == 1 else f"{n_ep[0]}-{n_ep[-1]} seeds"
    )
    secs = f"{seconds:g} s episodes, " if seconds else ""
    start = rms_start(seconds) if seconds else RMS_START
    note = (
        f"({secs}{seeds}; each panel on its own scale; bar: mean over the episodes that did not fail"
        + (", dots: each episode" if any(len(v[0]) > 1 for v in cells["rms_f"].values()) else "")
        + "; failed = terminated beyond the 50 m safety bound)"
    )
    width = max(60, int(fig.get_figwidth() * 11))  # characters of 10 pt text across the figure
    title_lines = 2 + len(textwrap.wrap(note, width)) - 1
    fig.suptitle(
        f"RMS deflection over the whole riser and t ≥ {start:g} s, per scenario and controller "
        "(rows: f, g transverse, h axial)\n" + textwrap.fill(note, width),
        fontsize=10,
        y=1 - 0.1 / height,
        va="top",
    )
    legend_top = 1 - (0.25 + 0.19 * title_lines) / height
    fig.legend(handles=handles, loc="upper center", ncol=legend_cols, fontsize=8.5,
               bbox_to_anchor=(0.5, legend_top), frameon=False)  # fmt: skip
    panels_top = legend_top - (0.2 * legend_rows + 0.1) / height
    fig.tight_layout(rect=(0, 0, 1, panels_top), h_pad=0.6)
    fig.subplots_adjust(top=panels_top - 0.3 / height)  # tight_layout leaves room for the suptitle
    fig.failed_cells = failed_cells
    fig.panels = panels
    return fig


DIRS_LONG = ("f: transverse", "g: transverse (the other direction)", "h: axial")


def plot_bars(summary, scenarios, controllers, path, rows=None, seconds=None):
    """Write :func:`draw_bars` to ``path``; return the path."""
    fig = draw_bars(summary, scenarios, controllers, rows=rows, seconds=seconds)
    save_figure(fig, path, dpi=110)
    return path


# ---- timeseries_<scenario>.png ------------------------------------------------------------------


def draw_timeseries(trajs: dict, scenario: str, seed: int = 0):
    """Figure of timeseries_<scenario>.png: one row per controller; columns: top displacements
    f_l, g_l, h_l [m] and applied forces u_f, u_g, u_h [MN] (min-max band and mean over 2 s).

    Events from the scenario's parameters: the sign flip of omega (dash-dot line), fault windows
    (grey), a stuck actuator's onset (dotted). ZeroControl, when present, is the grey reference
    in every displacement panel; a terminated episode is marked where it ended.
    """
    from matplotlib.lines import Line2D

    ctrls = list(trajs)
    any_tr = next(iter(trajs.values()))
    t_end = max(float(tr.t[-1]) for tr in trajs.values()) if len(any_tr.t) else 1.0
    t_end_nominal = max(t_end, 0.0)
    ev = scenario_events(scenario, t_end=t_end_nominal)
    n = len(ctrls)
    fig, axes = subplots(n, 6, figsize=(17, 1.75 * n + 2.3), sharex=True, squeeze=False)
    # displacement limits from the episodes that did not fail (a failed one leaves the axes, marked)
    lim = []
    for d in range(3):
        ok = [np.abs(tr.x[:, d, -1]).max() for tr in trajs.values() if not tr.terminated and len(tr.t)]
        allv = [np.abs(tr.x[:, d, -1]).max() for tr in trajs.values() if len(tr.t)]
        lim.append(1.1 * max(ok or allv or [1.0]))
    ref = trajs.get("zero")
    uM = np.asarray(any_tr.u_M, float)
    for r, c in enumerate(ctrls):
        tr = trajs[c]
        col = controller_color(c, ctrls)
        nwin = max(1, int(round(FORCE_WINDOW / tr.control_period)))
        for d in range(3):
            ax = axes[r, d]
            if ref is not None and c != "zero":
                ax.plot(ref.t, ref.x[:, d, -1], color="0.75", lw=0.7, zorder=1)
            ax.plot(tr.t, tr.x[:, d, -1], color=col, lw=0.9, zorder=2)
            ax.set_ylim(-lim[d], lim[d])
            ax.axhline(0, color="0.85", lw=0.5, zorder=0)
            mark_events(ax, ev, d, text=(r == 0), t_end=t_end)
            if tr.terminated:
                te = float(tr.t[-1])
                ax.axvline(te, color="#882255", lw=1.5, gid="failed")
                ax.text(
                    te,
                    -0.8 * lim[d],
                    f" ✕ terminated at {te:.0f} s \n (|deflection| > 50 m) ",
                    fontsize=7,
                    color="#882255",
                    va="center",
                    ha="left" if te < 0.6 * t_end else "right",
                    gid="failed",
                    bbox=dict(fc="white", ec="none", alpha=0.8, pad=1),
                )
            # forces
            ax = axes[r, 3 + d]
            u = tr.u_applied[:, d] / 1e6
            lo, hi, mean = moving_min_max_mean(u, nwin)
            ax.fill_between(tr.t, lo, hi, color=col, alpha=0.35, lw=0, zorder=1)
            ax.plot(tr.t, mean, color=col, lw=0.9, zorder=2)
            if np.isfinite(uM[d]):
                for sgn in (1, -1):
                    ax.axhline(sgn * uM[d] / 1e6, color="k", ls="--", lw=0.7, zorder=2)
                ax.set_ylim(-1.3 * uM[d] / 1e6, 1.3 * uM[d] / 1e6)
                ax.text(
                    1.0,
                    (uM[d] / 1e6) / (2.6 * uM[d] / 1e6) + 0.5,
                    "+u_M",
                    transform=ax.transAxes,
                    fontsize=6.5,
                    ha="right",
                    va="bottom",
                )
                ax.text(
                    1.0, 0.5 - 0.5 / 1.3, "−u_M", transform=ax.transAxes, fontsize=6.5, ha="right", va="top"
                )
            mark_events(ax, ev, d, text=False)
            if tr.terminated:
                ax.axvline(float(tr.t[-1]), color="#882255", lw=1.5, gid="failed")
        axes[r, 0].set_ylabel(textwrap.fill(_label(c), 16), fontsize=8, color=col, fontweight="bold")
    for d in range(3):
        axes[0, d].set_title(f"top displacement {DIRS[d]}(l, t) [m]", fontsize=9)
        axes[0, 3 + d].set_title(f"applied force u_{DIRS[d]} [MN]", fontsize=9)
        axes[-1, d].set_xlabel("t [s]")
        axes[-1, 3 + d].set_xlabel("t [s]")
    for a in axes.flat:
        a.tick_params(labelsize=7)
    axes[0, 0].set_xlim(0, t_end)  # shared: once for all (per axis, each call updates every sibling)
    omegas = {tuple(np.asarray(tr.omega, float).round(6)) for tr in trajs.values()}
    om = (
        omega_text(next(iter(omegas)), ev.flips)
        if len(omegas) == 1
        else "differs between rows: " + "; ".join(omega_text(o, ev.flips) for o in sorted(omegas))
    )
    drawn = (
        " (drawn at reset from the seed, unknown to the controllers)"
        if ev.omega is None
        else " (unknown to the controllers)"
    )
    cond = [f"ω = {om}{drawn}"]
    if np.all(np.isfinite(uM)):
        cond.append(
            "u_M = "
            + (
                f"{uM[0] / 1e6:g} MN"
                if np.all(uM == uM[0])
                else ", ".join(f"{v / 1e6:g}" for v in uM) + " MN"
            )
        )
    cond += ev.notes
    fig.suptitle(
        f"Scenario {scenario}, seed {seed}: " + "; ".join(cond), fontsize=10, y=1 - 0.08 / (1.75 * n + 2.3)
    )
    handles = [Line2D([], [], color=controller_color(c, ctrls), lw=2, label=_label(c)) for c in ctrls]
    if ref is not None and n > 1:
        handles.append(Line2D([], [], color="0.75", lw=1, label="ZeroControl (reference)"))
    handles.append(Line2D([], [], color="k", ls="--", lw=0.7, label="±u_M (saturation bound)"))
    handles += event_handles(ev)
    handles.append(
        Line2D(
            [],
            [],
            color="0.4",
            lw=6,
            alpha=0.35,
            label=f"force: min-max over {FORCE_WINDOW:g} s (band), mean (line)",
        )
    )
    fig.legend(handles=handles, loc="lower center", ncol=min(5, len(handles)), fontsize=8, frameon=False)
    rows_legend = math.ceil(len(handles) / 5)
    height = 1.75 * n + 2.3
    fig.tight_layout(rect=(0, (0.1 + 0.2 * rows_legend) / height, 1, 1 - 0.3 / height))
    fig.events = ev
    return fig


def plot_timeseries(trajs: dict, scenario: str, path, seed: int = 0):
    """Write :func:`draw_timeseries` to ``path``; return the path."""
    fig = draw_timeseries(trajs, scenario, seed=seed)
    save_figure(fig, path, dpi=110)
    return path
