"""Rerunnable tuning of the "tuned" AdaptiveFTC gains (a documented grid search).

Procedure: the structure of the law stays exactly the paper's; only its gains change. Every
combination of the grid below is run for 200 s in the ``paper`` scenario with domain
randomisation on (T, M, m, EA, c, current, disturbance means, u_h and the fault timing drawn
per seed; see ``riser_gym.scenarios.DEFAULT_RANDOMIZATION``), on tuning seeds 100-105, with
omega = +1 and omega = -1. So the gains are not fitted to the nominal paper case that the
acceptance tests and the benchmark evaluate. The score is the mean over these 12 episodes of
(rms_f + rms_g) / (rms_f + rms_g of ZeroControl on the same episode), where rms is the RMS
deflection over the riser and over t in [100, 200] s; a terminated episode scores 10. The h
direction gets its own pick by the same score on rms_h (``score_h``).

    python -m baselines.tune [--quick] [--out tune_results.json] [--resume | --force]

``--plant realistic`` runs the search of the deepwater task instead (issue 34; the gains
``FTC_PARAMS["realistic"]``, the baseline ``ftc-realistic``): :data:`REALISTIC_GRID` on the
randomised realistic riser under both current cases (:data:`REALISTIC_CASES`, seeds 10000-10003,
disjoint from the benchmark's 0-9), 200 s episodes from the static start, scored by
:func:`task_score` on the flex-joint angles relative to station keeping only (ZeroControl).

Each finished episode is appended at once to ``OUT.episodes.jsonl``; ``--resume`` runs only the
episodes not in it (the same results file as an uninterrupted run: the metrics round-trip
exactly through JSON), ``--force`` starts again.
"""

from __future__ import annotations

import argparse
import itertools
import json
import os
import time
from pathlib import Path

import gymnasium as gym
import numpy as np

import riser_gym  # noqa: F401
from baselines.controllers import AdaptiveFTC, FTCGains, PlantInfo, ZeroControl
from riser_gym.files import append_line
from riser_gym.metrics import episode_metrics, rollout
from riser_gym.pool import imap_unordered

# Earlier passes (3 seeds): k1 in 1e6..1e7, k2 in 1e4..1e5, beta up to 4.9e-3, gamma 1e-6..1e-5,
# k_cap 8 or 12 put the best f/g gains at the k1 = 1e7 edge, beta = 4.9e-4, k_cap = 12 mattering
# little; a second pass (k1 up to 5e7, k2 up to 1e6) favoured k1 = 1e7, k2 = 1e6, gamma = 1e-6;
# a third (6 seeds, gamma down to 1e-8) picked k1 = 1e7, k2 = 1e5, beta = 1e-3, gamma = 3e-6
# with k(0) = 0, whose outcome depends on the branch where the sign search ends; a fourth added
# the initial argument k0 (the paper leaves k(0) open: -1, 0, 1, 2 with k1 1e7/3e7, k2 1e5/1e6,
# beta 4.9e-4/1e-3, gamma 1e-6..1e-5) and picked k1 = 1e7, k2 = 1e6, beta = 4.9e-4,
# gamma = 3e-6, k0 = -1 (h: k1 = 3e7, k2 = 1e5, gamma = 1e-6, k0 = 2). This last pass refines
# around that pick (adopted: the tuned set).
GRID = {
    "k1": [5e6, 1e7, 2e7, 3e7],
    "k2": [1e5, 3e5, 1e6, 3e6],
    "beta": [4.9e-4],
    "gamma": [1e-6, 2e-6, 3e-6, 5e-6],
    "kappa": [1.0],
    "k_cap": [12.0],
    "k0": [-1.5, -1.0, -0.5, 2.0],
}
QUICK_GRID = {
    "k1": [1e7],
    "k2": [1e5],
    "beta": [1e-3],
    "gamma": [3e-6],
    "kappa": [1.0],
    "k_cap": [12.0],
    "k0": [-1.0, 0.0],
}
TUNING_SEEDS = (100, 101, 102, 103, 104, 105)
OMEGAS = ((1.0, 1.0, 1.0), (-1.0, -1.0, -1.0))


def gains_of(c: dict) -> FTCGains:
    return FTCGains(
        beta=c["beta"],
        k1=(c["k1"],) * 3,
        k2=(c["k2"],) * 3,
        kappa=(c["kappa"],) * 3,
        gamma=(c["gamma"],) * 3,
        k_cap=c["k_cap"],
        k0=c.get("k0", 0.0),
        u_M=(c["u_M_fg"], c["u_M_fg"], c["u_M_h"]) if "u_M_fg" in c else None,
    )


CASES = [(seed, om) for seed in TUNING_SEEDS for om in OMEGAS]

# The deepwater task (issue 34): the paper-plant gains drive the axial command to u_M = 2e6 N, 60 %
# of this riser's top tension, and compress it within 2 s. The design bound u_M of the tanh is
# therefore part of the search: per transverse direction a quarter of the DP thrusters' 8e5 N or
# all of it; axially 3e4 N, 4 % of the bottom tension 7.5e5 N (a bang-bang axial command near the
# 7 s axial period of vessel and riser builds up a tension swing several times its amplitude).
# This grid (adopted: the "realistic" gains, its best score, 0.9998) leaves every combination
# within +-1 % of station keeping only, none fails. A second pass made the slope weight of the
# static command -N(k) beta l (k1 - 2 k2) x'_l BoundaryPD-like (k1 = 1e5, k2 3e6/1e7/3e7, gamma
# 2e-7/2e-6, k0 -1.5/0, u_M 8e5/2e6 in f, g and 1e4 in h): best 1.0032, k0 = 0 up to 1.085 with
# omega = -1 (the sign search too slow to turn), so it was not adopted.
REALISTIC_GRID = {
    "k1": [2e6, 2e7],
    "k2": [1e5, 1e6, 1e7],
    "beta": [4.9e-4],
    "gamma": [2e-6],
    "kappa": [1.0],
    "k_cap": [12.0],
    "k0": [-1.5, 0.0],
    "u_M_fg": [2e5, 8e5],
    "u_M_h": [3e4],
}
REALISTIC_QUICK_GRID = {**{k: v[:1] for k, v in REALISTIC_GRID.items()}, "k0": [-1.5, 0.0]}
#: (scenario, seed, omega): both current cases and both signs of omega, each on its own randomised
#: plant (``~rand``: T, M, m, EA, c, the current, the vessel loads, u_h), seeds from 10000
REALISTIC_CASES = (
    ("nominal~realistic~operating~rand", 10000, (1.0, 1.0, 1.0)),
    ("nominal~realistic~operating~rand", 10001, (-1.0, -1.0, -1.0)),
    ("nominal~realistic~stress~rand", 10002, (1.0, 1.0, 1.0)),
    ("nominal~realistic~stress~rand", 10003, (-1.0, -1.0, -1.0)),
)
REALISTIC_SECONDS = 200.0  # two periods of the station-kept sway (100 s)


def _episode(args):
    which, c, (seed, omega) = args
    env = gym.make("RiserVessel-v0", scenario="paper", omega=omega, randomize=True)
    plant = PlantInfo.from_env(env)
    pol = ZeroControl(plant) if which == "zero" else AdaptiveFTC(plant, gains_of(c))
    return episode_metrics(rollout(pol, env, seed=seed))


def task_metrics(policy, env, seed: int) -> dict:
    """One episode of the deepwater task: the flex-joint angles (mean over time of the mean of top
    and bottom, and the peak of either) [deg], the peak stress ratio, the smallest effective
    tension [N], how long it ran and the limit that ended it (``riser_gym.layout.LIMIT_NAMES``)."""
    from riser_gym.layout import LIMIT_NAMES

    obs, info = env.reset(seed=seed)
    policy.reset()
    rows = []
    while True:
        a, _ = policy.predict(obs, deterministic=True)
        obs, _r, terminated, truncated, info = env.step(a)
        rows.append([info[k] for k in ("angle_top", "angle_bottom", "stress_ratio", "tension_min")])
        if terminated or truncated:
            break
    x = np.asarray(rows, float)
    return {
        "angle_top_mean": float(x[:, 0].mean()),
        "angle_top_peak": float(x[:, 0].max()),
        "angle_bottom_mean": float(x[:, 1].mean()),
        "angle_bottom_peak": float(x[:, 1].max()),
        "angle_mean": float(x[:, :2].mean()),
        "angle_peak": float(x[:, :2].max()),
        "stress_peak": float(x[:, 2].max()),
        "tension_min": float(x[:, 3].min()),
        "t": float(info["t"]),
        "terminated": bool(terminated),
        "limit": LIMIT_NAMES[int(info["limit"])] if terminated else "none",
    }


def _task_episode(args):
    which, c, (scenario, seed, omega) = args
    env = gym.make("RiserVessel-v0", scenario=scenario, omega=omega, episode_seconds=REALISTIC_SECONDS)
    plant = PlantInfo.from_env(env)
    pol = ZeroControl(plant) if which == "zero" else AdaptiveFTC(plant, gains_of(c))
    return task_metrics(pol, env, seed)


def task_score(ms, zeros) -> float:
    """Mean over the episodes of (angle_mean / ZeroControl's + angle_peak / ZeroControl's) / 2 on
    the same case (1: station keeping only; lower is better); a terminated episode scores 10."""
    vals = [
        10.0
        if m["terminated"]
        else 0.5 * (m["angle_mean"] / z["angle_mean"] + m["angle_peak"] / z["angle_peak"])
        for m, z in zip(ms, zeros)
    ]
    return float(np.mean(vals))


def _plain(m: dict) -> dict:
    """The metrics with NumPy scalars as Python ones (JSON)."""
    return {k: v.item() if isinstance(v, np.generic) else v for k, v in m.items()}


def _finished(log: Path) -> dict:
    """``{job key: metrics}`` of the episodes in ``log``; a partial last line is cut off first."""
    if not log.is_file():
        return {}
    data = log.read_bytes()
    if data and not data.endswith(b"\n"):
        os.truncate(log, data.rfind(b"\n") + 1)
        data = data[: data.rfind(b"\n") + 1]
    recs = (json.loads(line) for line in data.decode().splitlines() if line.strip())
    return {r["job"]: r["m"] for r in recs}


def _run(jobs: list, workers: int, log: Path | None = None, fn=None) -> list:
    """``fn`` (default ``_episode``) of every job, in the jobs' order, on ``workers`` processes
    (Ctrl-C stops them). With ``log``: each finished episode is appended to it at once, and a job
    already there is not run again."""
    fn = fn or _episode
    keys = [json.dumps(j, sort_keys=True) for j in jobs]
    done = _finished(log) if log is not None else {}
    out = [done.get(k) for k in keys]
    todo = [i for i, m in enumerate(out) if m is None]
    for k, m in imap_unordered(fn, [jobs[i] for i in todo], workers):
        i = todo[k]
        out[i] = m
        if log is not None:
            append_line(log, json.dumps({"job": keys[i], "m": _plain(m)}))
    return out


def episodes_log(out) -> Path:
    """Where the finished episodes of a run writing ``out`` are kept."""
    return Path(f"{out}.episodes.jsonl")


def score(ms, zeros, keys=("rms_f", "rms_g")) -> float:
    vals = []
    for m, z in zip(ms, zeros):
        if m["terminated"]:
            vals.append(10.0)
        else:
            vals.append(sum(m[k] for k in keys) / sum(z[k] for k in keys))
    return float(np.mean(vals))


def add_options(ap) -> None:
    """The options of a run, shared by ``python -m baselines.tune`` and ``riser-gym tune``."""
    ap.add_argument("--out", default="tune_results.json", help="results file")
    ap.add_argument("--quick", action="store_true", help="a small grid (a smoke run)")
    ap.add_argument(
        "--plant",
        choices=["paper", "realistic"],
        default="paper",
        help="the paper's plant (the 'tuned' gains) or the deepwater task's realistic riser "
        "(the 'realistic' gains, issue 34)",
    )
    again = ap.add_mutually_exclusive_group()
    again.add_argument(
        "--resume", action="store_true", help="run only the episodes not in OUT.episodes.jsonl"
    )
    again.add_argument("--force", action="store_true", help="delete OUT.episodes.jsonl first")


def main(argv=None):
    ap = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter, allow_abbrev=False
    )
    add_options(ap)
    ap.add_argument("--workers", type=int, default=2)
    args = ap.parse_args(argv)
    log = episodes_log(args.out)
    if log.exists() and not (args.resume or args.force):
        ap.error(
            f"--out {args.out}: {log} holds the episodes of an earlier run; allowed: --resume "
            "(run only the missing episodes) or --force (start again)"
        )
    if args.force:
        log.unlink(missing_ok=True)
    if args.plant == "realistic":
        return main_realistic(args, log)
    grid = QUICK_GRID if args.quick else GRID
    combos = [dict(zip(grid, v)) for v in itertools.product(*grid.values())]
    t0 = time.time()
    zeros = _run([("zero", None, case) for case in CASES], args.workers, log)
    res = _run([("ftc", c, case) for c in combos for case in CASES], args.workers, log)
    rows = []
    n = len(CASES)
    for i, c in enumerate(combos):
        ms = res[n * i : n * i + n]
        red = [1 - (m["rms_f"] + m["rms_g"]) / (z["rms_f"] + z["rms_g"]) for m, z in zip(ms, zeros)]
        rows.append(
            {
                **c,
                "score": score(ms, zeros),
                "score_h": score(ms, zeros, ("rms_h",)),
                "worst_reduction_fg": float(min(red)),
                "mean_reduction_fg": float(np.mean(red)),
                "terminated": sum(m["terminated"] for m in ms),
            }
        )
    rows.sort(key=lambda r: r["score"])
    print(f"{len(combos)} combinations x {len(OMEGAS)} omegas in {time.time() - t0:.0f} s; best 10:")
    for r in rows[:10]:
        print(r)
    with open(args.out, "w") as f:
        json.dump({"grid": grid, "seeds": TUNING_SEEDS, "omegas": OMEGAS, "results": rows}, f, indent=1)
    best_h = min(rows, key=lambda r: r["score_h"])
    print("best for h (directions are tuned separately, the coupling is weak):", best_h)
    print("best f, g:", gains_of(rows[0]))


def realistic_rows(combos: list, res: list, zeros: list) -> list:
    """One row per combination of the realistic search, best :func:`task_score` first."""
    n = len(zeros)
    rows = []
    for i, c in enumerate(combos):
        ms = res[n * i : n * i + n]
        rows.append(
            {
                **c,
                "score": task_score(ms, zeros),
                "terminated": sum(m["terminated"] for m in ms),
                "limits": sorted({m["limit"] for m in ms if m["terminated"]}),
                "worst_angle_peak": max(m["angle_peak"] for m in ms),
                "worst_stress_peak": max(m["stress_peak"] for m in ms),
                "lowest_tension": min(m["tension_min"] for m in ms),
            }
        )
    rows.sort(key=lambda r: r["score"])
    return rows


def main_realistic(args, log: Path) -> list:
    """The search of ``--plant realistic`` (module doc); writes ``args.out``, returns its rows."""
    grid = REALISTIC_QUICK_GRID if args.quick else REALISTIC_GRID
    combos = [dict(zip(grid, v)) for v in itertools.product(*grid.values())]
    cases = list(REALISTIC_CASES)
    t0 = time.time()
    zeros = _run([("zero", None, case) for case in cases], args.workers, log, _task_episode)
    res = _run([("ftc", c, case) for c in combos for case in cases], args.workers, log, _task_episode)
    rows = realistic_rows(combos, res, zeros)
    print(f"{len(combos)} combinations x {len(cases)} cases in {time.time() - t0:.0f} s; best 10:")
    for r in rows[:10]:
        print(r)
    with open(args.out, "w") as f:
        json.dump(
            {
                "grid": grid,
                "cases": cases,
                "episode_seconds": REALISTIC_SECONDS,
                "zero": zeros,
                "results": rows,
            },
            f,
            indent=1,
        )
    print("best:", gains_of(rows[0]))
    return rows


if __name__ == "__main__":
    main()
