import os
import signal

os.environ.setdefault("MPLBACKEND", "Agg")

# A shell without job control (a script, `sh -c`, CI) starts `cmd &` with SIGINT ignored, and an
# ignored signal stays ignored across exec: the Ctrl-C tests' own handler checks and the Pythons
# they start would never see KeyboardInterrupt. A handled signal is reset to the default at exec,
# so the children get Python's own handler (and this pytest stops on a SIGINT to its group).
if signal.getsignal(signal.SIGINT) is signal.SIG_IGN:
    signal.signal(signal.SIGINT, signal.default_int_handler)

try:  # no wall-clock deadline per example: the first one includes numba's compilation, and the
    # machines CI runs on are shared (properties are checked, not speed)
    from hypothesis import settings

    settings.register_profile("riser", deadline=None)
    settings.load_profile("riser")
except ImportError:
    pass


# Modules whose tests import JAX in this process (SBX). JAX starts threads, and a process pool
# forked after that may deadlock (JAX warns so, e.g. in test_tune.py's pools): they run last.
JAX_MODULES = ("test_sbx_sac.py",)


def pytest_collection_modifyitems(items):
    items.sort(key=lambda item: item.path.name in JAX_MODULES)  # stable: the order is kept otherwise
