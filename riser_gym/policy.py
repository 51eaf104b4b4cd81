"""The controller interface: the :class:`Policy` protocol every controller of the benchmark follows
(SB3's ``predict``); :class:`BatchedPolicy`, the one base that handles a single observation or a
batch and the episode starts, so a controller writes only what it does with a batch; and your own
controller by import path ``module:attr`` (:func:`load_controller`: importing that module runs its
code, the explicit opt-in; no other name imports anything) or as a *factory*, a callable that takes
the plant information (:class:`PlantInfo`) and returns a controller."""

from __future__ import annotations

import importlib
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Protocol, runtime_checkable

import numpy as np


@dataclass(frozen=True)
class PlantInfo:
    """What a controller designer knows about the plant (nominal values, SI units).

    Attributes:
        l: riser length [m]. M: vessel mass [kg]. u_M: saturation bound per direction [N].
        action_scale: newtons per unit action, per direction. x_scale, v_scale: observation scales.
        control_period: sampling period [s].
    """

    l: float = 1000.0
    M: float = 9.6e6
    u_M: tuple = (2e6, 2e6, 2e6)
    action_scale: tuple = (2e6, 2e6, 2e6)
    x_scale: float = 5.0
    v_scale: float = 1.0
    control_period: float = 0.06

    @classmethod
    def from_env(cls, env) -> PlantInfo:
        cfg = env.unwrapped.config if hasattr(env, "unwrapped") else env.config
        return cls(
            l=cfg.riser.l,
            M=cfg.riser.M,
            u_M=tuple(cfg.actuators.u_M),
            action_scale=tuple(cfg.action_scale),
            x_scale=cfg.task.x_scale,
            v_scale=cfg.task.v_scale,
            control_period=cfg.numerics.control_period,
        )

    def measurements(self, obs):
        """(x_l, x'_l, v_l) [m, -, m/s], each (n, 3), from the scaled boundary observation."""
        from riser_gym.observation import decode

        m = decode(np.reshape(obs, (-1, np.shape(obs)[-1])), self.x_scale, self.v_scale, self.l)
        return m["displacement"], m["slope"], m["velocity"]


@runtime_checkable
class Policy(Protocol):
    """Anything the benchmark can run: a baseline, a trained agent, an SB3 model, your own class.

    ``predict`` takes one observation (n_obs,) or a batch (n, n_obs) and returns the action(s) in
    [-1, 1] (the same leading shape) and a recurrent state (or None); ``episode_start`` (n,) marks
    the envs whose episode starts with this observation. ``reset()`` forgets every episode.
    """

    def predict(self, obs, state: Any = None, episode_start=None, deterministic: bool = True): ...

    def reset(self) -> None: ...


class BatchedPolicy:
    """Base for controllers with per-env memory: ``predict`` converts the observation to a batch,
    tracks the batch size and the episode starts, and calls the subclass's hooks:

    * ``_begin(n)``: a batch of n envs starts (forget everything, allocate per-env state);
    * ``_act(batch, start, deterministic) -> actions (n, 3)``: ``start`` (n,) bool marks the envs
      whose episode starts now (all of them after ``_begin``).
    """

    #: dtype the observations are converted to
    obs_dtype = np.float64

    def reset(self, n_envs: int | None = None) -> None:
        """Forget every episode; with ``n_envs``, start a batch of that size now."""
        self._batch = None
        if n_envs is not None:
            self._batch = int(n_envs)
            self._begin(self._batch)

    def _begin(self, n: int) -> None:
        pass

    def _act(self, batch: np.ndarray, start: np.ndarray, deterministic: bool) -> np.ndarray:
        raise NotImplementedError

    def _check(self, batch: np.ndarray) -> None:
        """Raise ValueError for an observation this controller cannot use (override)."""

    def predict(self, obs, state=None, episode_start=None, deterministic=True):
        obs = np.asarray(obs, dtype=self.obs_dtype)
        single = obs.ndim == 1
        batch = obs.reshape(1, -1) if single else obs
        self._check(batch)
        n = batch.shape[0]
        if n != getattr(self, "_batch", None):
            self._batch = n
            self._begin(n)
            start = np.ones(n, bool)
        elif episode_start is None:
            start = np.zeros(n, bool)
        else:
            start = np.broadcast_to(np.asarray(episode_start, bool), (n,))
        action = self._act(batch, start, deterministic)
        return (action[0] if single else action), state


# ---- your own controller: import paths and factories ----------------------------------------------

_IDENT = r"[A-Za-z_][A-Za-z0-9_]*"
_IMPORT_PATH = re.compile(rf"^{_IDENT}(\.{_IDENT})*:{_IDENT}(\.{_IDENT})*$")


def refuse_file_path(spec) -> None:
    """ValueError with the dotted form for a controller written as ``path/to/file.py:attr``."""
    if isinstance(spec, str) and ":" in spec and ("/" in spec or ".py:" in spec):
        mod, attr = spec.rsplit(":", 1)
        mod = mod.removesuffix(".py").replace("/", ".").strip(".")
        raise ValueError(
            f"controller {spec!r} is a file path; allowed: the module's dotted name, e.g. '{mod}:{attr}' "
            "(run from the folder that holds it)"
        )


def is_import_path(spec) -> bool:
    """Whether ``spec`` is written ``module:attr`` (dotted identifiers on both sides of one ':')."""
    return isinstance(spec, str) and _IMPORT_PATH.match(spec) is not None


def import_object(path: str):
    """The object named by the import path ``module:attr`` (imports ``module``: runs its code).

    Any failure is a :class:`ValueError` with a one-line message.
    """
    refuse_file_path(path)
    if not is_import_path(path):
        raise ValueError(
            f"controller {path!r} is not an import path; allowed: 'module:attr', e.g. "
            "'mypkg.controllers:make_policy'"
        )
    mod_name, attr = path.split(":")
    try:
        obj = _import(mod_name)
    except ModuleNotFoundError as e:
        hint = ""
        if e.name and mod_name.split(".")[0] == e.name.split(".")[0]:
            hint = f"; is its folder on PYTHONPATH? (e.g. PYTHONPATH={Path.cwd()})"
        raise ValueError(
            f"controller {path!r}: module {mod_name!r} cannot be imported (ModuleNotFoundError: {e}){hint}"
        ) from None
    except Exception as e:  # the user's module failed while it ran
        msg = str(e).splitlines()[0] if str(e) else ""
        raise ValueError(
            f"controller {path!r}: importing module {mod_name!r} failed ({type(e).__name__}: {msg})"
        ) from None
    for part in attr.split("."):
        if not hasattr(obj, part):
            raise ValueError(f"controller {path!r}: module {mod_name!r} has no attribute {attr!r}")
        obj = getattr(obj, part)
    return obj


def _import(mod_name: str):
    """``importlib.import_module``; a module not found on ``sys.path`` is looked up in the
    working folder too (as ``python -m`` would find it), so the console script and ``python -m
    agents.cli`` resolve the same paths. Only the named module's top-level module or package is
    taken from the working folder: the working folder is never put on ``sys.path``, so nothing
    else there (a ``numpy.py``, an ``rliable.py``) is imported, now or later in the run."""
    import sys
    from importlib.machinery import PathFinder
    from importlib.util import module_from_spec

    try:
        return importlib.import_module(mod_name)
    except ModuleNotFoundError as e:
        top = mod_name.split(".")[0]
        cwd = str(Path.cwd())
        if e.name != top or cwd in sys.path or "" in sys.path:
            raise
        spec = PathFinder.find_spec(top, [cwd])
        if spec is None or spec.loader is None:
            raise
        module = module_from_spec(spec)
        sys.modules[top] = module
        try:
            spec.loader.exec_module(module)
        except BaseException:
            sys.modules.pop(top, None)
            raise
        return importlib.import_module(mod_name)


def is_factory(obj) -> bool:
    """A factory: a callable that is not itself a controller instance (a class counts as a factory)."""
    return callable(obj) and (isinstance(obj, type) or not hasattr(obj, "predict"))


def make_policy(obj, plant=None, what: str | None = None):
    """The controller ``obj`` itself, or the one its factory returns for ``plant``
    (a :class:`PlantInfo`, or a callable returning one, called only for a
    factory; default ``PlantInfo()``, the paper's nominal plant). ``what`` names it in errors."""
    what = what or repr(obj)
    if is_factory(obj):
        if callable(plant) and not hasattr(plant, "measurements"):
            plant = plant()
        if plant is None:
            plant = PlantInfo()
        try:
            policy = obj(plant)
        except Exception as e:
            msg = str(e).splitlines()[0] if str(e) else ""
            raise ValueError(
                f"controller {what}: calling the factory with the plant information failed "
                f"({type(e).__name__}: {msg})"
            ) from None
        if not callable(getattr(policy, "predict", None)):
            raise ValueError(
                f"controller {what}: the factory returned {type(policy).__name__}, which has no "
                "predict(obs, state=None, episode_start=None, deterministic=True) method"
            )
        return policy
    if not callable(getattr(obj, "predict", None)):
        raise ValueError(
            f"controller {what}: {type(obj).__name__} has no predict(obs, state=None, "
            "episode_start=None, deterministic=True) method and is not a factory (a callable "
            "taking the plant information)"
        )
    return obj


def load_controller(path: str, plant=None):
    """The controller of import path ``module:attr`` (an object with ``predict``, or a factory
    called with ``plant``); a :class:`ValueError` with a one-line message if it is none."""
    return make_policy(import_object(path), plant, what=repr(path))


def label_of(policy, default: str) -> str:
    """The controller's ``name`` attribute if it is a non-empty string, else ``default``."""
    name = getattr(policy, "name", None)
    return name if isinstance(name, str) and name.strip() else default
