"""Benchmark episodes: a :class:`Job` (controller, scenario, seed, length); :func:`run_batch`, which
runs a controller's jobs as one batch (one batched simulator, one batched ``predict`` per control
step), and :func:`run_job`, one episode alone. The process pool, the Ray backend, the sweep, the
datasets and :func:`agents.bench.evaluation.evaluate` run batches made by :func:`make_batches`.

A batch gives the same rows as its jobs run one at a time (every column of ``episodes.csv`` but
``wall_s``, bit for bit): the kernel steps each env as the single env does, the baselines treat
each row alone, and the trained agents run under fixed-order inference
(:mod:`agents.policy.fixed_order`) on both paths. ``wall_s`` of a batched episode is the batch's
wall time divided by its episodes.
"""

from __future__ import annotations

import functools
import sys
import time
from dataclasses import dataclass

from riser_gym.scenarios import BENCHMARK_SUITE as SCENARIO_SUITE

#: most episodes in one batch (memory: a 200 s episode records about 1.7 MB of riser shapes)
BATCH_SIZE = 128


@dataclass(frozen=True)
class Job:
    controller: str
    scenario: str
    seed: int
    episode_seconds: float
    record_every: int = 1


def job_kwargs(job: Job) -> dict:
    """The env keywords of a job's episode: the scenario's, the last action in the observation, and
    a trained agent's own observation keywords (:func:`agents.bench.registry.observation_kwargs`)."""
    from agents.bench.registry import observation_kwargs

    return dict(
        SCENARIO_SUITE[job.scenario],
        include_action=True,
        episode_seconds=job.episode_seconds,
        **observation_kwargs(job.controller),
    )


def _metrics(job: Job, traj, params: dict, wall_s: float) -> dict:
    from agents.bench.events import event_metrics, event_onsets
    from riser_gym.metrics import episode_metrics, rms_start

    m = episode_metrics(traj, t0=rms_start(job.episode_seconds))
    m.update(
        controller=job.controller,
        scenario=job.scenario,
        seed=job.seed,
        omega=traj.omega.tolist(),
        wall_s=wall_s,
    )
    secs = job.episode_seconds
    m.update(event_metrics(traj, event_onsets(params["actuators"], secs, rms_start(secs))))  # after wall_s
    return m


def run_job(job: Job, policy=None) -> tuple[dict, object]:
    """Run one episode: ``(metrics, trajectory if seed 0 else None)``. ``policy`` (a controller or
    a factory, :mod:`riser_gym.policy`) replaces the one ``job.controller`` names; a
    ``module:attr`` name is imported."""
    import gymnasium as gym

    import riser_gym  # noqa: F401
    from agents.bench.registry import policy_for
    from riser_gym.metrics import rollout

    kw = job_kwargs(job)
    env = gym.make("RiserVessel-v0", **kw)
    policy = policy_for(job.controller, env, kw, policy)
    t0 = time.perf_counter()
    traj = rollout(policy, env, seed=job.seed, record_every=job.record_every)
    m = _metrics(job, traj, env.unwrapped.episode_params, time.perf_counter() - t0)
    env.close()
    return m, (traj if job.seed == 0 else None)


@functools.cache
def _plant_key(controller: str, scenario: str):
    """What a batch of ``controller`` must share: the nominal plant its design sees (baselines and
    the user's controllers are built per plant), nothing for a trained agent."""
    from agents.bench.registry import BASELINES, nominal_plant
    from riser_gym.policy import is_import_path

    if controller in BASELINES or is_import_path(controller):
        return nominal_plant(job_kwargs(Job(controller, scenario, 0, 1.0)))
    return None


@functools.cache
def _grid_key(scenario: str, episode_seconds: float):
    """What one batched simulator needs its envs to share (:func:`riser_gym.metrics.rollout_batch`):
    the grid and numerics, the task settings (the deepwater task's limits) and the info."""
    from riser_gym.scenarios import build_config

    c = build_config(**job_kwargs(Job("zero", scenario, 0, episode_seconds)))
    return c.numerics, c.task, c.max_episode_steps, c.info


def make_batches(jobs: list[Job], size: int = BATCH_SIZE, live=()) -> list[list[Job]]:
    """The jobs in batches of at most ``size``: one controller, episode length, grid and task, and
    plant a batch (``live``: controller names given as objects, grouped by plant too), in the
    jobs' order, each group split into batches of nearly equal size."""
    groups: dict = {}
    for j in jobs:
        plant = _plant_key(j.controller if j.controller not in live else "m:o", j.scenario)
        grid = _grid_key(j.scenario, j.episode_seconds)
        groups.setdefault((j.controller, j.episode_seconds, j.record_every, grid, plant), []).append(j)
    out = []
    for g in groups.values():
        n = -(-len(g) // max(1, int(size)))
        k = -(-len(g) // n)
        out += [g[i : i + k] for i in range(0, len(g), k)]
    return out


_NOTED: set = set()


def _takes_batches(policy, obs) -> bool:
    """Whether ``policy.predict`` answers a batch of two observations with two actions."""
    import numpy as np

    try:
        a, _ = policy.predict(obs, state=None, episode_start=np.ones(len(obs), bool), deterministic=True)
        return np.shape(a) == (len(obs), 3)
    except Exception:  # noqa: BLE001 (a controller written for one observation)
        return False


def run_batch(jobs: list[Job], policy=None) -> list[tuple[Job, dict, object]]:
    """Run the jobs of one batch (:func:`make_batches`: one controller, episode length and plant)
    together; ``[(job, metrics, trajectory if seed 0 else None)]`` in the jobs' order. A user's
    controller (``policy``, or a ``module:attr`` name) whose ``predict`` takes only one observation
    runs its episodes one at a time (a one-line note; slower)."""
    import gymnasium as gym

    import riser_gym  # noqa: F401
    from agents.bench.registry import policy_for
    from riser_gym.metrics import rollout_batch
    from riser_gym.policy import is_factory, is_import_path

    jobs = list(jobs)
    name = jobs[0].controller
    kws = [job_kwargs(j) for j in jobs]
    env = gym.make("RiserVessel-v0", **kws[0])
    pol = policy_for(name, env, kws[0], policy)
    if policy is not None or is_import_path(name):  # the user's: check that it takes a batch
        obs0, _ = env.reset(seed=jobs[0].seed)
        probe = policy_for(name, env, kws[0], policy) if is_factory(policy) or policy is None else pol
        if not _takes_batches(probe, obs0[None].repeat(2, axis=0)):
            if name not in _NOTED:
                _NOTED.add(name)
                print(
                    f"note: controller {name!r} takes one observation at a time (predict on a batch "
                    "failed), so its episodes run one by one (slower)",
                    file=sys.stderr,
                    flush=True,
                )
            env.close()
            return [(j, *run_job(j, policy)) for j in jobs]
    env.close()
    t0 = time.perf_counter()
    runs = rollout_batch(pol, kws, [j.seed for j in jobs], record_every=jobs[0].record_every)
    share = (time.perf_counter() - t0) / len(jobs)
    return [
        (j, _metrics(j, traj, params, share), traj if j.seed == 0 else None)
        for j, (traj, params) in zip(jobs, runs)
    ]
