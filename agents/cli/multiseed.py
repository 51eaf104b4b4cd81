"""``riser-gym multiseed`` (:mod:`agents.studies.multiseed`)."""

from __future__ import annotations

from agents.cli.common import command


def run(a) -> None:
    from agents.studies.multiseed import run as run_study

    run_study(a)


def add(sub) -> None:
    from agents.studies.multiseed import add_options

    p = command(
        sub,
        "multiseed",
        "training curves, the selection rule and suite rows over training seeds of run groups (resumable)",
    )
    add_options(p)
    p.set_defaults(fn=run)
