"""``riser-gym sweep``."""

from __future__ import annotations

import sys

from agents.cli.common import TRAIN_ALGOS, command


def run(a):
    from agents.studies.sweep import parse_grid, parse_seeds, sweep

    try:
        sweep(
            a.out,
            algo=a.algo,
            seeds=parse_seeds(a.seeds),
            grid=parse_grid(a.set),
            timesteps=a.timesteps,
            eval_seeds=a.eval_seeds,
            eval_scenario=a.eval_scenario,
            eval_seconds=a.eval_seconds,
            metric=a.metric,
            workers=a.workers,
            address=a.address,
            resume=a.resume,
            force=a.force,
        )
    except KeyboardInterrupt:
        print(
            f"riser-gym: sweep interrupted; resume with: riser-gym sweep --resume --out {a.out}",
            file=sys.stderr,
        )
        raise SystemExit(130) from None


def add(sub) -> None:
    w = command(
        sub,
        "sweep",
        "train over seeds and hyperparameters with Ray Tune, evaluate each run with the "
        "benchmark's metrics (resumable; needs pip install -e '.[ray]')",
    )
    w.add_argument("--algo", choices=TRAIN_ALGOS, default="ppo", help="algorithm")
    w.add_argument("--seeds", default="0", metavar="LIST", help="training seeds: 0-9, 0,3,7 or 2 (one seed)")
    w.add_argument(
        "--set",
        nargs="*",
        metavar="KEY=V1,V2",
        default=None,
        help="hyperparameter grid, e.g. lr=1e-4,3e-4 n_steps=256 (lr: learning_rate; any key of the "
        "algorithm's YAML or SB3 constructor, and n_envs)",
    )
    w.add_argument(
        "--timesteps", type=float, default=None, help="each run's total steps (default: the YAML's)"
    )
    w.add_argument(
        "--eval-seeds",
        type=int,
        default=3,
        help="evaluation episodes per run, reset seeds 20000.. (disjoint from the training and benchmark seeds)",
    )
    w.add_argument(
        "--eval-scenario", default="paper", metavar="NAME", help="suite scenario of the evaluation"
    )
    w.add_argument("--eval-seconds", type=float, default=200.0, help="evaluation episode length [s]")
    w.add_argument(
        "--metric",
        default="return",
        help="benchmark metric that picks the best config (return: highest; any other, e.g. rms_f: lowest)",
    )
    w.add_argument("--workers", type=int, default=None, help="trials at once (default: min(2, CPU count))")
    w.add_argument(
        "--address", default=None, metavar="ADDR", help="a Ray cluster (default: an embedded local Ray)"
    )
    w.add_argument(
        "--out",
        default="sweeps/ppo",
        help="sweep folder: trials/<trial>/ run folders, results.csv, summary.md, best_config.json",
    )
    g = w.add_mutually_exclusive_group()
    g.add_argument(
        "--resume",
        action="store_true",
        help="finish the interrupted sweep in --out (finished trials "
        "are kept, interrupted runs continue from their last state)",
    )
    g.add_argument("--force", action="store_true", help="delete the sweep's own files in --out first")
    w.set_defaults(fn=run)
