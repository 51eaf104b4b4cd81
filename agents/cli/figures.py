"""``riser-gym figures``."""

from __future__ import annotations

from pathlib import Path

from agents.cli.common import command


def run(a):
    from baselines.figures import paper_figures

    if Path(a.out).exists() and not Path(a.out).is_dir():
        raise ValueError(f"--out {a.out} is a file; allowed: a folder (it is created if missing)")
    for p in paper_figures(a.out, seed=a.seed):
        print(p)


def add(sub) -> None:
    f = command(sub, "figures", "reproduce the paper's Figs. 3-14 for this model as PNG files")
    f.add_argument("--out", default="figures", help="output folder")
    f.add_argument("--seed", type=int, default=0, help="reset seed")
    f.set_defaults(fn=run)
