"""Several training seeds per recipe: learning curves, time to the reference, selection, suite scores.

A *group* is one recipe trained with several seeds: run folders of ``riser-gym train`` or of
:mod:`agents.training.distill` (trained with ``eval_reseed``: every periodic evaluation runs the same
``eval_episodes`` episodes of the training scenario, eval env seed = training seed + 10000;
runs saved before that have curves but no reference), or sign agents (a base run lifted by a
sign estimator: one evaluation at the end, no curve).

* **Reference** (:func:`ftc_reference`): AdaptiveFTC's mean return on exactly those episodes.
* **Time to the reference** (:func:`time_to_reference`): the training time (wall time without
  the periodic evaluations; for a student, its teacher's plus its own) of the first evaluation
  whose mean return is >= the reference; if none is, the best evaluation and its time.
* **Selection rule** (fixed before any result was seen): the selected seed of a group is the
  one whose *final* policy has the highest mean return on ``paper`` with reset seeds
  20000..20000+n-1 (the sweep's evaluation seeds, :data:`agents.studies.sweep.EVAL_SEED0`: disjoint from
  the benchmark's 0..9 and 1e8.., the training envs' and the evaluations' 10000..).
* **Suite scores** (:func:`suite_rows`): benchmark episodes (:func:`agents.bench.jobs.run_job`) of
  every run of every group on the scenarios and seeds given (on ``--workers`` processes);
  :func:`seed_aggregates` gives rliable's IQM and optimality gap of the normalised score
  (:mod:`agents.bench.statistics`) over runs = (training seed, evaluation seed) pairs, so the
  intervals hold both spreads.

Every finished selection and suite episode is appended at once to ``--out/episodes.csv``; Ctrl-C
exits with code 130, and the same command with ``--resume`` runs only the episodes not there
(its options are checked against ``--out/run.json``). A folder that holds files is refused
unless ``--resume``, ``--update`` or ``--force`` (which deletes the report's files first).

    riser-gym multiseed --group ppo=runs/ppo/seed_0,runs/ppo/seed_1,runs/ppo/seed_2 \\
        --group ppo_lstm=... --out docs/learned --suite-seeds 3
"""

from __future__ import annotations

import csv
import hashlib
import io
import json
import sys
from pathlib import Path

import numpy as np

from agents.policy import serialization as ser
from riser_gym.files import append_line, atomic_write, prepare_out_dir, save_figure, subplots
from riser_gym.pool import sigint_ignored

SELECT_SEED0 = 20_000  # agents.studies.sweep.EVAL_SEED0
SELECT_EPISODES = 5
EPISODE_SECONDS = 200.0  # of every selection and suite episode


def evaluation_episodes(run: str | Path) -> tuple[dict, int, int]:
    """``(env_kwargs, eval env seed, episodes)`` of the fixed evaluation episodes of ``run``.

    A sign agent (a ``base`` in its config) has no evaluations of its own: its episodes are the
    base run's number of evaluation episodes (2 if not recorded) of an env with the base's env
    kwargs but the direction drawn (omega dropped), seeded with the base's training seed + 10000."""
    cfg = ser.read_config(run)
    if "base" in cfg:
        from agents.policy.sign_lift import SignAdaptiveAgent

        base = SignAdaptiveAgent(run).base
        ekw = dict(base.env_kwargs)
        ekw.pop("omega", None)
        return ekw, int(base.config["seed"]) + 10_000, int(base.config.get("eval_episodes", 2))
    if not cfg.get("eval_reseed"):
        raise ValueError(f"run={str(run)!r} did not evaluate the same episodes each time (no eval_reseed)")
    return dict(cfg["env_kwargs"]), int(cfg["seed"]) + 10_000, int(cfg["eval_episodes"])


def episodes_return(controller, env_kwargs: dict, seed: int, episodes: int) -> float:
    """Mean return of ``controller`` (a baseline's name, or an object with ``predict``/``reset``)
    over ``episodes`` consecutive episodes of one env with kwargs ``env_kwargs`` seeded ``seed``
    (the periodic evaluations' episodes of ``riser-gym train``)."""
    import gymnasium as gym

    import riser_gym  # noqa: F401
    from agents.policy.vec_env import RiserSB3VecEnv
    from baselines.controllers import make_controller

    if isinstance(controller, str):
        ctrl = make_controller(controller, gym.make("RiserVessel-v0", **env_kwargs))
    else:
        ctrl = controller
        ctrl.reset()
    venv = RiserSB3VecEnv(1, **env_kwargs)
    venv.seed(seed)
    obs, start, ret, rets = venv.reset(), np.ones(1, bool), 0.0, []
    while len(rets) < episodes:
        act, _ = ctrl.predict(obs, episode_start=start)
        obs, r, done, _ = venv.step(np.asarray(act, np.float32).reshape(1, 3))
        ret += float(r[0])
        start = done
        if done[0]:
            rets.append(ret)
            ret = 0.0
    venv.close()
    return float(np.mean(rets))


def training_seed(folder: str | Path) -> int:
    """The training seed of an agent folder; a sign agent's is its base run's."""
    cfg = ser.read_config(folder)
    if "training_seed" in cfg:
        return int(cfg["training_seed"])
    if "base" in cfg:
        from agents.policy.sign_lift import SignAdaptiveAgent

        return int(SignAdaptiveAgent(folder).base.config["seed"])
    return int(cfg["seed"])


def ftc_reference(run: str | Path, controller="ftc") -> float:
    """Mean return of ``controller`` (a baseline's name or an object with ``predict``) on the
    evaluation episodes of ``run`` (see the module doc)."""
    return episodes_return(controller, *evaluation_episodes(run))


def sign_agent_row(run: str | Path) -> dict:
    """A sign agent's final score on its evaluation episodes against AdaptiveFTC's, and its
    training time (the base run's plus the estimator's): it has no periodic evaluations."""
    from agents.policy.sign_lift import SignAdaptiveAgent

    agent = SignAdaptiveAgent(run)
    episodes = evaluation_episodes(run)
    ref = episodes_return("ftc", *episodes)
    final = episodes_return(agent, *episodes)
    base = agent.base.config
    est = float(agent.config["wall_time_s"])
    # a base run saved before the training-time column has only its wall time (evaluations in)
    train_t = float(base["train_time_s"]) + est if base.get("train_time_s") is not None else None
    wall_t = float(base["wall_time_s"]) + est
    t = train_t if train_t is not None else wall_t
    return {
        "reference": ref,
        "reached": final >= ref,
        "time_s": t if final >= ref else None,
        "steps": int(base["timesteps"]) if final >= ref else None,
        "best": final,
        "best_time_s": t,
        "final": final,
        "train_time_s": train_t,
        "wall_time_s": wall_t,
        "timesteps": int(base["timesteps"]),
    }


def curve(run: str | Path) -> dict:
    """``{"steps", "train_time_s", "score"}`` of a run's periodic evaluations (mean return); a
    student's steps and time include its teacher's, those of a run started from another's weights
    (``init_from``) that run's; ``train_time_s`` is NaN for a run saved before that column existed."""
    cfg = ser.read_config(run)
    offset = float(cfg.get("teacher_timesteps", 0))
    t_offset = 0.0  # a student's evaluation times already hold its teacher's
    if cfg.get("init_from"):
        offset, t_offset = float(cfg["init_from"]["timesteps"]), float(cfg["init_from"]["train_time_s"])
    with np.load(Path(run) / "evaluations.npz", allow_pickle=False) as d:
        steps = d["timesteps"].astype(float) + offset
        return {
            "steps": steps,
            # runs trained before the training-time column: NaN (plotted against steps only)
            "train_time_s": d["train_time_s"].astype(float) + t_offset
            if "train_time_s" in d
            else np.full(len(steps), np.nan),
            "score": d["results"].mean(axis=1),
        }


def time_to_reference(run: str | Path, reference: float | None) -> dict:
    """First evaluation at or above ``reference`` (its time and steps), else None; and the best.
    ``reference`` None (evaluations not on fixed episodes): ``reached`` is None."""
    c = curve(run)
    hit = np.flatnonzero(c["score"] >= reference) if reference is not None else np.zeros(0, int)
    b = int(np.argmax(c["score"]))
    return {
        "reached": bool(len(hit)) if reference is not None else None,
        "time_s": float(c["train_time_s"][hit[0]]) if len(hit) else None,
        "steps": int(c["steps"][hit[0]]) if len(hit) else None,
        "best": float(c["score"][b]),
        "best_time_s": float(c["train_time_s"][b]) if np.isfinite(c["train_time_s"][b]) else None,
        "final": float(c["score"][-1]),
    }


FLAT_TOLERANCE = 0.10  # the flattening rule's band, a fraction of the final level
FLAT_SHARE = 0.25  # ... that must hold over at least this last share of the run's steps


def flattened(runs) -> dict:
    """Where the seed-mean learning curve of ``runs`` flattens (rule fixed before the runs).

    The grid is the first run's evaluation steps inside the span every run covers; the curve is
    the mean over runs of each run's evaluation return interpolated onto it. Its *final level* is
    the mean of its last 3 points. The curve is flat from the first point k from which every
    point is within ``FLAT_TOLERANCE`` x |final level| of the final level (a NaN point is not);
    it counts as flattened within the runs only if the grid has at least 4 points and the flat
    stretch covers at least the last ``FLAT_SHARE`` of the grid's span. Returns ``steps`` (and
    ``train_time_s``, the mean over runs at that step, where every run has a time column) from
    which it is flat, else None for both; ``final_level``; ``steps_covered``: the grid's end.
    """
    cs = [curve(r) for r in runs if has_curve(r)]
    start, end = max(c["steps"][0] for c in cs), min(c["steps"][-1] for c in cs)
    x = cs[0]["steps"][(cs[0]["steps"] >= start) & (cs[0]["steps"] <= end)]
    out = {"steps": None, "train_time_s": None, "final_level": None, "steps_covered": float(end)}
    if len(x) < 4:
        return out
    y = np.mean([np.interp(x, c["steps"], c["score"]) for c in cs], axis=0)
    level = float(np.mean(y[-3:]))
    out["final_level"] = level if np.isfinite(level) else None
    if not np.isfinite(level):
        return out
    off = ~(np.abs(y - level) <= FLAT_TOLERANCE * abs(level))
    k = int(np.flatnonzero(off)[-1]) + 1 if off.any() else 0
    if k >= len(x) or x[k] > x[-1] - FLAT_SHARE * (x[-1] - x[0]):
        return out
    t = np.mean([np.interp(x[k], c["steps"], c["train_time_s"]) for c in cs])
    out.update(steps=float(x[k]), train_time_s=float(t) if np.isfinite(t) else None)
    return out


SUITE_KEYS = ("controller", "scenario", "seed", "rms_f", "rms_g", "rms_h", "return", "terminated")
JOURNAL = "episodes.csv"  # every finished selection and suite episode, appended as it ends
JOURNAL_KEYS = (*SUITE_KEYS, "episode_seconds")


def episode_rows(jobs, workers: int = 1, progress=None, journal: str | Path | None = None) -> list[dict]:
    """The :data:`SUITE_KEYS` of :func:`agents.bench.jobs.run_job`'s metrics of each job, in the jobs'
    order, on ``workers`` processes (the benchmark's runner); ``progress(row)`` as each one ends.
    With ``journal`` (a CSV file), the jobs found there are read back instead of run, and each
    finished one is appended to it at once, so an interrupted call loses no finished episode."""
    from agents.bench.benchmark import run_jobs
    from agents.bench.records import csv_line, episode_key, parse_line

    header, lines = _check_journal(journal) if journal else (None, {})
    rows = {k: parse_line(list(JOURNAL_KEYS), ln) for k, ln in lines.items()}
    for j in jobs:
        if episode_key(j) in rows and rows[episode_key(j)]["episode_seconds"] != j.episode_seconds:
            raise ValueError(
                f"{journal} holds {episode_key(j)} of {rows[episode_key(j)]['episode_seconds']} s, not "
                f"{j.episode_seconds} s; allowed: a journal of episodes of that length"
            )
    if journal:  # drop a partial last line before appending to the file
        atomic_write(journal, (header or csv_line(JOURNAL_KEYS)) + "".join(lines.values()))
    todo = list({episode_key(j): j for j in jobs if episode_key(j) not in rows}.values())
    runs = run_jobs(todo, workers)
    try:
        for job, m, _ in runs:
            line = csv_line([*(m[k] for k in SUITE_KEYS), float(job.episode_seconds)])
            rows[episode_key(job)] = parse_line(list(JOURNAL_KEYS), line)  # the types of a row read back
            if journal:
                append_line(journal, line)
            if progress:
                progress(_suite_row(rows[episode_key(job)]))
    finally:
        with sigint_ignored():
            runs.close()
    return [_suite_row(rows[episode_key(j)]) for j in jobs]


def _suite_row(row: dict) -> dict:
    return {k: row[k] for k in SUITE_KEYS}


def _check_journal(path: str | Path) -> tuple[str | None, dict]:
    """:func:`agents.bench.benchmark.read_episodes` of a journal; other columns are a ValueError."""
    from agents.bench.records import read_episodes

    header, lines = read_episodes(Path(path))
    if header is not None and next(csv.reader([header])) != list(JOURNAL_KEYS):
        raise ValueError(f"{path} has the columns {header.strip()}; allowed: {','.join(JOURNAL_KEYS)}")
    return header, lines


def selection_scores(
    runs, episodes: int = SELECT_EPISODES, seconds: float = EPISODE_SECONDS, workers: int = 1, journal=None
) -> list[float]:
    """Mean return of each run's final policy on ``paper``, reset seeds 20000.. (the rule)."""
    from agents.bench.jobs import Job

    jobs = [Job(str(r), "paper", SELECT_SEED0 + i, seconds) for r in runs for i in range(episodes)]
    ret = np.array([m["return"] for m in episode_rows(jobs, workers, journal=journal)], float)
    return [float(np.mean(x)) for x in ret.reshape(len(runs), episodes)]


def suite_rows(
    controllers,
    scenarios,
    n_seeds: int,
    seconds: float = EPISODE_SECONDS,
    progress=None,
    workers: int = 1,
    journal=None,
) -> list[dict]:
    """Benchmark episodes (:func:`agents.bench.jobs.run_job`) of every controller, on ``workers``
    processes; rows in the order scenario, controller, seed; ``journal`` as in :func:`episode_rows`."""
    from agents.bench.jobs import Job
    from riser_gym.scenarios import suite_seeds

    jobs = [
        Job(str(c), sc, seed, seconds)
        for sc in scenarios
        for c in controllers
        for seed in suite_seeds(sc, n_seeds)
    ]
    return episode_rows(jobs, workers, progress, journal)


def scored_scenarios(rows: list[dict]) -> list[str]:
    """The scenarios of ``rows`` (in order) whose ZeroControl episodes give the score a reference."""
    from agents.bench import statistics as st

    return st.scored_scenarios(rows, list(dict.fromkeys(r["scenario"] for r in rows)))[0]


def read_suite_csv(path: str | Path) -> list[dict]:
    """suite.csv's rows with numbers and booleans parsed."""
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    for r in rows:
        for k in ("rms_f", "rms_g", "rms_h", "return"):
            r[k] = float(r[k])
        r["seed"] = int(r["seed"])
        r["terminated"] = r["terminated"] in ("True", "true", "1")
    return rows


def seed_aggregates(rows: list[dict], groups: dict, singles=()) -> dict:
    """rliable IQM / optimality gap per group over (training seed, eval seed) runs x scenarios,
    and per single controller over eval seeds; needs the ``zero`` episodes in ``rows``."""
    from agents.bench import statistics as st

    scenarios = scored_scenarios(rows)
    mats = {}
    for name, runs in {**groups, **{c: [c] for c in singles}}.items():
        per_run = st.score_matrices(rows, scenarios, [str(r) for r in runs])
        if len(per_run) < len(runs):
            raise ValueError(f"{name}: a run lacks an episode of some scenario or seed")
        mats[name] = np.vstack([per_run[str(r)] for r in runs])
    return st.aggregates(mats)


def plot_curves(groups: dict, references: dict, path: str | Path) -> Path:
    """One row per recipe: evaluation cost (-return, log scale, better is up) against env steps
    (left) and training time (right); each seed (thin), the mean over seeds (thick) and their
    range (band) on the span all seeds cover; AdaptiveFTC's mean cost on those seeds' evaluation
    episodes (dashed). Runs without periodic evaluations are left out, and runs without a
    training-time column from the time axis."""
    rows = {n: [r for r in runs if has_curve(r)] for n, runs in groups.items()}
    rows = {n: runs for n, runs in rows.items() if runs}
    if not rows:
        raise ValueError("no run of any group has periodic evaluations to plot")
    fig, axes = subplots(len(rows), 2, figsize=(11, 2.3 * len(rows) + 0.6), squeeze=False)
    for (name, runs), ax_row in zip(rows.items(), axes):
        every = [curve(r) for r in runs]
        refs = [references[r] for r in runs if references.get(r) is not None]
        for ax, key in zip(ax_row, ("steps", "train_time_s")):
            cs = [c for c in every if np.all(np.isfinite(c[key]))]
            for c in cs:
                ax.plot(c[key], -c["score"], "-", lw=0.7, alpha=0.6, color="#0072B2")
            lo, hi = (max(c[key][0] for c in cs), min(c[key][-1] for c in cs)) if cs else (0, 0)
            if hi > lo:
                grid = np.linspace(lo, hi, 80)
                ys = -np.array([np.interp(grid, c[key], c["score"]) for c in cs])
                ax.plot(
                    grid,
                    ys.mean(0),
                    "-",
                    lw=2,
                    color="#0072B2",
                    label=f"mean of {len(cs)} seed{'s' if len(cs) > 1 else ''}",
                )
                ax.fill_between(grid, ys.min(0), ys.max(0), color="#0072B2", alpha=0.15, lw=0)
            if refs:
                ax.axhline(-np.mean(refs), ls="--", color="k", lw=1, label="AdaptiveFTC, same episodes")
            if not cs:
                ax.text(0.5, 0.5, "no training-time column", ha="center", va="center", transform=ax.transAxes)
            ax.set_yscale("log")
            ax.invert_yaxis()
            ax.grid(color="0.9", lw=0.6)
        ax_row[0].set_ylabel(f"{name}\n-return", fontsize=8)
        ax_row[1].legend(fontsize=7, loc="lower right")
    axes[-1][0].set_xlabel("environment steps")
    axes[-1][1].set_xlabel("training time [s] (evaluations not counted)")
    fig.suptitle(
        "Learning curves over training seeds: evaluation cost (log, better is up; band: range of the seeds)",
        fontsize=10,
    )
    fig.tight_layout()
    save_figure(fig, Path(path), dpi=90)
    return Path(path)


def _budget(cfg: dict) -> str:
    """A run's budget: wall seconds, else env steps (a student's: its teacher's + its own seconds)."""
    if cfg.get("recipe") == "teacher_student":
        try:
            teacher = _budget(ser.read_config(cfg["teacher"]))
        except FileNotFoundError:  # the teacher run is not here (a shipped student): its training time
            teacher = f"{cfg['teacher_train_time_s']:g} s"
        return f"{teacher} + {cfg['student']['budget_s']:g} s"
    if cfg.get("wall_budget_s"):
        own = f"{cfg['wall_budget_s']:g} s"
    else:
        own = f"{float(cfg.get('target_timesteps', cfg['timesteps'])):.3g} steps"
    if cfg.get("init_from"):  # started from another run's weights: that run's steps first
        return f"{cfg['init_from']['timesteps']:.3g} steps + {own}"
    return own


def has_curve(run: str | Path) -> bool:
    """Whether ``run`` has periodic evaluations (a sign agent has none)."""
    return (Path(run) / "evaluations.npz").is_file()


def _parse_group(text: str) -> tuple[str, list[str]]:
    if "=" not in text:
        raise ValueError(f"--group {text!r} is invalid; allowed: NAME=RUN,RUN,... (e.g. ppo=runs/a,runs/b)")
    name, runs = text.split("=", 1)
    runs = [r for r in runs.split(",") if r]
    missing = [r for r in runs if not (Path(r) / ser.CONFIG_FILE).is_file()]
    if not runs or missing:
        raise ValueError(
            f"--group {text!r}: {missing or 'no runs'} hold no {ser.CONFIG_FILE}; allowed: run folders"
        )
    return name, runs


def run_row(run: str) -> dict:
    """A run's line of seeds.json without its selection return."""
    cfg = ser.read_config(run)
    if "base" in cfg:  # a sign agent: one evaluation at the end
        return {
            "run": run,
            "seed": training_seed(run),
            "wall_budget_s": "base + estimator",
            **sign_agent_row(run),
        }
    ref = ftc_reference(run) if cfg.get("eval_reseed") else None  # else: episodes changed between evaluations
    init = cfg.get("init_from") or {"timesteps": 0, "train_time_s": 0.0}  # its weights' run counts too
    own_t = cfg.get("train_time_s")
    return {
        "run": run,
        "seed": cfg["seed"],
        "timesteps": cfg["timesteps"] + init["timesteps"],
        "train_time_s": own_t + init["train_time_s"] if own_t is not None else None,
        "wall_time_s": cfg.get("wall_time_s"),
        "wall_budget_s": _budget(cfg),
        "reference": ref,
        **time_to_reference(run, ref),
    }


def kept_groups(path: Path, groups: dict) -> dict:
    """The groups of the report at ``path`` in its order, those named in ``groups`` emptied (to
    be filled again in place); a group new to the report comes after them."""
    if not path.is_file():
        raise ValueError(f"--update: {path} does not exist; allowed: a folder with seeds.json")
    old = json.loads(path.read_text())
    return {n: ({"runs": []} if n in groups else g) for n, g in old.items()}


def add_options(ap) -> None:
    """The options of ``riser-gym multiseed``."""
    ap.add_argument(
        "--group",
        action="append",
        required=True,
        metavar="NAME=RUN,RUN,...",
        help="a group of run folders of one recipe (one per training seed); repeat for more groups",
    )
    ap.add_argument("--out", required=True, help="folder for seeds.json, curves.png, suite.csv, suite.md")
    ap.add_argument(
        "--suite-seeds", type=int, default=0, help="benchmark seeds per scenario (0: no suite run)"
    )
    ap.add_argument("--compare", default="zero,ftc,ppo_sign", help="controllers run beside them in the suite")
    ap.add_argument(
        "--workers", type=int, default=1, help="processes for the selection and suite episodes (default 1)"
    )
    ap.add_argument("--scenarios", default=None, help="comma-separated (default: the benchmark suite)")
    ap.add_argument(
        "--update",
        action="store_true",
        help="keep the groups of --out/seeds.json that no --group names (seeds.md and curves.png "
        "are written from them all; suite.csv and suite.md hold the groups named here)",
    )
    ap.add_argument(
        "--resume",
        action="store_true",
        help=f"finish the interrupted run in --out with the same options: the episodes in --out/{JOURNAL} "
        "are kept, only the others are run",
    )
    ap.add_argument(
        "--force", action="store_true", help="replace the report in --out (its files are deleted first)"
    )


def run(a) -> None:
    """``riser-gym multiseed`` with the parsed options ``a``: every option checked before any episode."""
    out = Path(a.out)
    settings = _settings(a)
    _check_out(out, settings, a)
    prepare_out_dir(out, resume=a.resume or a.update, force=a.force, outputs=OUTPUTS)
    groups = dict(settings["groups"])
    report = kept_groups(out / "seeds.json", groups) if a.update else {}
    if not a.resume:  # a new run: a new journal
        (out / JOURNAL).unlink(missing_ok=True)
        _write_run_file(out, settings, finished=False)
    try:
        _report(a, out, groups, report, settings)
    except KeyboardInterrupt:
        from agents.bench.records import read_episodes

        print(
            f"interrupted: kept {len(read_episodes(out / JOURNAL)[1])} finished episodes in "
            f"{out / JOURNAL}; finish with the same command and --resume (without --force)",
            file=sys.stderr,
        )
        raise SystemExit(130) from None
    _write_run_file(out, settings, finished=True)


RUN_FILE = "run.json"  # the options of the run in --out, checked by --resume
OUTPUTS = ("seeds.json", "seeds.md", "curves.png", "suite.csv", "suite.md", JOURNAL, RUN_FILE, ".*.tmp")
FINGERPRINTED = (ser.CONFIG_FILE, ser.POLICY_FILE, ser.NORM_FILE, "estimator.pt")


def fingerprint(run: str | Path) -> str:
    """A digest of the files a run's policy is loaded from (a sign agent's: and its base's and
    estimator's), so that a run changed in place is not taken for the one in a journal."""
    h = hashlib.sha256()
    folders = [Path(run)]
    cfg = ser.read_config(run)
    folders += [Path(run) / cfg[k] for k in ("base", "estimator") if isinstance(cfg.get(k), str)]
    for folder in folders:
        for name in FINGERPRINTED:
            if (folder / name).is_file():
                h.update(f"{folder.name}/{name}\0".encode())
                h.update((folder / name).read_bytes())
    return h.hexdigest()[:16]


def _settings(a) -> dict:
    """The options of a run, checked (a ValueError names the bad one); what --resume compares."""
    from agents.bench.benchmark import SCENARIO_SUITE, check_controllers
    from riser_gym.scenarios import BENCHMARK_SUITE

    if a.suite_seeds < 0:
        raise ValueError(f"--suite-seeds {a.suite_seeds}; allowed: an integer >= 0")
    if a.workers < 1:
        raise ValueError(f"--workers {a.workers}; allowed: an integer >= 1")
    if a.force and (a.resume or a.update):
        raise ValueError("--force with --resume or --update; allowed: --force alone")
    groups = [_parse_group(g) for g in a.group]
    names = [n for n, _ in groups]
    if len(set(names)) < len(names):
        raise ValueError(f"--group names {names} repeat one; allowed: each name once")
    for name, runs in groups:
        kinds = {bool(ser.read_config(r).get("privileged")) for r in runs}
        if len(kinds) > 1:
            raise ValueError(f"--group {name}: privileged and plain runs mixed; allowed: one kind per group")
    scen = a.scenarios.split(",") if a.scenarios else list(BENCHMARK_SUITE)
    bad = [x for x in scen if x not in SCENARIO_SUITE]
    if bad or len(set(scen)) < len(scen):
        raise ValueError(
            f"--scenarios {a.scenarios!r}; allowed: names from {sorted(SCENARIO_SUITE)}, each once"
        )
    compare = [c for c in a.compare.split(",") if c]
    if set(names) & set(compare):
        raise ValueError(
            f"--group names {sorted(set(names) & set(compare))} are also --compare controllers; "
            "allowed: group names that differ from them (their rows would be merged)"
        )
    runs = [r for _, rs in groups for r in rs]
    check_controllers(compare + runs)  # each once: a run in two groups or in --compare is refused
    return {
        "groups": [[n, rs] for n, rs in groups],
        "suite_seeds": a.suite_seeds,
        "scenarios": scen,
        "compare": compare,
        "update": a.update,
        "episode_seconds": EPISODE_SECONDS,
        "fingerprints": {r: fingerprint(r) for r in runs},
    }


def _check_out(out: Path, given: dict, a) -> None:
    """--resume: the run in ``out`` had the options ``given``; otherwise it is not an unfinished one."""
    path = out / RUN_FILE
    old = json.loads(path.read_text()) if path.is_file() else None
    if a.resume:
        if old is None:
            raise ValueError(f"--resume: {path} does not exist; allowed: the --out folder of an earlier run")
        diff = [k for k in given if old.get(k) != given[k]]
        if diff:
            raise ValueError(
                f"--resume: options differ from those of the run in {out}: "
                + "; ".join(f"{k}: {old.get(k)!r} there, {given[k]!r} given" for k in diff)
                + "; allowed: the options of that run (a changed run folder needs a new report)"
            )
        _check_journal(out / JOURNAL)
    elif old is not None and not old.get("finished") and not a.force:
        raise ValueError(
            f"--out {out} holds an unfinished run; allowed: --resume with its options to finish it, "
            "or --force to replace it"
        )


def _write_run_file(out: Path, settings: dict, finished: bool) -> None:
    atomic_write(out / RUN_FILE, json.dumps({**settings, "finished": finished}, indent=1) + "\n")


def _report(a, out: Path, groups: dict, report: dict, settings: dict) -> None:
    from agents.policy.loading import limit_torch_threads

    limit_torch_threads()
    journal = out / JOURNAL
    refs = {row["run"]: row["reference"] for g in report.values() for row in g["runs"]}
    privileged = {n for n, runs in groups.items() if ser.read_config(runs[0]).get("privileged")}
    for name, runs in groups.items():
        # a teacher needs its privileged observation: no selection, no suite episodes
        sel = (
            [None] * len(runs)
            if name in privileged
            else selection_scores(
                runs, seconds=settings["episode_seconds"], workers=a.workers, journal=journal
            )
        )
        rows = []
        for r, s in zip(runs, sel):
            rows.append({**run_row(r), "selection_return": s})
            refs[r] = rows[-1]["reference"]
            print(json.dumps(rows[-1]), flush=True)
        report[name] = {
            "runs": rows,
            "selected": None if name in privileged else runs[int(np.argmax(sel))],
            "flattened": flattened(runs) if any(has_curve(r) for r in runs) else None,
        }
    atomic_write(out / "seeds.json", json.dumps(report, indent=1, allow_nan=False) + "\n")
    atomic_write(out / "seeds.md", seeds_markdown(report))
    every = {n: [row["run"] for row in g["runs"]] for n, g in report.items()}
    if any(has_curve(r) for runs in every.values() for r in runs):
        plot_curves(every, refs, out / "curves.png")
    if a.suite_seeds:
        scen, singles = settings["scenarios"], settings["compare"]
        groups = {n: runs for n, runs in groups.items() if n not in privileged}
        ctrls = singles + [r for runs in groups.values() for r in runs]
        progress = lambda r: print(json.dumps(r), flush=True)  # noqa: E731
        rows = suite_rows(
            ctrls, scen, a.suite_seeds, settings["episode_seconds"], progress, a.workers, journal
        )
        buf = io.StringIO()
        w = csv.DictWriter(buf, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
        atomic_write(out / "suite.csv", buf.getvalue())
        write_suite_markdown(rows, groups, singles, out / "suite.md")


def _num(v, fmt=".0f", none="n/a") -> str:
    return none if v is None or not np.isfinite(v) else format(v, fmt)


def _flat_text(f: dict | None) -> str:
    if f is None:
        return "no learning curve"
    if f["final_level"] is None:
        return f"too few evaluations on the steps all seeds cover (to {f['steps_covered']:.3g})"
    if f["steps"] is None:
        text = "not flattened"
    else:
        text = f"flat from {f['steps']:.3g} steps"
        if f["train_time_s"] is not None:
            text += f" ({f['train_time_s']:.0f} s of training)"
    return text + f" (final level {f['final_level']:.0f}, curves to {f['steps_covered']:.3g} steps)"


def seeds_markdown(report: dict) -> str:
    """One row per run: budget, steps, training time, evaluation returns, the reference, the time
    to it (or the best reached) and the selection return (the selected seed in bold)."""
    head = (
        "| recipe | seed | budget | env steps | training time [s] | final eval | best eval | "
        "AdaptiveFTC, same episodes | time to AdaptiveFTC [s] | selection return (paper, seeds 20000-20004) |\n"
        + "|---" * 10
        + "|\n"
    )
    lines = []
    for name, g in report.items():
        for r in g["runs"]:
            sel = "n/a (privileged)" if r["selection_return"] is None else f"{r['selection_return']:.0f}"
            if r["run"] == g["selected"]:
                sel = f"**{sel}** (selected)"
            if r["reached"] is None:
                ttr = "n/a (evaluations not on fixed episodes)"
            elif r["reached"]:
                ttr = f"{r['time_s']:.0f}" + (" (wall)" if r.get("train_time_s") is None else "")
            else:
                ttr = f"not reached (best {r['best']:.0f} at {_num(r['best_time_s'])} s)"
            t = (
                _num(r["train_time_s"])
                if r.get("train_time_s") is not None
                else f"{_num(r.get('wall_time_s'))} (wall)"
            )
            lines.append(
                f"| {name} | {r['seed']} | {r['wall_budget_s']} | {r['timesteps']:.3g} | {t} | "
                f"{r['final']:.0f} | {r['best']:.0f} | {_num(r['reference'])} | {ttr} | {sel} |"
            )
    flat = [f"* {name}: {_flat_text(g['flattened'])}" for name, g in report.items()]
    return (
        head
        + "\n".join(lines)
        + "\n\nFlattening of the seed-mean curve (`agents.studies.multiseed.flattened`: every later evaluation within "
        + f"{FLAT_TOLERANCE:.0%} of the final level over at least the last {FLAT_SHARE:.0%} of the steps):\n\n"
        + "\n".join(flat)
        + "\n"
    )


def write_suite_markdown(rows: list[dict], groups: dict, singles, path: Path) -> None:
    """Per scenario, each group's mean over all its runs and seeds (compact table), and rliable."""
    from agents.bench.tables import compact_markdown

    merged = [
        {
            **r,
            "controller": next((g for g, runs in groups.items() if r["controller"] in runs), r["controller"]),
        }
        for r in rows
    ]
    scen = list(dict.fromkeys(r["scenario"] for r in rows))
    md = compact_markdown(merged, scen, list(singles) + list(groups)) + "\n"
    try:
        agg = seed_aggregates(rows, groups, [c for c in singles if c != "zero"])
        left = [s for s in scen if s not in scored_scenarios(rows)]
        if left:
            md += (
                f"Left out of the scores (a ZeroControl episode without a finite RMS): {', '.join(left)}.\n\n"
            )
        md += "| controller | IQM | optimality gap |\n|---|---|---|\n"
        for c, v in agg.items():
            i, o = v["iqm"], v["og"]
            md += f"| {c} | {i[0]:.3f} [{i[1]:.3f}, {i[2]:.3f}] | {o[0]:.3f} [{o[1]:.3f}, {o[2]:.3f}] |\n"
    except ImportError as e:
        md += f"(rliable aggregates left out: {e})\n"
    atomic_write(path, md)
