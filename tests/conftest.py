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
