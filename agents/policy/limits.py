"""Bounds on counts and sizes from what the machine has, so that a huge number is refused with a
clear error before any work instead of allocating until the memory runs out.

The rule everywhere: a request may use at most half of the machine's physical memory
(:func:`memory_bytes`: ``os.sysconf`` pages x page size; 16 GiB where the platform does not say),
estimated from a stated size per item; worker processes at most :data:`ENVS_PER_CPU` per CPU
(``os.cpu_count``); the envs of one batched simulator only by memory."""

from __future__ import annotations

import os

#: worker processes per CPU core (more only time-slice the same cores)
ENVS_PER_CPU = 64


def memory_bytes() -> int:
    """The machine's physical memory in bytes (``os.sysconf``), else 16 GiB."""
    try:
        return int(os.sysconf("SC_PAGE_SIZE")) * int(os.sysconf("SC_PHYS_PAGES"))
    except (AttributeError, ValueError, OSError):
        return 16 << 30


def memory_budget() -> int:
    """Half of :func:`memory_bytes`: what one request may use."""
    return memory_bytes() // 2


def cpus() -> int:
    return os.cpu_count() or 1


def max_items(bytes_each: int) -> int:
    """How many items of ``bytes_each`` bytes fit :func:`memory_budget` (at least 1)."""
    return max(1, memory_budget() // max(1, int(bytes_each)))


def check_count(name: str, value, lo: int, hi: int, rule: str) -> int:
    """``value`` as an int in ``[lo, hi]``, else a ValueError naming ``name``, the value, the range
    and ``rule`` (how ``hi`` follows from the machine)."""
    import numbers

    try:
        whole = not isinstance(value, bool) and isinstance(value, numbers.Real) and int(value) == value
    except (OverflowError, ValueError):  # inf, nan
        whole = False
    if not whole:
        raise ValueError(f"{name}={value!r}; allowed: an integer in [{lo}, {hi}] ({rule})")
    if not lo <= value <= hi:
        raise ValueError(f"{name}={value!r} is out of range; allowed: an integer in [{lo}, {hi}] ({rule})")
    return int(value)
