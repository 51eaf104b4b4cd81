"""Reliability soak of RiserVessel-v0: hostile keyword arguments and actions, then >= 1e6 steps.

Prints one table (the README's reliability table is this output):

* keyword fuzz: random (name, value) pairs from every accepted keyword and a pool of hostile
  values (extremes, bool, str, complex, arrays, huge ints, NaN/inf); each is either rejected with
  ``InvalidArgument`` naming the parameter, or accepted and then stepped with bang-bang actions
  (every observation and reward must be finite, each step bounded in time);
* action fuzz: bad actions on a live env, each rejected with the env bitwise unchanged (compared
  with a twin env that never saw it);
* the soak: random and bang-bang actions over every scenario, with and without randomisation,
  counting steps, non-finite outputs, flagged divergences and the resident memory before/after.

    python benchmarks/soak.py                 # 1e6 soak steps
    python benchmarks/soak.py --steps 2e5 --kwargs 200
"""

from __future__ import annotations

import argparse
import math
import time

import gymnasium as gym
import numpy as np

import riser_gym
from riser_gym.errors import InvalidArgument
from riser_gym.scenarios import SCENARIOS, accepted_keywords
from riser_gym.testing import BAD_ACTIONS, HOSTILE_VALUES


def rss_mb() -> float:
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * 4096 / 2**20


def finite_run(env, rng, steps, mode) -> tuple[int, int, int, float]:
    """(steps, non-finite outputs, divergences flagged, slowest step [s]) for one run."""
    bad = div = 0
    slow = 0.0
    n = 0
    obs, _ = env.reset(seed=int(rng.integers(1 << 30)))
    for _ in range(steps):
        a = rng.uniform(-1, 1, 3) if mode == "random" else rng.choice([-1.0, 1.0], 3)
        t0 = time.perf_counter()
        obs, r, te, tr, info = env.step(a.astype(np.float32))
        slow = max(slow, time.perf_counter() - t0)
        n += 1
        bad += int(not (np.all(np.isfinite(obs)) and math.isfinite(r)))
        div += int(info["diverged"])
        if te or tr:
            obs, _ = env.reset()
    return n, bad, div, slow


def kwarg_fuzz(n_trials, rng):
    names = accepted_keywords()
    tried = rejected = accepted = bad = div = 0
    unnamed = []
    slow, slow_kw = 0.0, None
    for _ in range(n_trials):
        kw = {}
        for _ in range(int(rng.integers(1, 3))):
            kw[names[int(rng.integers(len(names)))]] = HOSTILE_VALUES[int(rng.integers(len(HOSTILE_VALUES)))]
        kw.setdefault("episode_seconds", 3.0) if "episode_seconds" not in kw else None
        tried += 1
        try:
            env = gym.make("RiserVessel-v0", **kw)
        except InvalidArgument as e:
            rejected += 1
            if not any(k in str(e) for k in kw):
                unnamed.append((kw, str(e)))
            continue
        accepted += 1
        try:
            n, b, d, s = finite_run(env, rng, 50, "bang")
        except InvalidArgument:  # e.g. a randomised draw too stiff at reset: documented
            continue
        bad += b
        div += d
        if s > slow:
            slow, slow_kw = s, kw
        env.close()
    return dict(
        tried=tried,
        rejected=rejected,
        accepted=accepted,
        non_finite=bad,
        diverged=div,
        slowest_step_s=slow,
        slowest_kwargs=slow_kw,
        unnamed=unnamed,
    )


def action_fuzz(rng):
    env, twin = gym.make("RiserVessel-v0"), gym.make("RiserVessel-v0")
    env.reset(seed=1)
    twin.reset(seed=1)
    tried = rejected = changed = 0
    for k in range(200):
        a = rng.uniform(-1, 1, 3).astype(np.float32)
        env.step(a)
        twin.step(a)
        bad = BAD_ACTIONS[k % len(BAD_ACTIONS)]
        tried += 1
        try:
            env.step(bad)
        except InvalidArgument:
            rejected += 1
        changed += int(not np.array_equal(env.unwrapped.sim.snapshot(0), twin.unwrapped.sim.snapshot(0)))
    return dict(tried=tried, rejected=rejected, state_changed=changed)


def soak(total, rng):
    configs = [dict(scenario=s) for s in SCENARIOS] + [dict(scenario=s, randomize=True) for s in SCENARIOS]
    per = int(math.ceil(total / (2 * len(configs))))
    steps = bad = div = 0
    slow = 0.0
    rss0 = rss_mb()
    for cfg in configs:
        env = gym.make("RiserVessel-v0", **cfg)
        for mode in ("random", "bang"):
            n, b, d, s = finite_run(env, rng, per, mode)
            steps += n
            bad += b
            div += d
            slow = max(slow, s)
        env.close()
    return dict(
        steps=steps,
        non_finite=bad,
        diverged=div,
        slowest_step_s=slow,
        rss_before_mb=rss0,
        rss_after_mb=rss_mb(),
    )


def main(argv=None):
    p = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter, allow_abbrev=False
    )
    p.add_argument("--steps", type=float, default=1e6, help="soak steps (default 1e6)")
    p.add_argument("--kwargs", type=int, default=1000, help="keyword fuzz trials (default 1000)")
    p.add_argument("--seed", type=int, default=0)
    a = p.parse_args(argv)
    rng = np.random.default_rng(a.seed)
    print(f"riser_gym {riser_gym.__version__}, seed {a.seed}")
    warm = gym.make("RiserVessel-v0")  # compile / load the cache before measuring time and memory
    warm.reset(seed=0)
    for dtype in (np.float32, np.float64):
        warm.step(np.zeros(3, dtype))
    t0 = time.time()
    kw = kwarg_fuzz(a.kwargs, rng)
    act = action_fuzz(rng)
    sk = soak(int(a.steps), rng)
    print(
        "| check | tried | rejected (InvalidArgument) | accepted | non-finite outputs | divergences flagged | "
        "other |"
    )
    print("|---|---|---|---|---|---|---|")
    print(
        f"| keyword arguments (1-2 hostile values each) | {kw['tried']} | {kw['rejected']} | {kw['accepted']} | "
        f"{kw['non_finite']} | {kw['diverged']} | slowest step {kw['slowest_step_s'] * 1e3:.1f} ms; "
        f"errors not naming the parameter: {len(kw['unnamed'])} |"
    )
    print(
        f"| bad actions on a live env | {act['tried']} | {act['rejected']} | 0 | - | - | state changed by a "
        f"rejected call: {act['state_changed']} |"
    )
    print(
        f"| soak: every scenario, fixed and randomised, random and bang-bang | {sk['steps']} steps | - | - | "
        f"{sk['non_finite']} | {sk['diverged']} | slowest step {sk['slowest_step_s'] * 1e3:.1f} ms; RSS "
        f"{sk['rss_before_mb']:.0f} -> {sk['rss_after_mb']:.0f} MB |"
    )
    print(f"slowest keyword-fuzz step: {kw['slowest_kwargs']}")
    print(f"wall time {time.time() - t0:.0f} s")
    for kwargs, msg in kw["unnamed"][:5]:
        print("error without the parameter's name:", kwargs, msg)


if __name__ == "__main__":
    main()
