"""``riser-gym train-sign``."""

from __future__ import annotations

from agents.cli.common import command


def run(a):
    from agents.training.sign_estimator import train

    out = train(
        a.out,
        base=a.base,
        window=a.window,
        iterations=a.iterations,
        n_envs=a.n_envs,
        seed=a.seed,
        force=a.force,
    )
    print(f"saved {out}/estimator.pt, config.json")


def add(sub) -> None:
    e = command(
        sub,
        "train-sign",
        "train the sign estimator that lifts a known-direction policy to any direction, or stands in "
        "for omega in a privileged teacher's input (DAgger; agents/training/sign_estimator.py)",
    )
    e.add_argument(
        "--base",
        default="ppo_known",
        help="known-direction agent to lift (shipped name or run folder path), or a privileged teacher "
        "run (its best/) to run on the estimate (RMA)",
    )
    e.add_argument("--out", default="runs/sign_adaptive", help="output folder")
    e.add_argument("--iterations", type=int, default=4, help="DAgger rounds")
    e.add_argument("--n-envs", type=int, default=64, help="episodes per round")
    e.add_argument("--window", type=int, default=32, help="transitions the estimator looks at")
    e.add_argument(
        "--seed",
        type=int,
        default=10_000,
        help="torch seed; round k's rollouts reset with SEED + 1000 k + i (keep clear of the benchmark's 0-9)",
    )
    e.add_argument("--force", action="store_true", help="delete the results already in --out first")
    e.set_defaults(fn=run)
