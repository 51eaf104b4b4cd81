"""Benchmark every controller over a scenario suite and several seeds.

Controllers (default): :data:`agents.bench.registry.DEFAULT_CONTROLLERS`, the baselines (ZeroControl, BoundaryPD,
AdaptiveFTC "tuned") and every shipped agent (:data:`agents.policy.agent.SHIPPED`, their model cards
in ``agents/models/<name>/``). Scenarios: the named fault scenarios plus held-out physics (T
and M shifted by +-20 % on the paper scenario; no model was trained on them). Seeds draw the unknown control direction (and
nothing else: the scenarios are deterministic otherwise). Outputs in ``--out``:
``episodes.csv``, ``results.json``, ``summary.md`` (mean and 95 % t-interval), ``bars.png``
(per-scenario bars) and ``timeseries_<scenario>.png`` (one row per controller, seed 0).

Long runs keep their work: ``run.json`` (the settings) is written first, each finished episode is
appended to ``episodes.csv`` at once (one complete line per write) and each seed-0 trajectory is
saved to ``trajectories/`` (``.npz``); the other files are rebuilt from those at the end, each
written atomically, and ``episodes.csv`` is rewritten in job order. ``--resume`` runs only the
missing episodes of an interrupted run; a folder with files is refused unless ``--resume`` or
``--force`` (deletes the benchmark's own outputs, nothing else). Ctrl-C keeps what finished and
exits with code 130; pool workers ignore SIGINT and exit when the parent is gone.

    riser-gym benchmark                 # full suite, 10 seeds, shipped models
    riser-gym benchmark --quick         # CI: 2 scenarios, 1 seed, 30 s episodes
    riser-gym benchmark --resume --out benchmark_results   # finish an interrupted run
    riser-gym benchmark --controllers mypkg.mod:make_policy,ftc,ppo_sign   # your own controller

A controller named ``module:attr`` is imported (that runs the module's code: the import path is
the explicit opt-in; no other name imports anything): an object with ``predict``/``reset`` or a
factory called per episode with the scenario's nominal :class:`~baselines.controllers.PlantInfo`
(:mod:`riser_gym.policy`; from Python: :func:`agents.evaluate`). It is checked (module
importable, attribute present, ``predict`` there) before any episode runs, and labelled by its
``name`` attribute or its import path.
"""

from __future__ import annotations

import csv
import io
import json
import os
import shlex
import time
from contextlib import closing
from dataclasses import fields
from pathlib import Path
from urllib.parse import quote

import numpy as np

from agents.bench.figures import plot_bars, plot_timeseries  # noqa: F401 (re-exported)
from agents.bench.jobs import Job, run_job  # noqa: F401
from agents.bench.records import (
    check_episodes,
    csv_line,
    episode_fields,
    episode_key,
    episode_line,
    parse_line,
    read_episodes,
)
from agents.bench.registry import (  # noqa: F401
    BASELINES,
    DEFAULT_CONTROLLERS,
    LABELS,
    import_label,
    label,
    unknown_name_hint,
)
from agents.bench.tables import METRICS, compact_markdown, markdown, summarize, t_interval  # noqa: F401
from agents.policy.limits import check_count, max_items
from riser_gym.files import append_line, atomic_write, prepare_out_dir
from riser_gym.metrics import rms_start
from riser_gym.pool import imap_unordered, sigint_ignored
from riser_gym.scenarios import (  # noqa: F401
    BENCHMARK_SUITE,
    RANDOMIZED,
    RANDOMIZED_SEED0,
    is_randomized,
    suite_episode_seconds,
    suite_seeds,
)

# the suite lives with the scenarios (riser_gym.scenarios); these names are kept for the callers
SCENARIO_SUITE = BENCHMARK_SUITE

# what --force deletes (globs in --out), the leftovers of an interrupted atomic write included
OUTPUTS = (
    "episodes.csv",
    "results.json",
    "run.json",
    "summary.md",
    "bars.png",
    "timeseries_*.png",
    "trajectories",
    ".episodes.csv.*.tmp",
    ".results.json.*.tmp",
    ".run.json.*.tmp",
    ".summary.md.*.tmp",
    ".bars.png.*.tmp",
    ".timeseries_*.png.*.tmp",
    "bars_randomized.png",
    "profiles.png",
    "aggregates.png",
    ".bars_randomized.png.*.tmp",
    ".profiles.png.*.tmp",
    ".aggregates.png.*.tmp",
    "episodes_rejected.csv",
    "episodes.csv.rejected",
    ".episodes_rejected.csv.*.tmp",
)
SETTINGS = {
    "controllers": "--controllers",
    "scenarios": "--scenarios",
    "seeds": "--seeds",
    "episode_seconds": "--seconds",
}


class BenchmarkInterrupted(KeyboardInterrupt):
    """Ctrl-C during :func:`benchmark`; the finished episodes are kept in ``episodes.csv``."""

    def __init__(self, kept: int, total: int, out: Path):
        self.kept, self.total, self.out = kept, total, Path(out)
        where = f"in {self.out / 'episodes.csv'}" if kept else "(none had finished)"
        super().__init__(
            f"interrupted: kept {kept} of {total} episodes {where}; "
            f"resume with: riser-gym benchmark --resume --out {shlex.quote(str(out))}"
        )


# ---- running the jobs ---------------------------------------------------------------------------


def run_jobs(
    jobs: list[Job],
    workers: int,
    policies: dict | None = None,
    backend: str = "process",
    address: str | None = None,
    batch_size: int | None = None,
):
    """Yield ``(job, metrics, trajectory or None)`` as the jobs finish (any order; the episodes of
    a batch together). Each controller's jobs run in batches (:func:`agents.bench.jobs.make_batches`,
    at most ``batch_size`` episodes, default :data:`agents.bench.jobs.BATCH_SIZE`), one batch a
    unit of work. ``policies``: live controllers or factories by controller name (run in this
    process: they need not pickle). ``backend="ray"``: one Ray task a batch
    (:mod:`agents.bench.ray_backend`; a cluster at ``address``)."""
    from agents.bench.jobs import BATCH_SIZE, make_batches, run_batch

    policies = policies or {}
    size = BATCH_SIZE if batch_size is None else batch_size
    if workers > 1 and not policies:  # enough batches to keep every worker busy
        size = max(1, min(size, -(-len(jobs) // (2 * workers))))
    batches = make_batches(jobs, size, live=tuple(policies))
    if backend == "ray" and not policies:
        from agents.bench.ray_backend import run_jobs_ray

        yield from run_jobs_ray(batches, workers, address)
        return
    if workers == 1 or policies:
        for batch in batches:
            yield from run_batch(batch, policy=policies.get(batch[0].controller))
        return
    with closing(imap_unordered(run_batch, batches, workers)) as results:
        for _, result in results:
            yield from result


# ---- files of a run -----------------------------------------------------------------------------


def _trajectory_path(out: Path, job: Job) -> Path:
    return out / "trajectories" / f"{job.scenario}__{quote(job.controller, safe='')}.npz"


#: the scenarios with a timeseries figure (seed 0 of every controller)
TIMESERIES = ("paper", "sign_flip", "intermittent_fault", "stuck_actuator")


def timeseries_scenarios(scenarios, quick=False) -> list[str]:
    """The scenarios of a run that get ``timeseries_<scenario>.png`` (a quick run: its first two)."""
    return list(scenarios[:2]) if quick else [sc for sc in TIMESERIES if sc in scenarios]


def save_trajectory(traj, path: Path) -> None:
    """Every field of a :class:`~riser_gym.metrics.Trajectory` as an array in an ``.npz``, atomically;
    of the riser shape ``x`` only the top node (what the timeseries figures draw)."""
    buf = io.BytesIO()
    arrays = {f.name: np.asarray(getattr(traj, f.name)) for f in fields(traj)}
    arrays["x"] = arrays["x"][:, :, -1:]
    np.savez_compressed(buf, **arrays)
    atomic_write(path, buf.getvalue())


def load_trajectory(path: Path):
    """A trajectory saved by :func:`save_trajectory` (0-d arrays back to Python scalars; ``x`` holds
    the top node only, shape (n, 3, 1))."""
    from riser_gym.metrics import Trajectory

    with np.load(path, allow_pickle=False) as z:  # a file saved before a field was added: its default
        kw = {f.name: z[f.name] for f in fields(Trajectory) if f.name in z.files}
    return Trajectory(**{k: v.item() if v.ndim == 0 else v for k, v in kw.items()})


# ---- settings -----------------------------------------------------------------------------------


def check_controllers(controllers) -> list[str]:
    """The controller names as a list; unknown ones are a ValueError before any job runs
    (an agent's folder is looked up, not loaded; an import path ``module:attr`` is imported and
    its controller built once, for the paper's nominal plant, to check it has ``predict``)."""
    from agents.policy import loading as policies
    from riser_gym.policy import is_import_path, refuse_file_path

    controllers = [str(c) for c in controllers]
    baselines = sorted(BASELINES)
    if not controllers:
        raise ValueError("controllers=[] is empty; allowed: one or more names")
    if any(not c.strip() for c in controllers):
        raise ValueError(
            f"controllers={','.join(controllers)!r} has an empty name; allowed: names separated by "
            "single commas"
        )
    for c in controllers:
        if c in baselines or c in policies.SHIPPED:
            continue
        refuse_file_path(c)
        if is_import_path(c):  # the explicit opt-in to importing (running) the user's module
            import_label(c)
            continue
        if not Path(c).expanduser().is_dir():
            raise ValueError(
                f"controllers: {c!r} is unknown{unknown_name_hint(c)}; allowed: baselines {baselines}, shipped agents "
                f"{list(policies.SHIPPED)}, a run folder or your own controller as an import "
                "path 'module:attr'"
            )
        policies.model_dir(c)  # a folder named without a path separator is refused there, with a hint
    if len(set(controllers)) < len(controllers):
        raise ValueError(f"controllers={controllers} repeats a name; allowed: each name once")
    return controllers


#: the driver's memory per episode (its job, CSV line, parsed row and results.json entry: ~8 KiB,
#: doubled)
EPISODE_BYTES = 16 << 10
_SEEDS_RULE = "at most half the machine's memory at 16 KiB per episode, over {n} controller x scenario pairs"


def _check_settings(s: dict) -> dict:
    s["controllers"] = check_controllers(s["controllers"])
    s["scenarios"] = [str(x) for x in s["scenarios"]]
    for x in s["scenarios"]:
        if x not in SCENARIO_SUITE:
            raise ValueError(f"scenario {x!r} is unknown; allowed: {sorted(SCENARIO_SUITE)}")
    if len(set(s["scenarios"])) < len(s["scenarios"]) or not s["scenarios"]:
        raise ValueError(f"scenarios={s['scenarios']}; allowed: one or more names, each once")
    n = len(s["controllers"]) * len(s["scenarios"])
    hi = max(1, max_items(EPISODE_BYTES) // n)
    check_count("seeds", s["seeds"], 1, hi, _SEEDS_RULE.format(n=n))
    secs = s["episode_seconds"]  # None: each scenario's own length (suite_episode_seconds)
    if secs is not None and not (np.isfinite(secs) and secs > 0):
        raise ValueError(
            f"episode_seconds={secs!r}; allowed: a finite number > 0, or None (each scenario's own)"
        )
    from riser_gym.scenarios import build_config

    for sc in s["scenarios"]:  # at least one control period, refused before run.json is written
        build_config(**{**SCENARIO_SUITE[sc], "episode_seconds": suite_episode_seconds(sc, secs)})
    s["seeds"], s["episode_seconds"] = int(s["seeds"]), None if secs is None else float(secs)
    return s


#: the most bytes of run.json a resume reads (it holds four settings: a few hundred bytes)
RUN_JSON_BYTES = 1 << 20


def _read_run_json(path: Path) -> dict:
    """The settings in ``path``, or a ValueError saying why the file cannot be them (not a
    regular file, over :data:`RUN_JSON_BYTES`, not JSON, nested too deeply, not an object, a
    setting missing or of the wrong type); their values are checked by :func:`_check_settings`."""
    import stat

    try:
        st = os.lstat(path)
    except FileNotFoundError:
        raise ValueError("does not exist") from None
    if not stat.S_ISREG(st.st_mode):
        raise ValueError("is not a regular file (a symlink, a FIFO or a device)")
    if st.st_size > RUN_JSON_BYTES:
        raise ValueError(f"has {st.st_size} bytes, more than the {RUN_JSON_BYTES} a run.json may have")
    with open(path, "rb") as f:
        data = f.read(RUN_JSON_BYTES + 1)
    try:
        stored = json.loads(data)
    except (ValueError, RecursionError) as e:  # UnicodeDecodeError and JSONDecodeError are ValueErrors
        raise ValueError(f"is not JSON ({type(e).__name__})") from None
    if not isinstance(stored, dict):
        raise ValueError(f"holds a {type(stored).__name__}, not an object of settings")
    # episode_seconds null: each scenario's own length (suite_episode_seconds)
    types = {
        "controllers": list,
        "scenarios": list,
        "seeds": int,
        "episode_seconds": (int, float, type(None)),
    }
    for k, t in types.items():
        v = stored.get(k)
        if k not in stored or isinstance(v, bool) or not isinstance(v, t):
            raise ValueError(f"setting {k!r} is {'missing' if k not in stored else repr(v)[:80]}")
        if t is list and not all(isinstance(x, str) for x in v):
            raise ValueError(f"setting {k!r} is not a list of names")
    return stored


def _resume_settings(out: Path, given: dict) -> dict:
    """The settings in ``out/run.json``; a given (not None) setting that differs is a ValueError.
    A damaged run.json (:func:`_read_run_json`) is replaced by the settings given on the command
    line when all four are; else a ValueError says which to give. A controller ``module:attr``
    that run.json names is imported only if this call names it too (importing runs its code)."""
    from riser_gym.policy import is_import_path

    path = out / "run.json"
    if not path.exists() and not path.is_symlink():
        raise ValueError(f"--resume: {path} does not exist; allowed: the --out folder of an earlier run")
    try:
        stored = _read_run_json(path)
    except ValueError as e:
        if any(given[k] is None for k in SETTINGS):
            raise ValueError(
                f"--resume: {path} {e}; allowed: give {', '.join(SETTINGS.values())} to resume with "
                "them (the valid rows of episodes.csv are kept), or --force to start over"
            ) from None
        print(f"benchmark: {path} {e}; resuming with the settings of this command line", flush=True)
        stored = {k: list(v) if isinstance(v, (list, tuple)) else v for k, v in given.items()}

    def show(v):
        return ",".join(v) if isinstance(v, (list, tuple)) else str(v)

    diff = [
        f"{flag} {show(given[k])} (run.json: {show(stored[k])})"
        for k, flag in SETTINGS.items()
        if given[k] is not None
        and (list(given[k]) if isinstance(given[k], (list, tuple)) else given[k]) != stored[k]
    ]
    if diff:
        raise ValueError(
            f"--resume: settings conflict with {path}: "
            + "; ".join(diff)
            + "; allowed: leave them out or give run.json's values"
        )
    unnamed = [
        c for c in stored["controllers"] if is_import_path(c) and c not in (given["controllers"] or ())
    ]
    if unnamed:
        raise ValueError(
            f"--resume: {path} names the controller {', '.join(unnamed)} (module:attr: importing it runs "
            "that module's code), which this command line does not; allowed: name it to import it: "
            f"riser-gym benchmark --resume --out {shlex.quote(str(out))} --controllers "
            + shlex.quote(",".join(stored["controllers"]))
        )
    return stored


def _resume_rows(out: Path, keys: set) -> tuple[str | None, dict]:
    """The header line and ``{key: line}`` of the valid rows of ``out/episodes.csv``
    (:func:`agents.bench.records.check_episodes`); the invalid ones are appended to
    ``episodes_rejected.csv`` next to it (a path that is not a regular file is renamed to
    ``episodes.csv.rejected``, never opened) and their episodes run again, said in one line."""
    csv_path = out / "episodes.csv"
    try:
        header_line, done, bad, reasons = check_episodes(csv_path, keys)
    except ValueError as e:
        os.replace(csv_path, out / "episodes.csv.rejected")
        print(
            f"benchmark: {csv_path} is {e}: moved to episodes.csv.rejected; its episodes run again",
            flush=True,
        )
        return None, {}
    if bad:
        rejected = out / "episodes_rejected.csv"
        before = (
            rejected.read_text(errors="replace") if rejected.is_file() and not rejected.is_symlink() else ""
        )
        atomic_write(rejected, before + "".join(ln if ln.endswith("\n") else ln + "\n" for ln in bad))
        print(
            f"benchmark: {len(bad)} invalid line{'s' if len(bad) != 1 else ''} of {csv_path} set aside in "
            f"{rejected.name} ({reasons[0]}{', ...' if len(bad) > 1 else ''}); their episodes run again",
            flush=True,
        )
    return (header_line if done else None), done  # no valid row: the header is the next episode's


def _run_json_damaged(path: Path) -> bool:
    try:
        _read_run_json(path)
    except ValueError:
        return True
    return False


# ---- the run ------------------------------------------------------------------------------------


def _write_results(out: Path, header_line: str, lines: list[str], s: dict, wall_s: float) -> dict:
    """Rebuild episodes.csv (job order), results.json, summary.md, bars.png and timeseries_*.png."""
    atomic_write(out / "episodes.csv", header_line + "".join(lines))
    header = next(csv.reader([header_line]))
    rows = [parse_line(header, ln) for ln in lines]
    scenarios, controllers, seeds, secs = s["scenarios"], s["controllers"], s["seeds"], s["episode_seconds"]
    summary = summarize(rows)
    meta = {
        "controllers": controllers,
        "scenarios": scenarios,
        "seeds": seeds,
        "episode_seconds": secs,  # None: each scenario's own, as below
        "scenario_seconds": {sc: suite_episode_seconds(sc, secs) for sc in scenarios},
        "wall_s": round(wall_s, 1),  # this invocation's (a --resume ran only the missing episodes)
        "episodes_wall_s": round(sum(float(r["wall_s"]) for r in rows), 1),  # every episode's, summed
    }
    from agents.bench.statistics import report_sections

    extra, stats = report_sections(rows, scenarios, controllers, out=out)  # + profiles.png, aggregates.png
    atomic_write(
        out / "results.json",
        json.dumps(
            {"meta": meta, "episodes": rows, "summary": summary, "statistics": stats}, indent=1, default=float
        ),
    )
    md = markdown(summary, scenarios, controllers)
    nominal = [sc for sc in scenarios if not is_randomized(sc)]
    randomized = [sc for sc in scenarios if is_randomized(sc)]
    compact = compact_markdown(rows, nominal, controllers) if nominal else ""
    lengths = sorted({suite_episode_seconds(sc, secs) for sc in scenarios})
    length = (
        " / ".join(f"{x:g}" for x in lengths)
        + " s episodes"
        + (" (each scenario's own)" if len(lengths) > 1 else "")
    )
    start = " / ".join(dict.fromkeys(f"{rms_start(x):g}" for x in lengths))
    atomic_write(
        out / "summary.md",
        f"# Benchmark ({seeds} seed{'s' if seeds != 1 else ''}, {length})\n\n"
        f"RMS deflection over the riser and t >= {start} s, transverse (mean of f and g) / axial h [m]; "
        f"failed = terminated beyond the 50 m safety bound (its RMS counts only if it reached {start} s).\n\n"
        + compact
        + extra
        + "\n## Per scenario\n\nMean ± 95 % t-interval over the seeds.\n"
        + md,
    )
    if nominal:
        plot_bars(summary, nominal, controllers, out / "bars.png", rows=rows, seconds=secs)
    if randomized:
        plot_bars(summary, randomized, controllers, out / "bars_randomized.png", rows=rows, seconds=secs)
    for scen in timeseries_scenarios(scenarios, s.get("quick")):
        paths = {c: _trajectory_path(out, Job(c, scen, 0, secs)) for c in controllers}
        trajs = {c: load_trajectory(p) for c, p in paths.items() if p.is_file()}
        if trajs:
            plot_timeseries(trajs, scen, out / f"timeseries_{scen}.png")
    return summary


def benchmark(
    out: str | Path = "benchmark_results",
    controllers=None,
    scenarios=None,
    seeds: int | None = None,
    episode_seconds: float | None = None,
    workers: int | None = None,
    quick: bool = False,
    progress: bool = True,
    resume: bool = False,
    force: bool = False,
    backend: str = "process",
    address: str | None = None,
) -> dict:
    """Run the suite; write CSV, JSON, Markdown and plots into ``out``; return the summary.

    Defaults: every controller of ``DEFAULT_CONTROLLERS``, every scenario, 10 seeds, episodes of
    each scenario's own length (``episode_seconds=None``: 400 s on the deepwater task, else 200 s;
    a given length applies to every scenario; ``quick``: 2 scenarios and 1 seed unless given, at
    most 30 s). ``resume`` finishes the interrupted run in
    ``out`` (settings from its run.json; given ones must agree); ``force`` first deletes the
    benchmark's own files in ``out``. Ctrl-C raises :class:`BenchmarkInterrupted`. ``backend``:
    ``"process"`` (a local process pool) or ``"ray"`` (Ray tasks, the same results: an embedded
    local Ray, or the cluster at ``address``; :mod:`agents.bench.ray_backend`).
    """
    from agents.bench.progress import EpisodeProgress

    if resume and force:
        raise ValueError("resume=True and force=True; allowed: at most one of them")
    if backend not in ("process", "ray"):
        raise ValueError(f"backend={backend!r} is unknown; allowed: 'process', 'ray'")
    if address is not None and backend != "ray":
        raise ValueError(f"address={address!r} needs backend='ray'")
    if backend == "ray":
        from agents.bench.ray_backend import require_ray

        require_ray()  # installed? (before any file is written)
    if workers is not None and (isinstance(workers, bool) or int(workers) != workers or workers < 1):
        raise ValueError(f"workers={workers!r}; allowed: an integer >= 1 or None (up to 2)")
    if quick:  # given scenarios and seeds are kept; the episodes are at most 30 s
        scenarios = scenarios or ["paper", "heldout_T+20%"]
        seeds, episode_seconds = 1 if seeds is None else seeds, min(episode_seconds or 200.0, 30.0)
    given = {
        "controllers": controllers,
        "scenarios": scenarios,
        "seeds": seeds,
        "episode_seconds": episode_seconds,
    }
    out = Path(out)
    if resume:
        s = _check_settings(_resume_settings(out, given))
    else:
        s = _check_settings(
            {
                "controllers": controllers or DEFAULT_CONTROLLERS,
                "scenarios": scenarios or list(SCENARIO_SUITE),
                "seeds": 10 if seeds is None else seeds,
                "episode_seconds": episode_seconds,
                "quick": bool(quick),
            }
        )
    prepare_out_dir(out, resume=resume, force=force, outputs=OUTPUTS)
    tdir = out / "trajectories"
    if tdir.is_symlink():
        raise ValueError(f"{tdir} is a symlink; riser-gym does not write through symlinks")
    tdir.mkdir(exist_ok=True)
    jobs = [
        Job(c, sc, seed, suite_episode_seconds(sc, s["episode_seconds"]))
        for sc in s["scenarios"]
        for c in s["controllers"]
        for seed in suite_seeds(sc, s["seeds"])
    ]
    keys = {episode_key(j) for j in jobs}
    csv_path = out / "episodes.csv"
    header_line, done = _resume_rows(out, keys) if resume else (None, {})
    if resume:  # drop a partial last line and the invalid ones before appending to the file
        if header_line is not None:
            atomic_write(csv_path, header_line + "".join(done.values()))
        else:
            csv_path.unlink(missing_ok=True)
    if not resume or (out / "run.json").is_symlink() or _run_json_damaged(out / "run.json"):
        atomic_write(out / "run.json", json.dumps(s, indent=1) + "\n")
    todo = [j for j in jobs if episode_key(j) not in done]
    cluster = (
        backend == "ray" and address is not None and workers is None
    )  # in flight: all, the cluster schedules
    workers = min(workers or (len(todo) if cluster else min(2, os.cpu_count() or 1)), max(1, len(todo)))
    where = (
        (
            f"the Ray cluster at {address}"
            if address
            else f"local Ray ({workers} CPU{'s' if workers > 1 else ''})"
        )
        if backend == "ray"
        else f"{workers} process{'es' if workers > 1 else ''}"
    )
    print(f"benchmark: writing {out}/ ({len(todo)} of {len(jobs)} episodes to run on {where})", flush=True)
    t0 = time.time()
    runs = run_jobs(todo, workers, backend=backend, address=address)
    plotted = timeseries_scenarios(s["scenarios"], s.get("quick"))
    bar = EpisodeProgress(jobs, done, episode_key, disable=not progress)  # weighted by expected cost
    try:
        for job, m, traj in runs:
            if traj is not None and job.scenario in plotted:
                save_trajectory(traj, _trajectory_path(out, job))
            names = episode_fields(m)
            if header_line is None:
                header_line = csv_line(names)
                append_line(csv_path, header_line)
            elif names != next(csv.reader([header_line])):
                raise ValueError(
                    f"{csv_path} has the columns of another version of the metrics; "
                    "allowed: rerun with --force"
                )
            line = episode_line(names, m)
            append_line(csv_path, line)  # the "\r\n" ending survives: append_line strips only "\n"
            done[episode_key(job)] = line
            bar.update(job)
        bar.close()
        return _write_results(out, header_line, [done[episode_key(j)] for j in jobs], s, time.time() - t0)
    except KeyboardInterrupt:
        with sigint_ignored():
            runs.close()
            bar.close()
            kept = sum(k in keys for k in read_episodes(csv_path)[1])  # the file, not `done`: the
            # interrupt may land between a line's write and its entry in `done`
        raise BenchmarkInterrupted(kept, len(jobs), out) from None
    finally:
        runs.close()
