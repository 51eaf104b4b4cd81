"""``riser-gym tune``."""

from __future__ import annotations

import shlex
import sys

from agents.cli.common import command


def run(a):
    try:
        from baselines.tune import main as tune_main

        flags = [f for f, on in (("--quick", a.quick), ("--resume", a.resume), ("--force", a.force)) if on]
        tune_main(["--out", a.out, *flags])
    except KeyboardInterrupt:
        from baselines.tune import episodes_log

        print(
            f"riser-gym: tune interrupted; {a.out} not written; the finished episodes are in "
            f"{episodes_log(a.out)}; continue with: riser-gym tune --resume --out {shlex.quote(a.out)}"
            + (" --quick" if a.quick else ""),
            file=sys.stderr,
        )
        raise SystemExit(130) from None


def add(sub) -> None:
    from baselines.tune import add_options as tune_options

    u = command(sub, "tune", "rerun the AdaptiveFTC gain search")
    tune_options(u)
    u.set_defaults(fn=run)
