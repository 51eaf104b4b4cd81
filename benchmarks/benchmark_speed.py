"""The benchmark's speed in one run: the one-episode path against the batched path, side by side.

Prints, each as seconds and ratios measured in this one run (a shared machine: compare ratios):

1. episodes: the same jobs (``--controllers`` x ``--scenarios`` x ``--seeds`` of ``--seconds``)
   run one at a time (``run_job``, the path before batching) and as batches (``run_batch``), in
   this process; the rows must be equal (all columns but wall_s), and the script says so;
2. fixed-order inference: a trained agent's batched ``predict`` (B = 128) with plain torch and
   under :mod:`agents.policy.fixed_order` (its cost);
3. ``agents.evaluate`` of one controller over the nominal suite (``--eval-seeds`` seeds, 200 s);
4. ``riser-gym benchmark --quick`` as the command line runs it (a fresh process, 2 workers):
   the episodes and the report (the tables, statistics and figures) apart;
5. the batched env at B = 1024, N = 20: serial, and ``parallel=True`` with the default threading
   layer and with each layer forced (each in a fresh process).

    python benchmarks/benchmark_speed.py [--seconds 30] [--seeds 2] [--skip-quick]
"""

from __future__ import annotations

import argparse
import math
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def _same(a, b):
    return a == b or (isinstance(a, float) and math.isnan(a) and math.isnan(b))


def episodes(controllers, scenarios, seeds, seconds):
    from agents.bench.jobs import Job, make_batches, run_batch, run_job
    from riser_gym.scenarios import suite_seeds

    jobs = [Job(c, s, k, seconds) for s in scenarios for c in controllers for k in suite_seeds(s, seeds)]
    for c in controllers:  # load and compile outside the timings
        run_batch([Job(c, scenarios[0], 0, 0.3)])
        run_job(Job(c, scenarios[0], 0, 0.3))
    out = {}
    for c in controllers:
        mine = [j for j in jobs if j.controller == c]
        t0 = time.perf_counter()
        one = {j: run_job(j)[0] for j in mine}
        t1 = time.perf_counter()
        batched = {j: m for b in make_batches(mine) for j, m, _ in run_batch(b)}
        t2 = time.perf_counter()
        diff = sum(any(not _same(one[j][k], batched[j][k]) for k in one[j] if k != "wall_s") for j in mine)
        out[c] = (len(mine), t1 - t0, t2 - t1, diff)
    return out


def inference(name="ppo", n=128, reps=100):
    import numpy as np

    from agents.bench.registry import trained_agent

    fixed = trained_agent(name)
    plain = fixed.agent
    x = (np.random.default_rng(0).normal(size=(n, 15)) * 0.5).astype(np.float32)
    res = {}
    for label, pol in (("torch", plain), ("fixed-order", fixed)):
        pol.predict(x)
        t0 = time.perf_counter()
        for _ in range(reps):
            pol.predict(x)
        res[label] = (time.perf_counter() - t0) / reps
    return res


def evaluate_nominal(seeds):
    import agents
    from riser_gym.scenarios import BENCHMARK_SUITE, MISMATCH, is_randomized

    nominal = [s for s in BENCHMARK_SUITE if not is_randomized(s) and s not in MISMATCH]
    agents.evaluate("ftc", scenarios=nominal[:1], seeds=1, episode_seconds=1.0, compare=())  # warm
    t0 = time.perf_counter()
    agents.evaluate("ftc", scenarios=nominal, seeds=seeds, compare=())
    return len(nominal), time.perf_counter() - t0


def quick():
    out = tempfile.mkdtemp(prefix="bench_quick_")
    cmd = [sys.executable, "-m", "agents.cli", "benchmark", "--quick", "--force", "--out", out]
    t0 = time.perf_counter()
    r = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    if r.returncode:
        raise SystemExit(r.stderr[-2000:])
    import json

    meta = json.loads((Path(out) / "results.json").read_text())["meta"]
    return wall, meta["wall_s"], meta["episodes_wall_s"]


_ENV_RATE = r"""
import os, sys, time, numpy as np
from riser_gym.vector import RiserVesselVectorEnv
par = sys.argv[1] == "1"
env = RiserVesselVectorEnv(1024, episode_seconds=1e6, parallel=par)
env.reset(seed=0)
a = np.zeros((1024, 3), np.float32)
for _ in range(3): env.step(a)
best = 0.0
for _ in range(5):
    n, t0 = 0, time.perf_counter()
    while time.perf_counter() - t0 < 0.6:
        env.step(a); n += 1
    best = max(best, n * 1024 / (time.perf_counter() - t0))
import numba
layer = numba.threading_layer() if par else "serial"
print(f"{best:.4g} {layer}")
"""


def env_rates():
    rows = []
    for label, par, extra in (
        ("serial kernel", "0", {}),
        ("parallel=True, default layer", "1", {}),
        ("parallel=True, NUMBA_THREADING_LAYER=workqueue", "1", {"NUMBA_THREADING_LAYER": "workqueue"}),
        ("parallel=True, NUMBA_THREADING_LAYER=omp", "1", {"NUMBA_THREADING_LAYER": "omp"}),
    ):
        env = {**os.environ, **extra}
        r = subprocess.run(
            [sys.executable, "-c", _ENV_RATE, par], cwd=ROOT, env=env, capture_output=True, text=True
        )
        if r.returncode:
            rows.append((label, float("nan"), r.stderr.strip().splitlines()[-1][:80]))
        else:
            rate, layer = r.stdout.split()
            rows.append((label, float(rate), layer))
    return rows


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--controllers", default="zero,ftc,ppo,ppo_sign")
    ap.add_argument("--scenarios", default="paper,sign_flip,tight_saturation,paper~rand,paper~realistic")
    ap.add_argument("--seeds", type=int, default=2)
    ap.add_argument("--seconds", type=float, default=30.0)
    ap.add_argument("--eval-seeds", type=int, default=3)
    ap.add_argument("--skip-quick", action="store_true")
    a = ap.parse_args()
    sys.path.insert(0, str(ROOT))

    print(f"1. episodes ({a.seconds:g} s each): one at a time vs batched, this process")
    print(
        f"{'controller':12s} {'episodes':>8s} {'one-by-one s':>12s} {'batched s':>10s} {'speed-up':>9s}  rows"
    )
    tot1 = tot2 = 0.0
    for c, (n, t1, t2, diff) in episodes(
        a.controllers.split(","), a.scenarios.split(","), a.seeds, a.seconds
    ).items():
        tot1, tot2 = tot1 + t1, tot2 + t2
        same = "all equal" if diff == 0 else f"{diff} differ"
        print(f"{c:12s} {n:8d} {t1:12.2f} {t2:10.2f} {t1 / t2:8.1f}x  {same}")
    print(f"{'all':12s} {'':8s} {tot1:12.2f} {tot2:10.2f} {tot1 / tot2:8.1f}x")

    inf = inference()
    print(
        f"\n2. ppo predict at B = 128: torch {inf['torch'] * 1e6:.0f} us, fixed-order "
        f"{inf['fixed-order'] * 1e6:.0f} us ({inf['fixed-order'] / inf['torch']:.2f}x)"
    )
    n, t = evaluate_nominal(a.eval_seeds)
    print(
        f"\n3. agents.evaluate('ftc') over the {n} nominal scenarios x {a.eval_seeds} seeds, 200 s: {t:.1f} s"
    )
    if not a.skip_quick:
        wall, run_wall, ep_wall = quick()
        print(
            f"\n4. riser-gym benchmark --quick (fresh process): {wall:.1f} s wall; the run {run_wall:.1f} s "
            f"(episodes summed {ep_wall:.1f} s of worker time); imports, episodes and report included"
        )
    print("\n5. batched env, B = 1024, N = 20, best of five 0.6 s bursts (fresh processes)")
    rows = env_rates()
    base = rows[0][1]
    for label, rate, layer in rows:
        print(f"{label:48s} {rate:10.3g} env-steps/s  {rate / base:5.2f}x  ({layer})")


if __name__ == "__main__":
    main()
