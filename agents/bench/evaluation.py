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

    import riser_gym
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


def evaluate(
    policy,
    scenarios=("paper",),
    seeds=3,
    episode_seconds: float = 200.0,
    compare=("zero", "ftc"),
    workers: int | None = None,
    progress: bool = False,
) -> EvaluationResult:
    """Run ``policy`` and the ``compare`` controllers on the same scenarios and seeds.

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

    Returns an :class:`EvaluationResult` (per-episode metrics and the summary table). Unknown
    names and objects without ``predict`` are a :class:`ValueError` before any episode runs.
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
        built = make_policy(policy, what=type(policy).__name__)  # validates (a factory: with PlantInfo())
        key = label_of(built, label_of(policy, getattr(policy, "__qualname__", type(policy).__name__)))
        if key in compare:
            raise ValueError(
                f"policy is named {key!r}, as a controller in compare={compare}; allowed: "
                "another name (set its `name` attribute)"
            )
        names = [key] + bm.check_controllers(compare) if compare else [key]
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
