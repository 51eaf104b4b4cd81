import os

os.environ.setdefault("MPLBACKEND", "Agg")

try:  # no wall-clock deadline per example: the first one includes numba's compilation, and the
    # machines CI runs on are shared (properties are checked, not speed)
    from hypothesis import settings

    settings.register_profile("riser", deadline=None)
    settings.load_profile("riser")
except ImportError:
    pass
