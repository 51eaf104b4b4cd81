"""Bring your own controller: evaluate it on the benchmark's scenarios, beside the shipped ones.

A *controller* is any object with ``predict(obs, state=None, episode_start=None,
deterministic=True) -> (action, state)`` (and, optionally, ``reset()``): a baseline, an SB3
model, :func:`agents.load`'s policy or your own class. A *factory* is a callable that takes the
plant information (:class:`baselines.controllers.PlantInfo`: l, M, u_M, action_scale, the
observation scales, the control period) and returns a controller; the benchmark calls it once
per episode with the *nominal* plant of the episode's scenario (held-out physics stays unknown
to it, as for the baselines), so a factory is the way to give a controller the right u_M and
action scale on every scenario (``tight_saturation`` has u_M = 3e5 N). A class taking the plant
is a factory too.

The benchmark env is ``gym.make("RiserVessel-v0", **scenario, include_action=True,
episode_seconds=...)``: the observation has 15 values (the 12 boundary values of
:meth:`PlantInfo.measurements`, then the last clipped action); the action is in [-1, 1]
(newtons / ``action_scale``). Metrics: :func:`riser_gym.metrics.episode_metrics` (the columns of
``episodes.csv``).

From the command line, ``module:attr`` names your controller or factory by import path::

    riser-gym benchmark --controllers mypkg.mod:make_policy,ftc,ppo_sign --seeds 2 --seconds 60
    riser-gym simulate --controller mypkg.mod:make_policy

Importing that module runs its code: the ``module:attr`` form is the explicit opt-in, and no
other controller name imports anything. The module must be importable (installed, or its folder
on ``PYTHONPATH``, or in the current folder). The
summary labels it by the controller's ``name`` attribute, if it has one, else by the import
path. From Python, :func:`evaluate` takes the object, the factory or the import path itself::

    import agents
    res = agents.evaluate(make_policy, scenarios=["paper", "sign_flip"], seeds=2,
                             episode_seconds=60, compare=("zero", "ftc"))
    print(res.markdown)          # the summary table, your controller beside ZeroControl and AdaptiveFTC
    res.episodes                 # one dict per episode, the columns of episodes.csv

``agents.evaluate`` is this function, imported on first use (``import riser_gym`` imports
none of the agents, the benchmark or torch).
"""

from __future__ import annotations

import numbers
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from riser_gym.metrics import rms_start
from riser_gym.policy import import_object, is_import_path, label_of, make_policy  # noqa: F401


@dataclass
class EvaluationResult:
    """What :func:`evaluate` returns.

    Attributes:
        episodes: one dict per episode (scenario, controller, seed order): the columns of the
            benchmark's ``episodes.csv`` (controller, scenario, seed, omega, the metrics of
            :func:`riser_gym.metrics.episode_metrics`, wall_s).
        summary: ``{"scenario|controller": {metric: (mean, 95 % half-width), "n", "diverged"}}``.
        markdown: the summary table (as in the benchmark's summary.md): the compact scenario x
            controller table, then every metric per scenario.
        controller: the key of the evaluated policy in ``episodes`` and ``summary``.
        controllers: every key, the evaluated policy first, then ``compare``.
        labels: the display name of each key.
    """

    episodes: list
    summary: dict
    markdown: str
    controller: str
    controllers: list
    labels: dict = field(default_factory=dict)

    def __str__(self) -> str:
        return self.markdown

    def to_csv(self, path) -> Path:
        """Write ``episodes`` as an ``episodes.csv`` (the benchmark's format)."""
        from agents.bench.records import csv_line, episode_fields, episode_line
        from riser_gym.files import atomic_write

        names = episode_fields(self.episodes[0])
        path = Path(path)
        atomic_write(path, csv_line(names) + "".join(episode_line(names, m) for m in self.episodes))
        return path


# ---- your policy on the benchmark's observation ---------------------------------------------------

#: the observation keywords a policy may ask for (the rest of the env is the benchmark's)
OBSERVATION_KWARGS = ("include_action", "observation")


def yours(key: str, compared) -> str:
    """``key``, or ``"<key> (yours)"`` when it reads as a shipped controller's name or label or as
    one of ``compared`` (an SB3 ``PPO`` beside the shipped ``ppo``, labelled "PPO")."""
    from agents.bench.registry import LABELS, label

    taken = {n.casefold() for n in (*LABELS, *LABELS.values(), *compared)}
    taken |= {label(c).casefold() for c in compared}
    return f"{key} (yours)" if key.casefold() in taken else key


def _observation_sizes() -> tuple[int, int]:
    """(values of the benchmark's observation, of the boundary observation without the action)."""
    import gymnasium as gym

    import riser_gym  # noqa: F401

    full = gym.make("RiserVessel-v0", include_action=True, episode_seconds=1.0)
    plain = gym.make("RiserVessel-v0", include_action=False, episode_seconds=1.0)
    return full.observation_space.shape[0], plain.observation_space.shape[0]


def _wanted(policy, built, env_kwargs, n_bench: int, n_plain: int) -> bool:
    """Whether the policy takes the last action (``include_action``): given, else the policy's
    ``env_kwargs``, else its observation space's size, else True (the benchmark's)."""
    given = dict(env_kwargs or {})
    bad = sorted(set(given) - set(OBSERVATION_KWARGS))
    if bad:
        raise ValueError(
            f"env_kwargs has {bad}: the benchmark's plant, episode and scenarios are the same for "
            f"every controller (episode_seconds= and scenarios= choose them); allowed keys: "
            f"{list(OBSERVATION_KWARGS)}"
        )
    if not given:
        for obj in (built, policy):
            kw = getattr(obj, "env_kwargs", None)
            if isinstance(kw, dict):
                given = {k: kw[k] for k in OBSERVATION_KWARGS if k in kw}
                break
    if given.get("observation", "boundary") != "boundary":
        raise ValueError(
            f"env_kwargs observation={given['observation']!r}: the benchmark's controllers see the "
            "boundary (what the paper's law measures); allowed: 'boundary' (train on it)"
        )
    if "include_action" in given:
        return bool(given["include_action"])
    shape = getattr(getattr(built, "observation_space", None), "shape", None)
    return not (shape is not None and tuple(shape) == (n_plain,))


def _shape_error(key, got, n_policy: int, n_bench: int, n_plain: int, why: str = "") -> ValueError:
    stack = ""
    if got and got[0] > n_bench and got[0] % n_bench == 0:
        stack = (
            f" ({got[0]} = {got[0] // n_bench} frames of {n_bench}: a frame stack, which a controller "
            "has to keep itself; agents.load does it for a riser-gym train run)"
        )
    return ValueError(
        f"policy {key!r} takes observations of shape {tuple(got) if got else '?'}{why}{stack}; the "
        f"benchmark gives it ({n_policy},): gym.make('RiserVessel-v0', include_action=True) has "
        f"{n_bench} values, the {n_plain} boundary values then the last action. Fix: train on that "
        "env (RiserSB3VecEnv(n, include_action=True) for SB3), or pass "
        "env_kwargs={'include_action': False} if the policy was trained on the 12 boundary values"
    )


class ObservationView:
    """A policy trained without the last action, on the benchmark's observation: it gets the first
    ``n`` values (the boundary's); ``name``, ``reset`` and ``predict`` are the policy's."""

    def __init__(self, policy, n: int):
        self.policy, self.n = policy, int(n)
        name = getattr(policy, "name", None)
        if isinstance(name, str):
            self.name = name

    def reset(self):
        reset = getattr(self.policy, "reset", None)
        if callable(reset):
            reset()

    def predict(self, obs, state=None, episode_start=None, deterministic=True):
        obs = np.asarray(obs)[..., : self.n]
        return self.policy.predict(obs, state=state, episode_start=episode_start, deterministic=deterministic)


def fit_observation(policy, built, key: str, env_kwargs=None):
    """``policy`` (an object or a factory) fitted to the benchmark's observation and checked
    before any episode: the first 12 values for a policy without the last action; a policy whose
    ``observation_space`` or first ``predict`` (on zeros; ``built``, the instance made for the
    check) does not fit is a ValueError naming the fix."""
    from riser_gym.policy import is_factory, make_policy

    n_bench, n_plain = _observation_sizes()
    n_policy = n_bench if _wanted(policy, built, env_kwargs, n_bench, n_plain) else n_plain
    shape = getattr(getattr(built, "observation_space", None), "shape", None)
    if shape is not None and tuple(shape) != (n_policy,):
        raise _shape_error(key, tuple(shape), n_policy, n_bench, n_plain)
    factory = is_factory(policy)
    if factory or callable(getattr(built, "reset", None)) or shape is not None:
        # a fresh instance, or one that forgets the probe at the first episode's reset
        try:
            action, _ = built.predict(np.zeros(n_policy, np.float32), deterministic=True)
        except Exception as e:
            msg = str(e).splitlines()[0] if str(e) else ""
            raise _shape_error(
                key, shape, n_policy, n_bench, n_plain, f" (predict failed: {type(e).__name__}: {msg})"
            ) from None
        if np.shape(action) != (3,):
            raise ValueError(
                f"policy {key!r}: predict on one observation returned an action of shape "
                f"{np.shape(action)}; allowed: (3,), the force per direction f, g, h in [-1, 1]"
            )
        if not factory and callable(getattr(built, "reset", None)):
            built.reset()
    if n_policy == n_bench:
        return policy
    if factory:
        return lambda plant: ObservationView(make_policy(policy, plant, what=repr(key)), n_policy)
    return ObservationView(policy, n_policy)


def evaluate(
    policy,
    scenarios=("paper",),
    seeds=3,
    episode_seconds: float = 200.0,
    compare=("zero", "ftc"),
    workers: int | None = None,
    progress: bool = False,
    env_kwargs: dict | None = None,
) -> EvaluationResult:
    """Run ``policy`` and the ``compare`` controllers on the same scenarios and seeds.

    Every controller sees the benchmark's env, ``gym.make("RiserVessel-v0", **scenario,
    include_action=True)``: 15 observation values, the 12 boundary values then the last action. A
    policy trained without the last action (``include_action=False``: 12 values) gets the first 12:
    say so with ``env_kwargs={"include_action": False}``, or let it be read from the policy (an
    ``env_kwargs`` attribute, as :func:`agents.load`'s policies have, or the ``observation_space``
    of an SB3 model). The observation shape is checked before the first episode.

    Args:
        policy: a controller (anything with ``predict``), a factory (a callable taking the
            :class:`~baselines.controllers.PlantInfo`, called per episode with the scenario's
            nominal plant), or a name: ``module:attr`` (import path), a baseline (``zero``,
            ``pd``, ``ftc``, ``ftc-table1``), a shipped agent (``ppo_sign``, ...) or a run folder path.
        scenarios: names of the benchmark's suite (:data:`agents.bench.benchmark.SCENARIO_SUITE`).
        seeds: a number n (seeds 0..n-1, as ``riser-gym benchmark --seeds n``) or a list of seeds.
        episode_seconds: episode length [s]; the RMS metrics count t >= ``riser_gym.metrics.rms_start``.
        compare: controller names run beside it (shipped ones: zero, pd, ftc, ppo, sac, ppo_sign, ...).
        workers: processes. A live object or factory runs in this process (it need not pickle),
            so with one of those everything runs here; a name may use up to 2 processes.
        env_kwargs: the observation keywords ``policy`` was trained with: ``include_action``
            (default: read from the policy, else True) and ``observation`` (only ``"boundary"``:
            the benchmark's plant and observation are the same for every controller).

    Returns an :class:`EvaluationResult` (per-episode metrics and the summary table). Unknown
    names, objects without ``predict`` and a policy whose observation shape does not fit are a
    :class:`ValueError` before any episode runs. A policy whose name is a shipped controller's
    (an SB3 ``PPO`` beside the shipped ``ppo``) is labelled ``"<name> (yours)"``.
    """
    from agents.bench import benchmark as bm

    compare = [str(c) for c in (compare or ())]
    scenarios = [str(s) for s in ([scenarios] if isinstance(scenarios, str) else scenarios)]
    if isinstance(seeds, bool):
        raise ValueError(f"seeds={seeds!r}; allowed: an integer >= 1 or a list of integers")
    if isinstance(seeds, numbers.Real) and not isinstance(seeds, numbers.Integral) and int(seeds) != seeds:
        raise ValueError(f"seeds={seeds!r}; allowed: an integer >= 1 or a list of integers")
    seed_list = list(range(int(seeds))) if isinstance(seeds, numbers.Real) else [int(s) for s in seeds]
    if not seed_list or len(set(seed_list)) < len(seed_list):
        raise ValueError(f"seeds={seeds!r}; allowed: an integer >= 1 or a list of distinct integers")
    labels: dict = {}
    live = {}
    if isinstance(policy, (str, Path)):
        key = str(policy)
        names = bm.check_controllers([key] + compare)
    else:
        if env_kwargs is not None and not isinstance(env_kwargs, dict):
            raise ValueError(f"env_kwargs={env_kwargs!r}; allowed: a dict, e.g. {{'include_action': False}}")
        built = make_policy(policy, what=type(policy).__name__)  # validates (a factory: with PlantInfo())
        key = label_of(built, label_of(policy, getattr(policy, "__qualname__", type(policy).__name__)))
        compared = bm.check_controllers(compare) if compare else []
        key = yours(key, compared)
        policy = fit_observation(policy, built, key, env_kwargs)
        names = [key] + compared
        labels[key] = key
        live[key] = policy
    # the shipped settings checks (scenario names, episode length)
    bm._check_settings(
        {"controllers": ["zero"], "scenarios": scenarios, "seeds": 1, "episode_seconds": episode_seconds}
    )
    jobs = [
        bm.Job(c, sc, seed, float(episode_seconds)) for sc in scenarios for c in names for seed in seed_list
    ]
    if workers is not None and (isinstance(workers, bool) or int(workers) != workers or workers < 1):
        raise ValueError(f"workers={workers!r}; allowed: an integer >= 1 or None")
    import os

    n_workers = 1 if live else min(workers or min(2, os.cpu_count() or 1), len(jobs))
    done = {}
    runs = bm.run_jobs(jobs, n_workers, policies=live)
    try:
        for i, (job, m, _traj) in enumerate(runs, 1):
            done[bm.episode_key(job)] = m
            if progress:
                print(
                    f"evaluate: {i}/{len(jobs)} {job.scenario} {job.controller} seed {job.seed}", flush=True
                )
    finally:
        runs.close()
    rows = [done[bm.episode_key(j)] for j in jobs]
    episodes = [{k: m[k] for k in bm.episode_fields(m)} for m in rows]
    summary = bm.summarize(episodes)
    shown = {c: bm.label(c, labels) for c in names}
    md = (
        f"RMS deflection over the riser and t >= {rms_start(episode_seconds):g} s, transverse "
        f"(mean of f and g) / axial h [m], {len(seed_list)} seed(s), {float(episode_seconds):g} s episodes:\n\n"
        + bm.compact_markdown(episodes, scenarios, names, labels=labels)
        + "\nPer scenario: mean ± 95 % t-interval over the seeds.\n"
        + bm.markdown(summary, scenarios, names, labels=labels)
    )
    return EvaluationResult(
        episodes=episodes, summary=summary, markdown=md, controller=key, controllers=names, labels=shown
    )
