"""The spread over training seeds on the benchmark's own episodes.

The main benchmark (``docs/benchmark/``) runs each shipped agent ``agents/models/<name>``: the
seed of its recipe chosen by the selection rule of ``docs/learned-baselines.md``. A second
benchmark run with the same scenarios and episode length (``docs/benchmark_seeds/``) runs
the other training seeds, shipped as ``agents/models/<name>_seed<S>``. This module joins the two
runs (on the evaluation seeds the second run has, the first n of the main run's). Per recipe and
scenario it gives the transverse RMS of each training seed. It also gives
rliable's IQM and optimality gap over runs = (training seed, evaluation seed) pairs (the spread
over both), next to those of the selected seed over evaluation seeds alone.

    riser-gym seed-spread --main docs/benchmark --seeds docs/benchmark_seeds
"""

from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np

from agents.studies.multiseed import training_seed
from riser_gym.files import atomic_write
from riser_gym.scenarios import suite_seeds

SEED_FOLDER = re.compile(r"(?:^|.*/)(?P<name>[a-z0-9_]+)_seed(?P<seed>\d+)/?$")
SETTINGS = ("scenarios", "episode_seconds")  # what the two runs must share (and seeds: a prefix)
SAME = ("rms_f", "rms_g", "return", "terminated")  # a baseline's episode in both runs: equal


def recipe_of(controller: str) -> tuple[str, int] | None:
    """``(recipe, training seed)`` of a benchmark controller: a seed folder
    ``.../<name>_seed<S>``, or a shipped agent (its folder's training seed); None for a baseline
    (a name of :data:`baselines.controllers.CONTROLLERS`). Anything else is refused."""
    from agents.policy.agent import SHIPPED, _baselines, model_dir

    m = SEED_FOLDER.match(controller)
    if m:
        return m["name"], int(m["seed"])
    if controller in SHIPPED:
        return controller, training_seed(model_dir(controller))
    if controller in _baselines():
        return None
    raise ValueError(
        f"controller {controller!r} is neither a baseline, a shipped agent nor a seed folder .../<name>_seed<S>"
    )


def _same(a, b) -> bool:
    return a == b or (isinstance(a, float) and isinstance(b, float) and np.isnan(a) and np.isnan(b))


def load_run(folder: str | Path) -> tuple[dict, list[dict]]:
    """``(meta, episode rows)`` of a benchmark output folder (its results.json)."""
    p = Path(folder) / "results.json"
    if not p.is_file():
        raise ValueError(
            f"{str(folder)!r} holds no results.json; allowed: a riser-gym benchmark output folder"
        )
    d = json.loads(p.read_text())
    return d["meta"], d["episodes"]


def join(main: str | Path, seeds: str | Path) -> tuple[list[dict], dict, list[str]]:
    """Rows of both runs with each learned controller renamed ``<recipe>#<seed>``, the recipes'
    run names ``{recipe: [<recipe>#<seed>, ...]}`` (the selected seed first) and the baselines.
    ``main``'s rows are kept on the seeds ``seeds`` ran (the first n of each scenario's, n <=
    ``main``'s). Refused unless both runs share scenarios and episode length, both hold ``zero`` and
    every baseline episode both hold has the same RMS, return and termination, no training seed
    is in both, and every recipe has its shipped agent (by name) in ``main``."""
    (m1, r1), (m2, r2) = load_run(main), load_run(seeds)
    for k in SETTINGS:
        if m1[k] != m2[k]:
            raise ValueError(f"{k}: {m1[k]!r} in {main} but {m2[k]!r} in {seeds}; both runs need the same")
    if m2["seeds"] > m1["seeds"]:
        raise ValueError(
            f"seeds: {m2['seeds']} in {seeds} but {m1['seeds']} in {main}; allowed: at most {m1['seeds']}"
        )
    r1 = [r for r in r1 if r["seed"] in suite_seeds(r["scenario"], m2["seeds"])]  # the episodes both ran
    groups, baselines, rows, owner, shipped = {}, [], [], {}, set()
    for source, rs in ((main, r1), (seeds, r2)):
        names = {}
        for c in dict.fromkeys(r["controller"] for r in rs):
            rec = recipe_of(c)
            if rec is None:
                if source == main:
                    baselines.append(c)
                names[c] = c if source == main else None  # a baseline's rows: the main run's
                continue
            run = f"{rec[0]}#{rec[1]}"
            if run in owner:
                raise ValueError(f"{run} is in both {owner[run]} and {source} ({c})")
            owner[run] = f"{source} ({c})"
            if source == main and not SEED_FOLDER.match(c):
                shipped.add(rec[0])
            groups.setdefault(rec[0], []).append(run)
            names[c] = run
        rows += [{**r, "controller": names[r["controller"]]} for r in rs if names[r["controller"]]]
    missing = [g for g in groups if g not in shipped]
    if missing:
        raise ValueError(
            f"{missing}: no shipped agent of that name in {main} (the selected seed, listed first)"
        )
    first = {(r["controller"], r["scenario"], r["seed"]): r for r in r1}
    both = [r for r in r2 if (r["controller"], r["scenario"], r["seed"]) in first]
    if not any(r["controller"] == "zero" for r in both):
        raise ValueError(
            "both runs need the zero controller's episodes (the check that they are the same episodes)"
        )
    for r in both:  # a baseline in both runs: the same episodes give the same numbers
        a = first[r["controller"], r["scenario"], r["seed"]]
        bad = [k for k in SAME if not _same(a[k], r[k])]
        if bad:
            raise ValueError(
                f"{r['controller']} on {r['scenario']} seed {r['seed']}: {bad[0]} {a[bad[0]]!r} in {main} but "
                f"{r[bad[0]]!r} in {seeds}; the runs are not on the same episodes"
            )
    return rows, groups, baselines


def spread_markdown(rows: list[dict], groups: dict, baselines) -> str:
    """Per scenario: each recipe's transverse RMS, the selected seed's and the range over its
    seeds (mean over evaluation seeds of each); then rliable over training x evaluation seeds."""
    from agents.bench import statistics as st

    scen = list(dict.fromkeys(r["scenario"] for r in rows))
    multi = {g: runs for g, runs in groups.items() if len(runs) > 1}

    def rms(run, sc):
        x = [(r["rms_f"] + r["rms_g"]) / 2 for r in rows if r["controller"] == run and r["scenario"] == sc]
        return float(np.mean(x)) if x and np.all(np.isfinite(x)) else np.nan

    def cell(runs, sc):
        v = [rms(r, sc) for r in runs]
        if not np.isfinite(v[0]):
            return "-"
        lo, hi = np.nanmin(v), np.nanmax(v)
        fails = sum(not np.isfinite(x) for x in v)
        return f"{v[0]:.2f} [{lo:.2f}, {hi:.2f}]" + (f" ({fails} seed(s) failed)" if fails else "")

    md = (
        "Transverse RMS (mean of f, g) [m], t >= 100 s, mean over the evaluation seeds: the shipped "
        "(selected) seed, then [lowest, highest] over the training seeds; '-': the selected seed has "
        "a failed episode.\n\n"
        f"| scenario | {' | '.join(f'{g} ({len(r)} seeds)' for g, r in multi.items())} |\n"
        + "|---" * (len(multi) + 1)
        + "|\n"
    )
    for sc in scen:
        md += f"| {sc} | " + " | ".join(cell(runs, sc) for runs in multi.values()) + " |\n"
    scored, left = st.scored_scenarios(rows, scen)
    mats_sel = st.score_matrices(rows, scored, [runs[0] for runs in multi.values()] + list(baselines))
    mats_all = {}
    for g, runs in multi.items():
        per = st.score_matrices(rows, scored, runs)
        if len(per) == len(runs):  # rliable needs every run's full matrix
            mats_all[g] = np.vstack([per[r] for r in runs])
    md += (
        "\nrliable IQM and optimality gap of the normalised score over the scenarios with a score"
        + (f" (left out: {', '.join(left)})" if left else "")
        + ", 95 % stratified-bootstrap intervals: over the selected seed's evaluation episodes, and "
        "over runs = (training seed, evaluation seed) pairs, which holds the spread over training "
        "seeds as well.\n\n| controller | IQM, selected seed | IQM, all training seeds | "
        "optimality gap, selected seed | optimality gap, all training seeds |\n|---|---|---|---|---|\n"
    )
    agg_sel = st.aggregates(mats_sel)
    agg_all = st.aggregates(mats_all) if mats_all else {}

    def ci(t):
        return f"{t[0]:.3f} [{t[1]:.3f}, {t[2]:.3f}]"

    for g, runs in multi.items():
        a, b = agg_sel.get(runs[0]), agg_all.get(g)
        md += (
            f"| {g} | {ci(a['iqm']) if a else 'n/a'} | {ci(b['iqm']) if b else 'n/a (a seed lacks an episode)'} | "
            f"{ci(a['og']) if a else 'n/a'} | {ci(b['og']) if b else 'n/a'} |\n"
        )
    for c in baselines:
        if c in agg_sel and c != st.REFERENCE:
            md += f"| {c} | {ci(agg_sel[c]['iqm'])} | (no training) | {ci(agg_sel[c]['og'])} | (no training) |\n"
    return md


def add_options(ap) -> None:
    """The options of ``riser-gym seed-spread``."""
    ap.add_argument("--main", default="docs/benchmark", help="benchmark folder of the shipped agents")
    ap.add_argument("--seeds", default="docs/benchmark_seeds", help="benchmark folder of the other seeds")
    ap.add_argument("--out", default=None, help="markdown file (default: SEEDS/spread.md)")


def run(a) -> None:
    """Write the spread table of the two benchmark folders named by ``a``."""
    rows, groups, baselines = join(a.main, a.seeds)
    out = Path(a.out or Path(a.seeds) / "spread.md")
    atomic_write(out, "# Spread over training seeds\n\n" + spread_markdown(rows, groups, baselines))
    print(f"wrote {out}")
