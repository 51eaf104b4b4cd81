"""Train over seeds and hyperparameters with Ray Tune (``riser-gym sweep``).

    riser-gym sweep --algo ppo --seeds 0-9 --set lr=1e-4,3e-4 --timesteps 2e6 --out sweeps/ppo_lr
    riser-gym sweep --resume --out sweeps/ppo_lr      # after Ctrl-C or a crash

The grid is every seed times every combination of the ``--set`` values (``lr`` is
``learning_rate``; any hyperparameter of the algorithm's YAML or SB3 constructor, and
``n_envs``). Each trial is one :func:`agents.training.train.train` run into a normal run folder
``OUT/trials/<trial>/`` (loadable with ``--controllers OUT/trials/<trial>`` in the benchmark),
its hyperparameters in ``OUT/configs/<trial>.yml`` (the algorithm's YAML with the overrides).
The final policy is then evaluated with the benchmark's runner and metrics
(:func:`agents.bench.benchmark.run_job`) on ``eval_seeds`` episodes of ``eval_scenario``, reset seeds
20000, 20001, ...: disjoint from the benchmark's seeds (0..N-1), the training envs' and the
training evaluations' (training seed + 10000). Its result goes to ``OUT/trials/<trial>/sweep_result.json``.

At the end: ``OUT/results.csv`` (one row per trial), ``OUT/summary.md`` (the trials, and per
hyperparameter config the mean ± 95 % t-interval over the seeds) and ``OUT/best_config.json``
(the config with the best mean ``metric``: highest return, or lowest of any other metric).
Resuming re-runs the Tune experiment in ``OUT/tune`` (``Tuner.restore`` when its state is
there): a finished trial is read back from its ``sweep_result.json``, an interrupted run continues
from its latest saved state (``train(resume=True)``). One torch thread and one CPU per trial.
"""

from __future__ import annotations

import csv
import io
import itertools
import json
import math
import re
import time
from pathlib import Path

import numpy as np

from riser_gym.files import atomic_write, prepare_out_dir

EVAL_SEED0 = 20_000
ALIASES = {"lr": "learning_rate"}
OUTPUTS = (
    "trials",
    "configs",
    "tune",
    "results.csv",
    "summary.md",
    "best_config.json",
    "sweep.json",
    ".results.csv.*.tmp",
    ".summary.md.*.tmp",
    ".best_config.json.*.tmp",
    ".sweep.json.*.tmp",
)
COLUMNS = ("rms_f", "rms_g", "rms_h", "return", "terminated")


#: the most training seeds (trials) one sweep may have: a trial is a training run (hours), and
#: Ray Tune keeps its state in the driver; 10000 is far beyond any sweep of this benchmark
MAX_SEEDS = 10_000


def parse_seeds(text) -> list[int]:
    """``"0-9"``, ``"0,3,7"``, ``"0-2,5"`` or ``"4"`` as a list of distinct seeds (at most
    :data:`MAX_SEEDS`, counted before any list is built)."""
    seeds = []
    for part in str(text).split(","):
        part = part.strip()
        m = re.fullmatch(r"(\d+)-(\d+)", part)
        if m and int(m[1]) <= int(m[2]):
            if len(seeds) + int(m[2]) - int(m[1]) + 1 > MAX_SEEDS:
                raise ValueError(
                    f"--seeds {text!r} has more than {MAX_SEEDS} seeds; allowed: at most {MAX_SEEDS} "
                    "(each is a training run)"
                )
            seeds += range(int(m[1]), int(m[2]) + 1)
        elif re.fullmatch(r"\d+", part):
            seeds.append(int(part))
        else:
            raise ValueError(
                f"--seeds {text!r}: {part!r} is invalid; allowed: 0-9, 0,3,7 or a mix like 0-2,5"
            )
    if len(seeds) > MAX_SEEDS:
        raise ValueError(f"--seeds {text!r} has {len(seeds)} seeds; allowed: at most {MAX_SEEDS}")
    if len(set(seeds)) < len(seeds):
        raise ValueError(f"--seeds {text!r} repeats a seed")
    return seeds


def _value(text: str):
    import ast

    try:
        return ast.literal_eval(text)
    except (ValueError, SyntaxError):
        return text


def parse_grid(items) -> dict:
    """``["lr=1e-4,3e-4", "n_steps=256"]`` -> ``{"learning_rate": [1e-4, 3e-4], "n_steps": [256]}``."""
    grid = {}
    for it in items or []:
        if "=" not in it:
            raise ValueError(f"--set {it!r} is invalid; allowed: key=v1,v2,... e.g. lr=1e-4,3e-4")
        k, v = it.split("=", 1)
        k = ALIASES.get(k.strip(), k.strip())
        vals = [_value(x.strip()) for x in v.split(",") if x.strip()]
        if not vals:
            raise ValueError(f"--set {it!r} has no value")
        if k in grid:
            raise ValueError(f"--set names {k!r} twice")
        grid[k] = vals
    return grid


def _allowed_keys(algo: str) -> set[str]:
    import inspect

    from agents.policy.config import RUN_KEYS, algo_class
    from agents.training.config import load_hyperparams

    cls = algo_class(algo)
    params = set(inspect.signature(cls.__init__).parameters) - {
        "self",
        "policy",
        "env",
        "seed",
        "device",
        "verbose",
        "tensorboard_log",
        "_init_setup_model",
    }
    return params | set(load_hyperparams(algo)) | {"n_envs", *RUN_KEYS}


def trial_name(algo: str, params: dict, seed: int) -> str:
    """A folder name from the config: ``ppo_learning_rate=0.0001_seed=3`` (stable across resumes)."""
    parts = [algo] + [f"{k}={v}" for k, v in sorted(params.items())] + [f"seed={seed}"]
    return re.sub(r"[^A-Za-z0-9_.=+-]+", "-", "_".join(parts))


def _trial_config(out: Path, algo: str, params: dict, name: str) -> tuple[Path, int | None]:
    """Write the algorithm's YAML with the overrides to ``out/configs/<name>.yml``; (path, n_envs)."""
    import yaml

    from agents.training.config import load_hyperparams
    from riser_gym.registration import ENV_ID

    hp = load_hyperparams(algo)
    params = dict(params)
    n_envs = params.pop("n_envs", None)
    hp.update(params)
    path = out / "configs" / f"{name}.yml"
    atomic_write(path, yaml.safe_dump({ENV_ID: hp}, sort_keys=False))
    return path, (int(n_envs) if n_envs is not None else None)


def run_trial(
    out: Path,
    algo: str,
    params: dict,
    seed: int,
    timesteps,
    eval_seeds: int,
    eval_scenario: str,
    eval_seconds: float,
    eval_freq: int,
    checkpoint_freq: int,
) -> dict:
    """Train (or resume, or read back) one trial and evaluate it; its result dict."""
    from agents.bench.jobs import Job, run_batch
    from agents.policy import serialization as ser
    from agents.training import run_state
    from agents.training.train import train

    name = trial_name(algo, params, seed)
    run = out / "trials" / name
    done_file = run / "sweep_result.json"
    if done_file.is_file():
        return json.loads(done_file.read_text())
    t0 = time.time()
    config, n_envs = _trial_config(out, algo, params, name)
    state = run_state.latest_state(run) if run.is_dir() else None
    kw = dict(timesteps=timesteps, eval_freq=eval_freq, checkpoint_freq=checkpoint_freq, progress=False)
    if state is not None and state[0] < int(
        float(timesteps or ser.read_config(state[1])["target_timesteps"])
    ):
        train(out=run, resume=True, **kw)  # an interrupted run: from its latest state
    elif state is None:
        train(algo, out=run, seed=seed, config=str(config), n_envs=n_envs, force=True, **kw)
    jobs = [Job(str(run), eval_scenario, EVAL_SEED0 + i, eval_seconds) for i in range(eval_seeds)]
    rows = [m for _, m, _ in run_batch(jobs)]  # the evaluation episodes as one batch
    res = {
        "trial": name,
        "algo": algo,
        **params,
        "seed": seed,
        "run": str(run),
        "timesteps": int(ser.read_config(run)["timesteps"]),
        "eval_scenario": eval_scenario,
        "eval_seeds": [EVAL_SEED0 + i for i in range(eval_seeds)],
        "eval_seconds": eval_seconds,
    }
    for k in _metric_names():
        vals = [float(r[k]) for r in rows]
        res[k] = float(np.mean(vals)) if vals else float("nan")
    res["wall_s"] = round(time.time() - t0, 1)
    atomic_write(done_file, json.dumps(res, indent=1) + "\n")
    return res


def _metric_names():
    from agents.bench.tables import METRICS

    return [m for m in METRICS]


def _trainable(base: dict):
    """The Tune function trainable of a sweep (``base``: the settings shared by all trials)."""

    def trainable(config):
        import torch
        from ray import tune

        torch.set_num_threads(1)
        params = {k: v for k, v in config.items() if k != "seed"}
        res = run_trial(
            Path(base["out"]),
            base["algo"],
            params,
            int(config["seed"]),
            base["timesteps"],
            base["eval_seeds"],
            base["eval_scenario"],
            base["eval_seconds"],
            base["eval_freq"],
            base["checkpoint_freq"],
        )
        tune.report({k: v for k, v in res.items() if isinstance(v, (int, float)) and not isinstance(v, bool)})

    return trainable


def _t(x):
    from agents.bench.tables import t_interval

    return t_interval(x)


def _tables(results: list[dict], keys: list[str], metric: str, higher: bool):
    """(results.csv text, summary.md text, best config dict)."""
    cols = ["trial", *keys, "seed", "timesteps", *_metric_names(), "wall_s", "run"]
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=cols, extrasaction="ignore")
    w.writeheader()
    for r in sorted(results, key=lambda r: r["trial"]):
        w.writerow(r)
    groups: dict = {}
    for r in results:
        groups.setdefault(tuple(json.dumps(r.get(k)) for k in keys), []).append(r)
    agg = []
    for g, rs in groups.items():
        row = {
            "config": {k: json.loads(v) for k, v in zip(keys, g)},
            "n_seeds": len(rs),
            "seeds": sorted(r["seed"] for r in rs),
        }
        for m in dict.fromkeys([metric, *COLUMNS]):
            row[m] = _t([r[m] for r in rs])
        agg.append(row)

    def score(a):
        m = a[metric][0]
        return (
            (-math.inf if not np.isfinite(m) else m) if higher else (-math.inf if not np.isfinite(m) else -m)
        )

    agg.sort(key=score, reverse=True)

    def fmt(mh):
        m, h = mh
        return "n/a" if not np.isfinite(m) else (f"{m:.4g}" if not np.isfinite(h) else f"{m:.4g} ± {h:.2g}")

    mcols = list(dict.fromkeys([metric, *COLUMNS]))
    md = ["| config | seeds | " + " | ".join(mcols) + " |", "|---" * (len(mcols) + 2) + "|"]
    for a in agg:
        cfg = ", ".join(f"{k}={v}" for k, v in a["config"].items()) or "(YAML defaults)"
        md.append(f"| {cfg} | {a['n_seeds']} | " + " | ".join(fmt(a[m]) for m in mcols) + " |")
    md += ["", "| trial | " + " | ".join(mcols) + " |", "|---" * (len(mcols) + 1) + "|"]
    for r in sorted(results, key=lambda r: r["trial"]):
        md.append(f"| {r['trial']} | " + " | ".join(f"{r[m]:.4g}" for m in mcols) + " |")
    best = agg[0] if agg else None
    return buf.getvalue(), "\n".join(md) + "\n", best


def sweep(
    out="sweeps/ppo",
    algo: str = "ppo",
    seeds=(0,),
    grid: dict | None = None,
    timesteps=None,
    eval_seeds: int = 3,
    eval_scenario: str = "paper",
    eval_seconds: float = 200.0,
    metric: str = "return",
    workers: int | None = None,
    address: str | None = None,
    resume: bool = False,
    force: bool = False,
    eval_freq: int = 0,
    checkpoint_freq: int | None = None,
    verbose: int = 0,
) -> dict:
    """Run the sweep (see the module docstring); returns the best config's row."""
    import os

    from agents.bench.benchmark import METRICS, SCENARIO_SUITE
    from agents.bench.ray_backend import ray_session, require_ray

    require_ray()
    out = Path(out).resolve()
    if resume and force:
        raise ValueError("resume=True and force=True; allowed: at most one of them")
    if resume:
        path = out / "sweep.json"
        if not path.is_file():
            raise ValueError(
                f"--resume: {path} does not exist; allowed: the --out folder of an earlier sweep"
            )
        s = json.loads(path.read_text())
    else:
        from agents.policy.config import ALGOS

        if algo not in ALGOS:
            raise ValueError(f"algo={algo!r} is unknown; allowed: {sorted(ALGOS)}")
        grid = {ALIASES.get(k, k): list(v) for k, v in (grid or {}).items()}
        bad = sorted(set(grid) - _allowed_keys(algo) - {"seed"})
        if bad:
            raise ValueError(
                f"--set {bad}: not hyperparameters of {algo}; allowed: {sorted(_allowed_keys(algo))}"
            )
        if "seed" in grid:
            raise ValueError("--set seed=...: give the seeds with --seeds")
        if eval_scenario not in SCENARIO_SUITE:
            raise ValueError(f"eval_scenario {eval_scenario!r} is unknown; allowed: {sorted(SCENARIO_SUITE)}")
        if metric not in METRICS:
            raise ValueError(f"metric {metric!r} is unknown; allowed: {list(METRICS)}")
        if int(eval_seeds) < 1:
            raise ValueError(f"eval_seeds={eval_seeds}; allowed: an integer >= 1")
        seeds = [int(x) for x in seeds]
        if not seeds:
            raise ValueError("seeds is empty")
        s = {
            "algo": algo,
            "seeds": seeds,
            "grid": grid,
            "timesteps": None if timesteps is None else int(float(timesteps)),
            "eval_seeds": int(eval_seeds),
            "eval_scenario": eval_scenario,
            "eval_seconds": float(eval_seconds),
            "metric": metric,
            "eval_freq": int(eval_freq),
            "checkpoint_freq": int(checkpoint_freq) if checkpoint_freq is not None else 50_000,
        }
    prepare_out_dir(out, resume=resume, force=force, outputs=OUTPUTS)
    if not resume:
        atomic_write(out / "sweep.json", json.dumps(s, indent=1) + "\n")
    (out / "trials").mkdir(exist_ok=True)
    (out / "configs").mkdir(exist_ok=True)
    keys = sorted(s["grid"])
    combos = [dict(zip(keys, vals)) for vals in itertools.product(*(s["grid"][k] for k in keys))]
    n_trials = len(combos) * len(s["seeds"])
    workers = workers or min(2, os.cpu_count() or 1)
    print(
        f"sweep: writing {out}/ ({n_trials} trials: {len(s['seeds'])} seeds x {len(combos)} configs, "
        f"{min(workers, n_trials)} at once, on {'the Ray cluster at ' + address if address else 'local Ray'})",
        flush=True,
    )
    base = {
        "out": str(out),
        **{
            k: s[k]
            for k in (
                "algo",
                "timesteps",
                "eval_seeds",
                "eval_scenario",
                "eval_seconds",
                "eval_freq",
                "checkpoint_freq",
            )
        },
    }
    with ray_session(workers, address):
        from ray import tune

        trainable = tune.with_resources(_trainable(base), {"cpu": 1})
        space = {
            "seed": tune.grid_search(s["seeds"]),
            **{k: tune.grid_search(v) for k, v in s["grid"].items()},
        }
        exp = out / "tune"
        if resume and tune.Tuner.can_restore(str(exp)):
            tuner = tune.Tuner.restore(
                str(exp), trainable, resume_unfinished=True, resume_errored=True, param_space=space
            )
        else:
            tuner = tune.Tuner(
                trainable,
                param_space=space,
                tune_config=tune.TuneConfig(
                    max_concurrent_trials=workers, trial_dirname_creator=lambda t: f"trial_{t.trial_id}"
                ),
                run_config=tune.RunConfig(
                    name="tune",
                    storage_path=str(out),
                    verbose=verbose,
                    failure_config=tune.FailureConfig(max_failures=0),
                ),
            )
        grid_res = tuner.fit()
    results, missing = [], []
    for params in combos:
        for seed in s["seeds"]:
            f = out / "trials" / trial_name(s["algo"], params, seed) / "sweep_result.json"
            (results.append(json.loads(f.read_text())) if f.is_file() else missing.append(f.parent.name))
    errors = [
        re.sub(r"\x1b\[[0-9;]*m", "", str(r.error).strip().splitlines()[-1])
        for r in grid_res
        if r.error is not None
    ]
    higher = s["metric"] == "return"
    table, md, best = _tables(results, keys, s["metric"], higher)
    atomic_write(out / "results.csv", table)
    head = (
        f"# Sweep: {s['algo']}, {len(results)} of {n_trials} trials\n\n"
        f"Evaluation: {s['eval_seeds']} episodes of {s['eval_scenario']} ({s['eval_seconds']:g} s), reset seeds "
        f"{EVAL_SEED0}..{EVAL_SEED0 + s['eval_seeds'] - 1}; best by {'highest' if higher else 'lowest'} mean "
        f"{s['metric']} (mean ± 95 % t-interval over the seeds).\n\n"
    )
    atomic_write(out / "summary.md", head + md)
    if best is not None:
        atomic_write(
            out / "best_config.json",
            json.dumps({**best, "metric": s["metric"]}, indent=1, default=float) + "\n",
        )
    if missing:
        msg = f"{len(missing)} of {n_trials} trials did not finish" + (f" ({errors[0]})" if errors else "")
        if errors:
            raise ValueError(msg + f"; rerun with: riser-gym sweep --resume --out {out}")
        raise KeyboardInterrupt(msg)
    print(head + md, flush=True)
    print(
        f"best config: {best['config'] if best else None}; wrote {out}/results.csv, summary.md, best_config.json"
    )
    return best
