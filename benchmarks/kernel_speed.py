"""Kernel throughput: node-substeps/s and control steps/s on one thread, per n_cells.

A node-substep is one Verlet substep of one free node (all three directions). Runs the
paper's scenario (loads, actuator chain) with zero commands from the paper's initial shape.

    python benchmarks/kernel_speed.py [--seconds 2]
"""

from __future__ import annotations

import argparse
import os
import time

os.environ.setdefault("NUMBA_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")

import numpy as np  # noqa: E402

from riser_gym.initial import initial_state  # noqa: E402
from riser_gym.params import NumericsParams  # noqa: E402
from riser_gym.simulator import Simulator  # noqa: E402


def measure(n_cells: int, n_envs: int, seconds: float) -> dict:
    sim = Simulator(n_envs, NumericsParams(n_cells=n_cells))
    x0, v0 = initial_state("paper", 4.0, n_cells, 1000.0)
    for b in range(n_envs):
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


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--seconds", type=float, default=2.0)
    ap.add_argument("--n-envs", type=int, default=64, help="envs per kernel call (amortises the call)")
    args = ap.parse_args()
    print(f"{'n_cells':>8} {'substeps/step':>14} {'node-substeps/s':>16} {'control steps/s':>16}")
    for n in (20, 50, 100, 200):
        r = measure(n, args.n_envs, args.seconds)
        print(
            f"{n:>8} {r['substeps']:>14} {r['node_substeps_per_s']:>16.3e} {r['control_steps_per_s']:>16.3e}"
        )
    print("target: >= 5e7 node-substeps/s at n_cells = 100")


if __name__ == "__main__":
    main()
