"""One benchmark episode: a :class:`Job` (controller, scenario, seed, length) and :func:`run_job`,
which the process pool, the Ray backend, the sweep, the datasets and :func:`agents.bench.evaluation.evaluate`
all run."""

from __future__ import annotations

import functools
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


def _make_policy(name: str, env):
    from agents.policy.loading import is_agent
    from baselines.controllers import make_controller

    return _agent(name) if is_agent(name) else make_controller(name, env)


@functools.cache
def _agent(name: str):
    """A trained agent, loaded once per process (one torch thread: small MLPs only lose by more)."""
    from agents.policy.loading import limit_torch_threads, load_agent

    limit_torch_threads()
    return load_agent(name)


def run_job(job: Job, policy=None) -> tuple[dict, object]:
    """Run one episode: ``(metrics, trajectory if seed 0 else None)``. ``policy`` (a controller or
    a factory, :mod:`riser_gym.policy`) replaces the one ``job.controller`` names; a
    ``module:attr`` name is imported."""
    import gymnasium as gym

    import riser_gym  # noqa: F401
    from riser_gym.metrics import episode_metrics, rms_start, rollout
    from riser_gym.policy import import_object, is_import_path, make_policy
    from riser_gym.scenarios import split_scenario

    kw = dict(SCENARIO_SUITE[job.scenario], include_action=True, episode_seconds=job.episode_seconds)
    env = gym.make("RiserVessel-v0", **kw)

    nominal = {k: v for k, v in kw.items() if k not in ("T", "M", "randomize")}
    nominal["scenario"] = split_scenario(kw["scenario"])[0]  # plant modifiers stay unknown too

    def nominal_plant():  # a design sees the nominal plant: held-out physics stays unknown to it
        from baselines.controllers import PlantInfo

        return PlantInfo.from_env(gym.make("RiserVessel-v0", **nominal))

    key = job.controller
    if policy is None and is_import_path(key):
        policy = import_object(key)  # the module is imported once per process
    if policy is not None:
        policy = make_policy(policy, nominal_plant, what=repr(key))  # a factory: called per job
    else:
        policy = _make_policy(key, env)  # agents load once per process; baselines per job
        if hasattr(policy, "plant"):  # a baseline
            policy.plant = nominal_plant()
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
