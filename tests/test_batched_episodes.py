"""The benchmark's batched episodes (agents.bench.jobs.run_batch) give the one-episode rows."""

import math

import numpy as np
import pytest

from agents.bench.jobs import Job, make_batches, run_batch, run_job
from riser_gym.errors import InvalidArgument
from riser_gym.metrics import rollout_batch
from riser_gym.scenarios import suite_seeds

SCENARIOS = ["paper", "heldout_T+20%", "sign_flip", "tight_saturation", "paper~rand", "paper~realistic"]


def _same(a, b):
    return a == b or (isinstance(a, float) and math.isnan(a) and math.isnan(b))


def _check(controllers, seconds):
    jobs = [Job(c, s, seed, seconds) for s in SCENARIOS for c in controllers for seed in suite_seeds(s, 2)]
    single = {(j.controller, j.scenario, j.seed): run_job(j)[0] for j in jobs}
    batches = make_batches(jobs)
    assert len(batches) < len(jobs)
    for b in batches:
        for j, m, traj in run_batch(b):
            one = single[j.controller, j.scenario, j.seed]
            assert list(m) == list(one)
            bad = [k for k in one if k != "wall_s" and not _same(one[k], m[k])]
            assert not bad, (j, bad)
            assert (traj is None) == (j.seed != 0)


def test_numpy_controllers_bitwise():
    """zero, pd, ftc: every column but wall_s equal, on plants, faults and randomised draws that
    differ within a batch (tight_saturation: its own plant, so its own batch)."""
    _check(["zero", "pd", "ftc"], 12.0)


def test_trained_agents_bitwise():
    """Fixed-order inference: a trained agent's batched rows equal its one-episode rows."""
    pytest.importorskip("torch")
    _check(["ppo", "ppo_lstm", "ppo_rma"], 3.0)


def test_batches_group_by_controller_and_plant():
    jobs = [Job(c, s, 0, 5.0) for s in ("paper", "tight_saturation", "sign_flip") for c in ("ftc", "ppo")]
    groups = make_batches(jobs, size=2)
    assert all(len({j.controller for j in g}) == 1 for g in groups)
    ftc = [sorted(j.scenario for j in g) for g in groups if g[0].controller == "ftc"]
    assert sorted(ftc) == [["paper", "sign_flip"], ["tight_saturation"]]
    assert sorted(len(g) for g in groups if g[0].controller == "ppo") == [1, 2]


def test_rollout_batch_refuses_mixed_grids():
    from baselines.controllers import ZeroControl

    with pytest.raises(InvalidArgument, match="one grid"):
        rollout_batch(
            ZeroControl(), [dict(episode_seconds=1.0), dict(episode_seconds=1.0, n_cells=10)], [0, 0]
        )
    with pytest.raises(InvalidArgument, match="one seed per"):
        rollout_batch(ZeroControl(), [dict(episode_seconds=1.0)], [0, 1])


class OneAtATime:
    """A controller that only takes one observation."""

    name = "one-at-a-time"

    def predict(self, obs, state=None, episode_start=None, deterministic=True):
        assert np.ndim(obs) == 1
        return -0.1 * np.asarray(obs[:3], np.float32), state


def test_single_observation_controller_runs_one_by_one(capsys):
    jobs = [Job("mine", "paper", s, 2.0) for s in range(2)]
    rows = run_batch(jobs, policy=OneAtATime())
    assert [j.seed for j, _, _ in rows] == [0, 1]
    assert "one observation at a time" in capsys.readouterr().err
    single = run_job(jobs[1], policy=OneAtATime())[0]
    assert all(_same(single[k], rows[1][1][k]) for k in single if k != "wall_s")


def test_sign_estimator_incremental_equals_window():
    """Under fixed-order inference the sign agents embed each transition once; the actions equal
    those of recomputing the whole window at every step, across episode starts."""
    pytest.importorskip("torch")
    from agents.policy.fixed_order import FixedOrderPolicy
    from agents.policy.loading import load_agent

    full, inc = FixedOrderPolicy(load_agent("ppo_rma")), FixedOrderPolicy(load_agent("ppo_rma"))
    full.agent.incremental = False
    assert inc.agent.incremental
    x0 = (np.random.default_rng(0).normal(size=(6, 15)) * 0.5).astype(np.float32)
    for k in range(40):  # past the window of 32
        start = np.zeros(6, bool)
        start[: 2 if k == 20 else 0] = True
        x = x0 * np.float32(1 + 0.05 * k)
        assert np.array_equal(full.predict(x, episode_start=start)[0], inc.predict(x, episode_start=start)[0])


def test_parallel_kernel_loads_tbb_when_installed():
    """The tbb wheel's library is loaded from the venv, so parallel=True runs on TBB, and a child
    forked after a parallel step can step too."""
    import subprocess
    import sys

    from riser_gym._jit import load_tbb

    if load_tbb() is None:
        pytest.skip("the tbb wheel is not installed")
    code = (
        "import os, numpy as np, numba; from riser_gym.vector import RiserVesselVectorEnv as V; "
        "e = V(64, episode_seconds=5.0, parallel=True); e.reset(seed=0); a = np.zeros((64, 3), np.float32); "
        "e.step(a); print(numba.threading_layer()); pid = os.fork()\n"
        "if pid == 0:\n    e.step(a); os._exit(0)\n"
        "print(os.waitpid(pid, 0)[1])"
    )
    env = {k: v for k, v in __import__("os").environ.items() if not k.startswith("NUMBA_THREADING")}
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, timeout=300)
    assert r.stdout.split() == ["tbb", "0"], r.stderr[-500:]
