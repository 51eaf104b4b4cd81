"""``riser-gym distill``."""

from __future__ import annotations

from agents.cli.common import command


def run(a):
    from agents.training.distill import distill

    over = {} if a.budget_seconds is None else {"budget_s": a.budget_seconds}
    out = distill(a.teacher, a.out, seed=a.seed, config=a.config, force=a.force, **over)
    print(f"saved {out}/policy.safetensors, normalization.json, config.json, evaluations.npz")


def add(sub) -> None:
    d = command(
        sub,
        "distill",
        "distil a privileged teacher run (agents/configs/ppo_teacher.yml) into a history-based "
        "student by DAgger (agents/training/distill.py)",
    )
    d.add_argument("--teacher", required=True, help="run folder of agents/configs/ppo_teacher.yml")
    d.add_argument("--out", required=True, help="student run folder")
    d.add_argument("--seed", type=int, default=0, help="seed of the rollouts, the init and the eval episodes")
    d.add_argument("--config", default=None, help="settings YAML (default agents/configs/student.yml)")
    d.add_argument(
        "--budget-seconds",
        type=float,
        default=None,
        help="seconds of distillation (default: budget_s of the YAML)",
    )
    d.add_argument("--force", action="store_true", help="delete the results already in --out first")
    d.set_defaults(fn=run)
