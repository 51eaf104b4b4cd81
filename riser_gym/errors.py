"""The package's two errors and the one way to ask for an optional extra."""

from __future__ import annotations

import importlib


class InvalidArgument(ValueError, TypeError):
    """A rejected input: the message names the parameter, the value and what is allowed.

    Both a ``ValueError`` and a ``TypeError`` (wrong values and wrong types alike), as numpy's
    ``AxisError`` is both a ValueError and an IndexError.
    """


class MissingExtra(ImportError):
    """An optional dependency is not installed; the message says which extra installs it."""


def require_extra(module: str, extra: str, what: str):
    """``importlib.import_module(module)``, or :class:`MissingExtra` saying that ``what`` needs
    ``pip install -e ".[<extra>]"`` in a clone of riser-gym (with the import error's own message)."""
    try:
        return importlib.import_module(module)
    except ImportError as e:
        raise MissingExtra(
            f'{what} needs the [{extra}] extra: pip install -e ".[{extra}]" (in a clone of riser-gym; {e})'
        ) from None
