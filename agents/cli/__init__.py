"""The ``riser-gym`` console command (``python -m agents.cli``): one module a verb, each adding its own
arguments (``add``) and running them (``run``). Every input is checked before any work starts."""

from __future__ import annotations

import argparse
import importlib
import sys

from agents.cli.common import Formatter
from riser_gym.errors import MissingExtra

#: the verbs, in the order of ``riser-gym --help``: module name = verb with ``_`` for ``-``
VERBS = (
    "simulate", "figures", "benchmark", "train", "train-sign", "distill", "convert-run", "sweep",
    "dataset", "tune", "multiseed", "seed-spread",
)  # fmt: skip

DESCRIPTION = """riser-gym: boundary vibration control of a 3-D marine riser (Gymnasium env RiserVessel-v0).

simulate and figures need only the core install; benchmark, train, train-sign, distill and
convert-run need the [rl] extra (pip install -e ".[rl]"); benchmark --backend ray and sweep the
[ray] extra, dataset the [dataset] extra. A first run: riser-gym benchmark --quick (about a minute)."""


def build_parser() -> argparse.ArgumentParser:
    from riser_gym import __version__

    # allow_abbrev=False: a misspelt long option (--resum) is an error, not another option
    p = argparse.ArgumentParser(
        prog="riser-gym", description=DESCRIPTION, formatter_class=Formatter, allow_abbrev=False
    )
    p.add_argument("--version", action="version", version=f"riser-gym {__version__}")
    sub = p.add_subparsers(dest="cmd", required=True, metavar="COMMAND")
    for verb in VERBS:
        importlib.import_module(f"agents.cli.{verb.replace('-', '_')}").add(sub)
    return p


def main(argv=None):
    args = build_parser().parse_args(argv)
    try:
        args.fn(args)
    # bad input, an unusable path or an optional extra not installed: one line, no traceback
    except (ValueError, OSError, MissingExtra) as e:
        msg = str(e).splitlines()[0] if str(e) else type(e).__name__
        print(f"riser-gym: error: {msg}", file=sys.stderr)
        return 2
    return 0
