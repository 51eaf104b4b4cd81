"""Offline datasets of controller roll-outs in the Minari format (``riser-gym dataset``).

    riser-gym dataset --controller ftc --scenario paper --episodes 100 --out datasets
    riser-gym dataset --controller ppo_sign --scenario paper --episodes 100 --noise 0.1

Each episode runs on the benchmark's env (:data:`agents.bench.benchmark.SCENARIO_SUITE`, the last
action in the observation, ``include_action=True``) with the controller built as the benchmark
builds it (a baseline sees the nominal plant). Episode ``i`` is reset with seed ``seed + i`` (the
seed draws the unknown control direction in ``paper``). The recorded action is the one the env
applied: the controller's action plus the optional Gaussian noise (``noise``: its standard
deviation in action units, drawn from a generator seeded per episode), clipped to [-1, 1] (the
env clips any action to that box, so the dynamics are the same).

The dataset holds the env spec (``dataset.recover_environment()`` rebuilds the env) and
``ref_min_score`` (the mean return of ZeroControl) / ``ref_max_score`` (the mean return of the
best of the shipped controllers :data:`REFERENCE_CONTROLLERS` on the same scenario, episode
length and seeds: the benchmark's runner, ``ref_episodes`` episodes each, seeds ``seed`` ..),
so :func:`minari.get_normalized_score` works. The step infos hold the env's info
(:mod:`riser_gym.info`: ``t``, ``omega``, ``fault_u_h``, ``fault_u_f``, ...) as arrays and, for
AdaptiveFTC, ``nussbaum_k``: its Nussbaum argument k (3,) after the step's adaptation (the value
its next command uses; at reset its start value k0): hidden variables a learner never observes.

Needs the [dataset] extra (``pip install -e ".[dataset]"``: minari with its ``create`` (jax) and ``hdf5`` (h5py) extras). Datasets go to
``out`` (it sets ``MINARI_DATASETS_PATH``), default ``~/.minari/datasets``.
"""

from __future__ import annotations

import os
import re
from pathlib import Path

import numpy as np

from riser_gym.errors import require_extra

#: candidates for ref_max_score (the best mean return among them is taken)
REFERENCE_CONTROLLERS = ("pd", "ftc", "ppo", "sac", "ppo_sign", "sac_sign")


def default_id(controller: str, scenario: str, noise: float = 0.0) -> str:
    """``riser/<scenario>/<controller>[-noise<sigma>]-v0`` (characters Minari does not allow as ``_``)."""

    def clean(s):
        return re.sub(r"[^A-Za-z0-9_]+", "_", s).strip("_") or "x"

    name = clean(Path(controller).name if "/" in controller else controller)
    if noise:
        name += f"-noise{clean(f'{noise:g}')}"
    return f"riser/{clean(scenario)}/{name}-v0"


def _env_and_policy(controller: str, scenario: str, episode_seconds: float):
    """The benchmark's env for ``scenario`` and the controller as a benchmark episode builds it
    (:func:`agents.bench.registry.policy_for`)."""
    import gymnasium as gym

    import riser_gym  # noqa: F401
    from agents.bench.jobs import SCENARIO_SUITE
    from agents.bench.registry import policy_for

    kw = dict(SCENARIO_SUITE[scenario], include_action=True, episode_seconds=episode_seconds)
    env = gym.make("RiserVessel-v0", **kw)
    return env, policy_for(controller, env, kw)


def _info_arrays(info: dict) -> dict:
    """The info as numpy arrays of fixed dtypes (Minari needs the same structure at every step)."""
    out = {}
    for k, v in info.items():
        a = np.asarray(v)
        out[k] = (
            a.astype(bool)
            if a.dtype == bool
            else a.astype(np.int64)
            if a.dtype.kind in "iu"
            else a.astype(np.float64)
        )
    return out


def _step_callback(policy):
    from minari import StepDataCallback

    from baselines.controllers import AdaptiveFTC

    ftc = isinstance(policy, AdaptiveFTC)

    def k_of(at_reset: bool):
        """(3,): k0 at reset (the episode's first command starts from it), else the k after the step."""
        k0 = np.broadcast_to(np.asarray(policy.gains.k0, dtype=np.float64), (3,)).copy()
        k = getattr(policy, "k", None)
        if at_reset or k is None or np.ndim(k) != 2 or np.shape(k)[0] < 1:
            return k0
        return np.asarray(k[0], dtype=np.float64).copy()

    class HiddenState(StepDataCallback):
        """The env's info as arrays, plus the FTC's Nussbaum argument k."""

        def __call__(self, env, **kwargs):
            data = super().__call__(env, **kwargs)
            info = _info_arrays(data["info"])
            if ftc:
                info["nussbaum_k"] = k_of(kwargs.get("action") is None)
            data["info"] = info
            return data

    return HiddenState


def reference_scores(scenario: str, episode_seconds: float, seeds, candidates=REFERENCE_CONTROLLERS):
    """``(ref_min_score, ref_max_score, best controller, {controller: mean return})``: mean
    returns from the benchmark's runner (:func:`agents.bench.jobs.run_batch`: a controller's seeds
    as one batch)."""
    from agents.bench.jobs import Job, run_batch

    def mean_return(c):
        rows = run_batch([Job(c, scenario, int(s), episode_seconds) for s in seeds])
        return float(np.mean([m["return"] for _, m, _ in rows]))

    lo = mean_return("zero")
    scores = {c: mean_return(c) for c in candidates}
    best = max(scores, key=scores.get)
    return lo, scores[best], best, {"zero": lo, **scores}


def make_dataset(
    controller: str = "ftc",
    scenario: str = "paper",
    episodes: int = 10,
    episode_seconds: float = 200.0,
    seed: int = 0,
    noise: float = 0.0,
    dataset_id: str | None = None,
    out: str | Path | None = None,
    ref_episodes: int = 3,
    ref_controllers=REFERENCE_CONTROLLERS,
    force: bool = False,
    progress: bool = True,
):
    """Record ``episodes`` roll-outs of ``controller`` on ``scenario`` as a Minari dataset;
    returns the :class:`minari.MinariDataset` (see the module docstring)."""
    from agents.bench.benchmark import LABELS, SCENARIO_SUITE, check_controllers

    if scenario not in SCENARIO_SUITE:
        raise ValueError(f"scenario {scenario!r} is unknown; allowed: {sorted(SCENARIO_SUITE)}")
    for name, v, lo in (("episodes", episodes, 1), ("ref_episodes", ref_episodes, 1)):
        if isinstance(v, bool) or int(v) != v or v < lo:
            raise ValueError(f"{name}={v!r}; allowed: an integer >= {lo}")
    if not (np.isfinite(episode_seconds) and episode_seconds > 0):
        raise ValueError(f"episode_seconds={episode_seconds!r}; allowed: a finite number > 0")
    if not (np.isfinite(noise) and noise >= 0):
        raise ValueError(f"noise={noise!r}; allowed: a finite number >= 0 (std of the action noise)")
    check_controllers([controller])
    if out is not None:
        out = Path(out).expanduser().resolve()
        out.mkdir(parents=True, exist_ok=True)
        os.environ["MINARI_DATASETS_PATH"] = str(out)
    minari = require_extra("minari", "dataset", "riser-gym dataset")
    dataset_id = dataset_id or default_id(controller, scenario, noise)
    if dataset_id in minari.list_local_datasets():
        if not force:
            raise ValueError(
                f"dataset {dataset_id!r} already exists in {_root()}; allowed: another --id, "
                "or --force to replace it"
            )
        minari.delete_dataset(dataset_id)

    lo, hi, best, ref = reference_scores(
        scenario, episode_seconds, range(seed, seed + ref_episodes), ref_controllers
    )
    env, policy = _env_and_policy(controller, scenario, episode_seconds)
    collector = minari.DataCollector(env, step_data_callback=_step_callback(policy), record_infos=True)
    try:
        from tqdm import tqdm

        for i in tqdm(range(episodes), desc="dataset", disable=not progress):
            ep_seed = seed + i
            if hasattr(policy, "reset"):
                policy.reset()
            obs, _ = collector.reset(seed=ep_seed)
            rng = np.random.default_rng([ep_seed, 7_919])
            state, start = None, np.ones(1, bool)
            while True:
                a, state = policy.predict(obs, state=state, episode_start=start, deterministic=True)
                start = np.zeros(1, bool)
                a = np.asarray(a, dtype=np.float32).reshape(3)
                if noise:
                    a = a + rng.normal(0.0, noise, 3).astype(np.float32)
                a = np.clip(a, -1.0, 1.0).astype(np.float32)
                obs, _, terminated, truncated, _ = collector.step(a)
                if terminated or truncated:
                    break
        label = LABELS.get(controller, controller)
        desc = (
            f"{episodes} episodes of {label} on the riser-gym scenario {scenario!r} ({episode_seconds:g} s, "
            f"reset seeds {seed}..{seed + episodes - 1}"
            + (f", Gaussian action noise std {noise:g}" if noise else "")
            + "). "
            f"ref_min_score: ZeroControl, ref_max_score: {LABELS.get(best, best)} (the best of "
            f"{', '.join(ref_controllers)}), mean returns over seeds {seed}..{seed + ref_episodes - 1}: "
            + ", ".join(f"{k} {v:.1f}" for k, v in ref.items())
            + ". Step infos: the env's info and, for AdaptiveFTC, nussbaum_k."
        )
        ds = collector.create_dataset(
            dataset_id=dataset_id,
            algorithm_name=label + (f" + noise {noise:g}" if noise else ""),
            ref_min_score=lo,
            ref_max_score=hi,
            description=desc,
            requirements=["riser-gym"],
        )
    finally:
        collector.close()
        env.close()
    return ds


def _root() -> str:
    from minari.storage.datasets_root_dir import get_dataset_path

    return str(get_dataset_path())
