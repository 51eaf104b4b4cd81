"""Kernel throughput: node-substeps/s and control steps/s on one thread, per n_cells and plant model.

A node-substep is one Verlet substep of one free node (all three directions). Runs the
paper's scenario (loads, actuator chain) with zero commands from the paper's initial shape, on
the paper's model and on the scenario modifiers ``exact``, ``morison`` and ``realistic``
(riser_gym.scenarios.MODIFIERS); the ratio column is node-substeps/s relative to the paper's
model at the same n_cells, measured in the same run (rounds interleaved).

    python benchmarks/kernel_speed.py [--seconds 1] [--rounds 3]
    python benchmarks/kernel_speed.py --compare ../old-checkout   # the paper's model, this tree vs another

``--compare`` runs the paper's model at n_cells = 100 in fresh processes, alternating between this
checkout and the other one (e.g. ``git worktree add ../old-checkout <rev>``), and prints the ratio of
the medians.
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

os.environ.setdefault("NUMBA_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")

import numpy as np  # noqa: E402

from riser_gym.initial import initial_state  # noqa: E402
from riser_gym.params import LoadParams, NumericsParams, RiserParams  # noqa: E402
from riser_gym.scenarios import MODIFIER_SEP, build_config  # noqa: E402
from riser_gym.simulator import Simulator  # noqa: E402

MODELS = ("paper", "exact", "morison", "realistic")


def records(model: str) -> tuple[RiserParams, LoadParams]:
    """The riser and load records of the ``paper`` scenario on the paper's model or a modifier's."""
    cfg = build_config("paper" if model == "paper" else f"paper{MODIFIER_SEP}{model}")
    return cfg.riser, cfg.loads


def measure(n_cells: int, n_envs: int, seconds: float, model: str = "paper") -> dict:
    sim = Simulator(n_envs, NumericsParams(n_cells=n_cells))
    riser, loads = records(model)
    x0, v0 = initial_state("paper", 4.0, n_cells, riser.l)
    for b in range(n_envs):
        sim.configure(b, riser, loads)
        sim.set_state(b, x0, v0)
    cmd = np.zeros((n_envs, 3))
    sim.step(cmd)  # compile / warm up
    steps, subs = 0, 0
    t0 = time.perf_counter()
    while time.perf_counter() - t0 < seconds:
        for _ in range(20):
            sim.step(cmd)
            subs += int(sim.substeps_taken.sum())
        steps += 20
    dt = time.perf_counter() - t0
    return {
        "n_cells": n_cells,
        "n_envs": n_envs,
        "substeps": int(sim.substeps_taken[0]),
        "node_substeps_per_s": subs * n_cells / dt,
        "control_steps_per_s": steps * n_envs / dt,
    }


_ONE = """
import sys; sys.path.insert(0, sys.argv[1]); sys.argv = sys.argv[:1]
import importlib.util
spec = importlib.util.spec_from_file_location("ks", sys.path[0] + "/benchmarks/kernel_speed.py")
ks = importlib.util.module_from_spec(spec); spec.loader.exec_module(ks)
import riser_gym; assert riser_gym.__file__.startswith(sys.path[0]), riser_gym.__file__
print(ks.measure(100, 64, 1.5)["node_substeps_per_s"])
"""


def compare(other: str, rounds: int) -> None:
    """Median node-substeps/s of the paper's model at n_cells = 100: this checkout vs ``other``."""
    trees = {"this": str(Path(__file__).resolve().parents[1]), "other": str(Path(other).resolve())}
    res = {k: [] for k in trees}
    for _ in range(rounds):
        for name, path in trees.items():
            out = subprocess.run(
                [sys.executable, "-c", _ONE, path], capture_output=True, text=True, check=True
            )
            res[name].append(float(out.stdout.split()[-1]))
    for name, v in res.items():
        print(f"{name:>6} ({trees[name]}): " + " ".join(f"{x:.3e}" for x in v))
    print(f"this / other (medians): {statistics.median(res['this']) / statistics.median(res['other']):.3f}")


def main():
    ap = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter, allow_abbrev=False
    )
    ap.add_argument("--seconds", type=float, default=1.0, help="per model, n_cells and round")
    ap.add_argument("--rounds", type=int, default=3, help="interleaved rounds; the median is shown")
    ap.add_argument("--n-envs", type=int, default=64, help="envs per kernel call (amortises the call)")
    ap.add_argument("--compare", metavar="CHECKOUT", help="another checkout of riser-gym to compare with")
    args = ap.parse_args()
    if args.compare:
        return compare(args.compare, args.rounds)
    print(
        f"{'n_cells':>8} {'model':>10} {'substeps/step':>14} {'node-substeps/s':>16} "
        f"{'control steps/s':>16} {'ratio':>6}"
    )
    for n in (20, 50, 100, 200):
        runs = {m: [] for m in MODELS}
        for _ in range(args.rounds):
            for m in MODELS:
                runs[m].append(measure(n, args.n_envs, args.seconds, m))
        med = {m: sorted(r, key=lambda d: d["node_substeps_per_s"])[len(r) // 2] for m, r in runs.items()}
        for m in MODELS:
            r = med[m]
            ratio = r["node_substeps_per_s"] / med["paper"]["node_substeps_per_s"]
            print(
                f"{n:>8} {m:>10} {r['substeps']:>14} {r['node_substeps_per_s']:>16.3e} "
                f"{r['control_steps_per_s']:>16.3e} {ratio:>6.2f}"
            )
    print("targets: paper >= 5e7 node-substeps/s at n_cells = 100; exact, morison within 0.7x of paper")


if __name__ == "__main__":
    main()
