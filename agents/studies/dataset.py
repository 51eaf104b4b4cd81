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

Long runs keep their work: each finished episode is saved at once (``.npz``, no pickle) in
``<out>/.riser-gym-partial/<id>/``, next to the settings it belongs to; Minari's temporary
files go to that folder too. Ctrl-C keeps the finished episodes and prints the resume line
(exit 130); ``resume=True`` (``--resume``) adds the saved episodes back and runs only the rest
(the same settings are required: the episodes are deterministic, so the dataset is the one an
uninterrupted run writes); temporary files an earlier run left (a SIGKILL) are removed first, and
the partial folder once the dataset is written.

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
#: the most episodes one dataset may ask for
MAX_EPISODES = 10**6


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


PARTIAL = ".riser-gym-partial"


class DatasetInterrupted(KeyboardInterrupt):
    """Ctrl-C during :func:`make_dataset`; the finished episodes are kept for ``--resume``."""

    def __init__(self, kept: int, total: int, where: Path, command: str):
        self.kept, self.total, self.where = kept, total, where
        super().__init__(f"interrupted: kept {kept} of {total} episodes in {where}; resume with: {command}")


def _save_episode(folder: Path, buf) -> None:
    """One finished episode (a Minari ``EpisodeBuffer``) as ``episode_<id>.npz``, atomically."""
    import io

    from riser_gym.files import atomic_write

    arrays = {
        "observations": np.asarray(buf.observations),
        "actions": np.asarray(buf.actions),
        "rewards": np.asarray(buf.rewards, dtype=np.float64),
        "terminations": np.asarray(buf.terminations, dtype=bool),
        "truncations": np.asarray(buf.truncations, dtype=bool),
        "seed": np.asarray(-1 if buf.seed is None else buf.seed),
    }
    arrays.update({f"info.{k}": np.asarray(v) for k, v in (buf.infos or {}).items()})
    out = io.BytesIO()
    np.savez(out, **arrays)
    atomic_write(folder / f"episode_{buf.id}.npz", out.getvalue())


def _load_episode(path: Path, episode_id: int):
    """The ``EpisodeBuffer`` :func:`_save_episode` wrote (``allow_pickle=False``)."""
    from minari.data_collector.episode_buffer import EpisodeBuffer

    with np.load(path, allow_pickle=False) as z:
        d = {k: z[k] for k in z.files}
    seed = int(d.pop("seed"))
    return EpisodeBuffer(
        id=episode_id,
        seed=None if seed < 0 else seed,
        observations=list(d.pop("observations")),
        actions=list(d.pop("actions")),
        rewards=[float(x) for x in d.pop("rewards")],
        terminations=[bool(x) for x in d.pop("terminations")],
        truncations=[bool(x) for x in d.pop("truncations")],
        infos={k.removeprefix("info."): list(v) for k, v in d.items()},
    )


def _partial(root: Path, dataset_id: str, settings: dict, resume: bool) -> tuple[Path, int]:
    """The partial folder of ``dataset_id`` under ``root`` and how many episodes it holds; a
    folder of other settings is refused on resume; Minari temporary folders left there by an
    earlier run are removed; without ``resume`` the folder starts empty."""
    import json
    import shutil

    from riser_gym.files import atomic_write

    folder = root / PARTIAL / re.sub(r"[^A-Za-z0-9_.-]+", "_", dataset_id)
    if resume and not (folder / "settings.json").is_file():
        raise ValueError(
            f"--resume: {folder} holds no interrupted dataset run; allowed: run it without --resume"
        )
    if resume:
        saved = json.loads((folder / "settings.json").read_text())
        if saved != settings:
            diff = ", ".join(
                f"{k}={settings[k]!r} (saved: {saved.get(k)!r})"
                for k in settings
                if saved.get(k) != settings[k]
            )
            raise ValueError(
                f"--resume: settings differ from the interrupted run's in {folder}: {diff}; allowed: its settings"
            )
    elif folder.exists():
        shutil.rmtree(folder)
    folder.mkdir(parents=True, exist_ok=True)
    for p in folder.glob("tmp*"):  # Minari's temporary storage of a killed run
        if p.is_dir() and not p.is_symlink():
            shutil.rmtree(p)
    atomic_write(folder / "settings.json", json.dumps(settings, indent=1) + "\n")
    n = 0
    while (folder / f"episode_{n}.npz").is_file():
        n += 1
    return folder, n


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
    resume: bool = False,
):
    """Record ``episodes`` roll-outs of ``controller`` on ``scenario`` as a Minari dataset;
    returns the :class:`minari.MinariDataset` (see the module docstring). Ctrl-C raises
    :class:`DatasetInterrupted`; ``resume`` continues the interrupted run of the same settings."""
    from agents.bench.benchmark import LABELS, SCENARIO_SUITE, check_controllers

    if scenario not in SCENARIO_SUITE:
        raise ValueError(f"scenario {scenario!r} is unknown; allowed: {sorted(SCENARIO_SUITE)}")
    from agents.policy.limits import check_count

    for name, v in (("episodes", episodes), ("ref_episodes", ref_episodes)):
        check_count(name, v, 1, MAX_EPISODES, "1e6: each episode is kept in memory and on disk")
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
    if dataset_id in minari.list_local_datasets() and not resume:
        if not force:
            raise ValueError(
                f"dataset {dataset_id!r} already exists in {_root()}; allowed: another --id, "
                "or --force to replace it"
            )
        minari.delete_dataset(dataset_id)

    lo, hi, best, ref = reference_scores(
        scenario, episode_seconds, range(seed, seed + ref_episodes), ref_controllers
    )
    settings = dict(
        controller=controller, scenario=scenario, episodes=int(episodes), episode_seconds=float(episode_seconds),
        seed=int(seed), noise=float(noise), ref_episodes=int(ref_episodes), ref_controllers=list(ref_controllers),
    )  # fmt: skip
    from minari.storage.datasets_root_dir import get_dataset_path

    root = Path(get_dataset_path())
    partial, done = _partial(root, dataset_id, settings, resume)
    env, policy = _env_and_policy(controller, scenario, episode_seconds)
    tmp_root = os.environ.get("MINARI_DATASETS_PATH")
    os.environ["MINARI_DATASETS_PATH"] = str(partial)  # Minari's temporary storage goes there
    try:
        collector = minari.DataCollector(env, step_data_callback=_step_callback(policy), record_infos=True)
    finally:
        if tmp_root is None:
            os.environ.pop("MINARI_DATASETS_PATH", None)
        else:
            os.environ["MINARI_DATASETS_PATH"] = tmp_root
    storage = collector._storage
    storage.update_episodes([_load_episode(partial / f"episode_{i}.npz", i) for i in range(done)])
    collector._episode_id = done  # Minari numbers the next episode from here
    write = storage.update_episodes

    def journaled(buffers):  # every episode Minari stores is also saved at once
        buffers = list(buffers)
        write(buffers)
        for b in buffers:
            _save_episode(partial, b)

    storage.update_episodes = journaled
    i = done
    try:
        from tqdm import tqdm

        for i in tqdm(
            range(done, episodes), initial=done, total=episodes, desc="dataset", disable=not progress
        ):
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
    except KeyboardInterrupt:
        from riser_gym.pool import sigint_ignored

        with sigint_ignored():
            collector.close()
            env.close()
            kept = sum((partial / f"episode_{k}.npz").is_file() for k in range(episodes))
        raise DatasetInterrupted(
            kept, episodes, partial, _resume_command(settings, dataset_id, root)
        ) from None
    except BaseException:
        collector.close()
        env.close()
        raise
    collector.close()
    env.close()
    import shutil

    shutil.rmtree(partial, ignore_errors=True)
    return ds


def _resume_command(s: dict, dataset_id: str, root: Path) -> str:
    import shlex

    args = [
        "riser-gym", "dataset", "--resume", "--controller", s["controller"], "--scenario", s["scenario"],
        "--episodes", str(s["episodes"]), "--seconds", f"{s['episode_seconds']:g}", "--seed", str(s["seed"]),
        "--noise", f"{s['noise']:g}", "--ref-episodes", str(s["ref_episodes"]), "--id", dataset_id, "--out", str(root),
    ]  # fmt: skip
    return " ".join(shlex.quote(a) for a in args)


def _root() -> str:
    from minari.storage.datasets_root_dir import get_dataset_path

    return str(get_dataset_path())
