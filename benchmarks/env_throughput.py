"""Env throughput in one run: CartPole-v1 vs RiserVessel-v0 (single, SyncVectorEnv, batched, SB3).

BLAS, OpenMP and numba threads are pinned before numpy is imported (default 1; ``--threads``).
Prints env-steps/s (zero actions, autoreset included) for n_cells 20 and 100, the ratios, and
the first-call compile time of the kernel in a fresh process (no cache) and with the cache.

The single-env target (RiserVessel-v0 at n_cells 20 vs CartPole-v1) is measured in ``--rounds``
interleaved pairs of short bursts (CartPole, riser, CartPole, ...), so that a slow spell of a
shared machine hits both; it prints the median rates and the median, min and max of the
per-round ratios. The table's other rows are one burst of ``--seconds`` each.

    python benchmarks/env_throughput.py [--seconds 1.5] [--threads 1] [--rounds 15]
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time


def pin(threads: int):
    for k in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
        os.environ[k] = str(threads)
    # numba threads only serve the opt-in parallel kernel (the serial kernel uses none)
    os.environ["NUMBA_NUM_THREADS"] = str(max(threads, os.cpu_count() or 1))


def rate(step, n_per_call, seconds):
    step()
    calls, t0 = 0, time.perf_counter()
    while time.perf_counter() - t0 < seconds:
        for _ in range(10):
            step()
        calls += 10
    return calls * n_per_call / (time.perf_counter() - t0)


def single_stepper(env_id, **kw):
    """One ``gym.make`` env step (zero action; reset when done) as a function."""
    import gymnasium as gym

    env = gym.make(env_id, **kw)
    env.reset(seed=0)
    a = env.action_space.sample() * 0
    if env_id == "CartPole-v1":
        a = 0

    def step():
        _, _, te, tr, _ = env.step(a)
        if te or tr:
            env.reset()

    return step


def single(env_id, seconds, **kw):
    return rate(single_stepper(env_id, **kw), 1, seconds)


def paired(step_a, step_b, rounds, seconds):
    """Median rates of a and b and the per-round ratios b / a over interleaved bursts."""
    import numpy as np

    ra, rb = [], []
    for _ in range(rounds):
        ra.append(rate(step_a, 1, seconds))
        rb.append(rate(step_b, 1, seconds))
    ratios = np.array(rb) / np.array(ra)
    return float(np.median(ra)), float(np.median(rb)), ratios


def sync_vec(n, seconds, **kw):
    import gymnasium as gym
    import numpy as np

    venv = gym.make_vec("RiserVessel-v0", num_envs=n, vectorization_mode="sync", **kw)
    venv.reset(seed=0)
    a = np.zeros((n, 3), np.float32)
    return rate(lambda: venv.step(a), n, seconds)


def batched(n, seconds, parallel=False, **kw):
    import gymnasium as gym
    import numpy as np

    venv = gym.make_vec("RiserVessel-v0", num_envs=n, parallel=parallel, **kw)
    venv.reset(seed=0)
    a = np.zeros((n, 3), np.float32)
    return rate(lambda: venv.step(a), n, seconds)


def sb3(n, seconds, **kw):
    import numpy as np

    from agents.policy.vec_env import RiserSB3VecEnv

    venv = RiserSB3VecEnv(n, **kw)
    venv.reset()
    a = np.zeros((n, 3), np.float32)
    return rate(lambda: venv.step(a), n, seconds)


def compile_times():
    code = (
        "import time; t0 = time.perf_counter(); import gymnasium as gym, riser_gym; "
        "e = gym.make('RiserVessel-v0'); e.reset(seed=0); e.step(e.action_space.sample()); "
        "print(time.perf_counter() - t0)"
    )
    out = {}
    with tempfile.TemporaryDirectory() as d:
        env = dict(os.environ, NUMBA_CACHE_DIR=d)
        for label in ("cold (empty cache)", "warm (cache filled)"):
            r = subprocess.run(
                [sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True
            )
            out[label] = float(r.stdout.strip().splitlines()[-1])
    return out


def main():
    ap = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter, allow_abbrev=False
    )
    ap.add_argument("--seconds", type=float, default=1.5)
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--rounds", type=int, default=15, help="interleaved pairs for the single-env ratio")
    ap.add_argument("--skip-sb3", action="store_true")
    args = ap.parse_args()
    pin(args.threads)
    import numpy as np

    import riser_gym  # noqa: F401

    burst = 0.2
    cart_med, riser_med, ratios = paired(
        single_stepper("CartPole-v1"), single_stepper("RiserVessel-v0"), args.rounds, burst
    )
    _, full_med, full_ratios = paired(
        single_stepper("CartPole-v1"), single_stepper("RiserVessel-v0", info="full"), args.rounds, burst
    )
    rows = []
    cart = single("CartPole-v1", args.seconds)
    rows.append(("CartPole-v1 gym.make", "-", 1, cart))
    for n_cells in (20, 100):
        kw = dict(n_cells=n_cells)
        rows.append(("RiserVessel-v0 gym.make", n_cells, 1, single("RiserVessel-v0", args.seconds, **kw)))
        rows.append(("SyncVectorEnv of single envs", n_cells, 64, sync_vec(64, args.seconds, **kw)))
        for B in (1, 64, 256, 1024):
            rows.append(("batched (make_vec)", n_cells, B, batched(B, args.seconds, **kw)))
        for B in (64, 1024):
            rows.append(
                (
                    f"batched, parallel=True ({os.environ['NUMBA_NUM_THREADS']} thr)",
                    n_cells,
                    B,
                    batched(B, args.seconds, parallel=True, **kw),
                )
            )
        if not args.skip_sb3:
            rows.append(("SB3 VecEnv adapter", n_cells, 256, sb3(256, args.seconds, **kw)))
    print(f"BLAS/OpenMP threads pinned to {args.threads}; the serial kernel runs on one thread")
    print(f"{'env':<34} {'n_cells':>7} {'envs':>5} {'env-steps/s':>13} {'vs CartPole':>12}")
    for name, n, b, r in rows:
        print(f"{name:<34} {n!s:>7} {b:>5} {r:>13.4g} {r / cart:>11.2f}x")
    print(f"\nsingle env, n_cells 20, {args.rounds} interleaved pairs of {burst} s bursts:")
    print(f"  CartPole-v1 median {cart_med:.4g} steps/s; RiserVessel-v0 median {riser_med:.4g} steps/s")
    print(
        f"  ratio riser / CartPole: median {np.median(ratios):.2f}x (min {ratios.min():.2f}x, "
        f"max {ratios.max():.2f}x)"
    )
    print(
        f"  with info='full': median {full_med:.4g} steps/s, ratio median {np.median(full_ratios):.2f}x "
        f"(min {full_ratios.min():.2f}x, max {full_ratios.max():.2f}x)"
    )
    for k, v in compile_times().items():
        print(f"first make+reset+step in a fresh process, {k}: {v:.2f} s")
    print("targets: single (n_cells 20) >= CartPole; batched n_cells 20, B 1024 >= 1e6 env-steps/s")


if __name__ == "__main__":
    main()
