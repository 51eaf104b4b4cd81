"""One benchmark episode: a :class:`Job` (controller, scenario, seed, length) and :func:`run_job`,
which the process pool, the Ray backend, the sweep, the datasets and :func:`agents.bench.evaluation.evaluate`
all run."""

from __future__ import annotations

import time
from dataclasses import dataclass

from riser_gym.scenarios import BENCHMARK_SUITE as SCENARIO_SUITE


@dataclass(frozen=True)
class Job:
    controller: str
    scenario: str
    seed: int
    episode_seconds: float
    record_every: int = 1


def run_job(job: Job, policy=None) -> tuple[dict, object]:
    """Run one episode: ``(metrics, trajectory if seed 0 else None)``. ``policy`` (a controller or
    a factory, :mod:`riser_gym.policy`) replaces the one ``job.controller`` names; a
    ``module:attr`` name is imported."""
    import gymnasium as gym

    import riser_gym  # noqa: F401
    from agents.bench.registry import policy_for
    from riser_gym.metrics import episode_metrics, rms_start, rollout

    kw = dict(SCENARIO_SUITE[job.scenario], include_action=True, episode_seconds=job.episode_seconds)
    env = gym.make("RiserVessel-v0", **kw)
    policy = policy_for(job.controller, env, kw, policy)
    t0 = time.perf_counter()
    traj = rollout(policy, env, seed=job.seed, record_every=job.record_every)
    m = episode_metrics(traj, t0=rms_start(job.episode_seconds))
    m.update(
        controller=job.controller,
        scenario=job.scenario,
        seed=job.seed,
        omega=traj.omega.tolist(),
        wall_s=time.perf_counter() - t0,
    )
    from agents.bench.events import episode_event_metrics

    m.update(episode_event_metrics(traj, env, kw, job.episode_seconds))  # columns after wall_s
    env.close()
    keep = traj if job.seed == 0 else None
    return m, keep
