"""``riser-gym benchmark``."""

from __future__ import annotations

import shlex
import sys
from pathlib import Path

from agents.cli.common import CONTROLLER_HELP, command, suite_names


def run(a):
    ctrls = [c.strip() for c in a.controllers.split(",")] if a.controllers else None
    scen = [c.strip() for c in a.scenarios.split(",")] if a.scenarios else None
    try:
        from agents.bench.benchmark import benchmark

        benchmark(
            a.out,
            controllers=ctrls,
            scenarios=scen,
            seeds=a.seeds,
            episode_seconds=a.seconds,
            workers=a.workers,
            quick=a.quick,
            progress=not a.no_progress,
            resume=a.resume,
            force=a.force,
            backend=a.backend,
            address=a.address,
        )
    except RuntimeError as e:
        if type(e).__name__ != "WorkerLost":
            raise
        from agents.bench.records import read_episodes

        kept = len(read_episodes(Path(a.out) / "episodes.csv")[1])
        print(
            f"riser-gym: {e}; kept {kept} episodes in {Path(a.out) / 'episodes.csv'}; resume with: "
            f"riser-gym benchmark --resume --out {shlex.quote(str(a.out))}",
            file=sys.stderr,
        )
        raise SystemExit(1) from None
    except KeyboardInterrupt as e:
        msg = str(e) if type(e).__name__ == "BenchmarkInterrupted" else "interrupted before any episode ran"
        print(f"riser-gym: {msg}", file=sys.stderr)
        raise SystemExit(130) from None
    print((Path(a.out) / "summary.md").read_text())
    print(f"wrote {a.out}/episodes.csv, results.json, summary.md, bars.png, timeseries_*.png, trajectories/")


def add(sub) -> None:
    from agents.bench.registry import DEFAULT_CONTROLLERS as BENCHMARK_CONTROLLERS

    b = command(sub, "benchmark", "learned vs Nussbaum control over the scenario suite (resumable)")
    b.add_argument(
        "--out",
        default="benchmark_results",
        help="output folder (refused if it holds results, unless --resume or --force)",
    )
    b.add_argument(
        "--controllers",
        default=None,
        metavar="LIST",
        help="comma list, each " + CONTROLLER_HELP + " (default: " + ",".join(BENCHMARK_CONTROLLERS) + ")",
    )
    b.add_argument(
        "--scenarios",
        default=None,
        metavar="LIST",
        help="comma list of suite scenarios (default: all of them): "
        + ", ".join(suite_names()).replace("%", "%%"),
    )
    b.add_argument(
        "--seeds",
        type=int,
        default=None,
        help="seeds per scenario and controller: 0..N-1, randomised scenarios from 1e8 (default 10)",
    )
    b.add_argument(
        "--seconds",
        type=float,
        default=None,
        help="episode length [s] of every scenario (default: each scenario's own: 400 s on the deepwater "
        "task, *~realistic*, else 200 s)",
    )
    b.add_argument(
        "--workers",
        type=int,
        default=None,
        help="processes, or local Ray CPUs (default: min(2, CPU count); on a Ray cluster: all episodes "
        "in flight)",
    )
    b.add_argument(
        "--backend",
        choices=["process", "ray"],
        default="process",
        help="where the episodes run: a local process pool, or Ray tasks (the same episodes.csv; "
        "needs pip install -e '.[ray]')",
    )
    b.add_argument(
        "--address",
        default=None,
        metavar="ADDR",
        help="with --backend ray: the Ray cluster to run on (auto, HOST:6379 or ray://HOST:10001; "
        "default: an embedded local Ray)",
    )
    b.add_argument(
        "--quick",
        action="store_true",
        help="2 scenarios and 1 seed unless given, episodes of at most 30 s (a smoke run)",
    )
    b.add_argument("--no-progress", action="store_true", help="no progress bar")
    g = b.add_mutually_exclusive_group()
    g.add_argument(
        "--resume",
        action="store_true",
        help="finish the interrupted run in --out (settings from its run.json)",
    )
    g.add_argument(
        "--force",
        action="store_true",
        help="delete the benchmark's own files in --out first (other files stay)",
    )
    b.set_defaults(fn=run)
