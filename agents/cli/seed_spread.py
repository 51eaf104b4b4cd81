"""``riser-gym seed-spread`` (:mod:`agents.studies.seed_spread`)."""

from __future__ import annotations

from agents.cli.common import command


def run(a) -> None:
    from agents.studies.seed_spread import run as run_study

    run_study(a)


def add(sub) -> None:
    from agents.studies.seed_spread import add_options

    p = command(sub, "seed-spread", "the spread of the benchmark over training seeds (two benchmark folders)")
    add_options(p)
    p.set_defaults(fn=run)
