"""A run's training curve (``curve.png``): the episode log and the periodic evaluations."""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np

from riser_gym.files import save_figure


def plot_curve(run: str | Path) -> Path | None:
    """Training curve: monitor episode returns (dots, and their moving median) and the periodic
    deterministic evaluations, on a symlog axis with labelled ticks at 1, 2, 5 x 10^k (a narrow
    range: 1-9 x 10^k, or linear steps)."""
    from matplotlib.ticker import FixedLocator, FuncFormatter, MaxNLocator, NullLocator

    from riser_gym.files import subplots

    run = Path(run)
    fig, ax = subplots(figsize=(7, 4))
    ys = []
    mon = run / "monitor.csv"
    if mon.exists():
        with open(mon, newline="") as f:
            rows = [r for r in csv.reader(f) if r and not r[0].startswith("#")][1:]
        if rows:
            r = np.array([float(x[0]) for x in rows])
            steps = np.cumsum([float(x[1]) for x in rows])
            ax.plot(steps, r, ".", ms=2.5, alpha=0.35, color="#8C8C8C", label="training episode (return)")
            k = max(1, min(51, len(r) // 10) | 1)
            if len(r) >= 5:
                med = np.array([np.median(r[max(0, i - k // 2) : i + k // 2 + 1]) for i in range(len(r))])
                ax.plot(steps, med, "-", lw=1.2, color="k", label=f"training: moving median of {k} episodes")
            ys.append(r)
    ev = run / "evaluations.npz"
    if ev.exists():
        d = np.load(ev)
        res = d["results"].mean(axis=1)
        ax.plot(d["timesteps"], res, "-o", ms=3.5, color="#D55E00", label="evaluation (deterministic, mean)")
        ys.append(res)
    ax.set_xlabel("environment steps")
    ax.set_ylabel("episode return (symlog scale)")
    y = np.concatenate(ys) if ys else np.array([-1.0, 1.0])
    y = y[np.isfinite(y)] if np.isfinite(y).any() else np.array([-1.0, 1.0])
    lo, hi = float(y.min()), float(y.max())
    mag = max(abs(lo), abs(hi), 1.0)
    linthresh = max(1.0, 10.0 ** np.floor(np.log10(mag)) / 100)  # below the data: all of it on the log part
    ax.set_yscale("symlog", linthresh=linthresh)  # early failures cost ~1e5, good policies ~ -500
    ylo, yhi = ax.get_ylim()  # the data's range with matplotlib's margins
    # 1, 2, 5 x 10^k from the smallest return up, none inside half the linear band but 0 (crowded)
    small = max(float(np.abs(y).min()), linthresh / 2)
    decades = range(int(np.floor(np.log10(small))), int(np.ceil(np.log10(mag))) + 1)
    inside, decimals = [], 0
    for mantissas in ((1, 2, 5), range(1, 10)):  # a narrow range: 1-9 x 10^k
        ticks = {s * m * 10.0**e for s in (1, -1) for m in mantissas for e in decades} | {0.0}
        inside = [t for t in ticks if ylo <= t <= yhi and (t == 0 or abs(t) >= linthresh / 2)]
        if len(inside) >= 4:
            break
    if len(inside) < 3:  # narrower still: linear steps of 1, 2, 2.5, 5 x 10^k
        steps = MaxNLocator(5).tick_values(ylo, yhi)
        inside = [float(t) for t in steps if ylo <= t <= yhi]
        step = float(steps[1] - steps[0])
        decimals = next((d for d in range(12) if abs(round(step, d) - step) <= 1e-9 * step), 12)
    ax.yaxis.set_major_locator(FixedLocator(sorted(inside)))
    ax.set_ylim(ylo, yhi)
    ax.yaxis.set_minor_locator(NullLocator())
    ax.yaxis.set_major_formatter(
        FuncFormatter(
            lambda v, _: (
                f"{v:,.{decimals}f}".replace("-", "\u2212")
                if abs(v) >= 1 or v == 0
                else f"{v:g}".replace("-", "\u2212")
            )
        )
    )
    ax.grid(axis="y", color="0.9", lw=0.6)
    ax.set_axisbelow(True)
    ax.set_title(f"{run.name}: training curve", fontsize=10)
    if ys:
        ax.legend(fontsize=7.5, loc="best")
    else:  # a run shorter than one episode, without evaluations
        ax.text(0.5, 0.5, "no finished episode or evaluation yet", ha="center", transform=ax.transAxes)
    fig.tight_layout()
    path = run / "curve.png"
    save_figure(fig, path, dpi=100)
    return path
