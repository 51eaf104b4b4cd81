"""What the verbs of ``riser-gym`` share: the help formatter, the command factory, ``--set``, scenario
names, the controller help and the flags every resumable verb has."""

from __future__ import annotations

import argparse
from pathlib import Path

from agents.policy.agent import SHIPPED
from baselines.controllers import BASELINE_NAMES


def parse_set(items):
    """Parse ``key=value`` pairs (values as Python literals where possible)."""
    import ast

    out = {}
    for it in items or []:
        if "=" not in it:
            raise ValueError(f"--set {it!r} is invalid; allowed: key=value pairs, e.g. T=8.11e7")
        k, v = it.split("=", 1)
        try:
            out[k] = ast.literal_eval(v)
        except (ValueError, SyntaxError):
            out[k] = v
    return out


def writable_parent(path: Path, what: str) -> None:
    import os

    parent = path.resolve().parent
    if not parent.is_dir():
        raise ValueError(f"{what} {path}: folder {parent} does not exist")
    if not os.access(parent, os.W_OK):
        raise ValueError(f"{what} {path}: folder {parent} is not writable")


#: the widest line of ``--help`` (a wider terminal does not widen it)
HELP_WIDTH = 100


class Formatter(argparse.RawDescriptionHelpFormatter):
    """Help with each option's default (unless the help states it or there is none), in lines of at
    most :data:`HELP_WIDTH` characters."""

    def __init__(self, prog, indent_increment=2, max_help_position=24, width=None):
        import shutil

        width = min(width or shutil.get_terminal_size().columns - 2, HELP_WIDTH)
        super().__init__(prog, indent_increment, max_help_position, width)

    def _get_help_string(self, action):
        text = action.help or ""
        if "default" not in text and not any(action.default is v for v in (None, False, argparse.SUPPRESS)):
            text += " (default: %(default)s)"
        return text


def modifier_help() -> str:
    from riser_gym.scenarios import MODIFIERS, RANDOM_MODIFIER

    return ", ".join(f"~{m}" for m in [*MODIFIERS, RANDOM_MODIFIER])


def scenario_names() -> list[str]:
    from riser_gym.scenarios import SCENARIOS

    return list(SCENARIOS)


def scenario(text: str) -> str:
    """argparse type: a scenario name with optional plant modifiers (``paper~realistic``)."""
    from riser_gym.errors import InvalidArgument
    from riser_gym.scenarios import split_scenario

    try:
        split_scenario(text)
    except InvalidArgument as e:
        raise argparse.ArgumentTypeError(str(e)) from None
    return text


def suite_names() -> list[str]:
    from riser_gym.scenarios import BENCHMARK_SUITE

    return list(BENCHMARK_SUITE)


#: the algorithms of ``riser-gym train`` and ``sweep`` (agents.training.train.ALGOS; named here so that the
#: parser does not import torch; tests/test_cli.py checks they agree)
TRAIN_ALGOS = ("ppo", "sac", "ppo_lstm")

CONTROLLER_HELP = (
    "a baseline ("
    + ", ".join(BASELINE_NAMES)
    + "), a shipped agent ("
    + ", ".join(SHIPPED)
    + "), a run folder given as a path (./run, runs/ppo) or your own controller as module:attr "
    "(imports that module)"
)


def command(sub, name: str, help_: str, **kw) -> argparse.ArgumentParser:
    """A verb's parser: its help as description (in lines of at most :data:`HELP_WIDTH`), defaults
    shown, no abbreviated options."""
    import textwrap

    description = "\n".join(textwrap.fill(line, HELP_WIDTH) for line in help_.splitlines())
    return sub.add_parser(
        name, help=help_, description=description, formatter_class=Formatter, allow_abbrev=False, **kw
    )
