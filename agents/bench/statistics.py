"""Aggregate statistics of a benchmark run with rliable (Agarwal et al., NeurIPS 2021).

Normalised score of one episode (controller c, scenario s, seed k), transverse directions only:

    score = mean over d in (f, g) of (1 - rms_d / rms_d(ZeroControl, same scenario, same seed))

clipped to [-1, 1]; a terminated episode (beyond the 50 m safety bound) scores -1. So 0 is
ZeroControl's level, 1 no deflection at all, negative worse than no control. rms_d is the RMS
deflection over the riser and t >= t0 (``rms_f``, ``rms_g`` of episodes.csv); ZeroControl's
episode on the same seed sees the same plant draw (randomised scenarios included), so the score is
paired. The axial direction h is left out: no controller moves it much (it is in the tables).

Over the runs (seeds) x tasks (scenarios) score matrix of each controller, rliable gives the
interquartile mean (IQM), the optimality gap (OG, gamma = 1: the mean shortfall from a perfect
score) and the probability of improvement (PoI) of each controller over AdaptiveFTC, with 95 %
stratified bootstrap (percentile) intervals (resampling seeds within each scenario), and the
performance profiles (fraction of episodes with score > tau). rliable is an optional extra
(``pip install riser-gym[stats]``); without it :func:`rliable_section` returns a one-line note.

rliable's stratified bootstrap draws from NumPy's global generator; :func:`_seeded` seeds it
(and restores the caller's state), so the intervals are reproducible. Each controller's bootstrap
has its own stream (:func:`_stream`: the seed and its name), so its interval depends on its own
scores only, not on which other controllers are in the run.
"""

from __future__ import annotations

import zlib
from contextlib import contextmanager

import numpy as np

from agents.bench import bootstrap
from riser_gym.files import subplots

REFERENCE = "zero"  # the normalising controller
#: the title of the deepwater task's suite (``riser_gym.scenarios.REALISTIC_TASK``), whose reference
#: ZeroControl is the station-kept riser with no boundary control
DEEPWATER = "deepwater task"
BASELINE = "ftc"  # probability of improvement over this one
SCORE_FLOOR = -1.0  # a terminated episode's score, and the clip's lower end
REPS = 2000  # bootstrap replications (IQM, OG, profiles)
POI_REPS = 500  # bootstrap replications of the probability of improvement (Mann-Whitney per rep)
TAUS = np.linspace(-1.0, 1.0, 81)
SEED = 0


def rliable_problem() -> str | None:
    """None if rliable imports, else why not (not installed, or a broken dependency: rliable 1.2
    pins arch < 8, and arch 7.x does not import with pandas >= 3; arch 8 does)."""
    try:
        import rliable  # noqa: F401
        from rliable import library, metrics, plot_utils  # noqa: F401
    except ImportError:
        return 'the `rliable` package is not installed (`pip install -e ".[stats]"` in a clone)'
    except Exception as e:  # a dependency that does not import (arch 7 with pandas 3: TypeError)
        return (
            f"`rliable` does not import ({type(e).__name__}: {e}; with pandas >= 3 it needs "
            "`pip install 'arch>=8'`)"
        )
    return None


def have_rliable() -> bool:
    return rliable_problem() is None


def _truthy(v) -> bool:
    if isinstance(v, str):
        return v.strip().lower() in ("true", "1", "yes")
    return bool(v)


def normalized_score(
    rms_f: float, rms_g: float, ref_f: float, ref_g: float, terminated: bool = False
) -> float:
    """The score of one episode (module doc); nan when the reference is missing or not positive."""
    if terminated:
        return SCORE_FLOOR
    ref = np.array([ref_f, ref_g], float)
    rms = np.array([rms_f, rms_g], float)
    if not (np.all(np.isfinite(ref)) and np.all(ref > 0)):
        return float("nan")
    if not np.all(np.isfinite(rms)):
        return SCORE_FLOOR
    return float(np.clip(np.mean(1.0 - rms / ref), SCORE_FLOOR, 1.0))


def episode_scores(rows: list[dict]) -> dict:
    """``{(scenario, controller, seed): score}`` for every row whose ZeroControl episode (same
    scenario and seed) is among ``rows``."""
    ref = {(r["scenario"], int(r["seed"])): r for r in rows if r["controller"] == REFERENCE}
    out = {}
    for r in rows:
        z = ref.get((r["scenario"], int(r["seed"])))
        if z is None:
            continue
        out[r["scenario"], r["controller"], int(r["seed"])] = normalized_score(
            float(r["rms_f"]),
            float(r["rms_g"]),
            float(z["rms_f"]),
            float(z["rms_g"]),
            _truthy(r["terminated"]),
        )
    return out


def scored_scenarios(rows: list[dict], scenarios) -> tuple[list, list]:
    """(scenarios with a score, the others): a scenario has one when every ZeroControl episode of
    it has a finite, positive transverse RMS (the score's reference)."""
    keep, drop = [], []
    for s in scenarios:
        ref = [r for r in rows if r["scenario"] == s and r["controller"] == REFERENCE]
        ok = ref and all(float(r["rms_f"]) > 0 and float(r["rms_g"]) > 0 for r in ref)  # NaN fails
        (keep if ok else drop).append(s)
    return keep, drop


def score_matrices(rows: list[dict], scenarios, controllers) -> dict:
    """``{controller: array (seeds, scenarios)}`` of the scores; a controller is left out unless
    every scenario has the same seeds with a finite score (rliable needs a full matrix)."""
    sc = episode_scores(rows)
    scenarios = list(scenarios)
    out = {}
    for c in controllers:
        seeds = [sorted(k[2] for k in sc if k[0] == s and k[1] == c) for s in scenarios]
        if not seeds or not seeds[0] or any(len(x) != len(seeds[0]) for x in seeds):
            continue
        m = np.array([[sc[s, c, seeds[j][i]] for j, s in enumerate(scenarios)] for i in range(len(seeds[0]))])
        if np.all(np.isfinite(m)):
            out[c] = m
    return out


@contextmanager
def _seeded(seed: int = SEED):
    state = np.random.get_state()
    np.random.seed(seed)
    try:
        yield
    finally:
        np.random.set_state(state)


def _stream(seed: int, controller) -> int:
    """The bootstrap seed of one controller: ``seed`` plus the CRC-32 of its name (mod 2**32)."""
    return (int(seed) + zlib.crc32(str(controller).encode())) % 2**32


def _reps(matrices: dict, reps: int) -> int:
    """``reps``, or 1 where every matrix has one run (seed) per task: each stratified resample is
    then the matrix itself, so every replication gives the point estimate (bit for bit) and one
    replication gives the same interval as ``reps`` (a quick run: 2000 replications of nothing)."""
    shapes = [np.shape(m)[0] for v in matrices.values() for m in (v if isinstance(v, tuple) else (v,))]
    return 1 if shapes and all(n == 1 for n in shapes) else reps


def _per_controller(estimate, inputs: dict, seed: int) -> tuple[dict, dict]:
    """``estimate({c: inputs[c]})`` for each controller alone, under its own bootstrap stream;
    the per-controller parts of rliable's two returned dicts, merged."""
    first, second = {}, {}
    for c, x in inputs.items():
        with _seeded(_stream(seed, c)):
            a, b = estimate({c: x})
        first[c], second[c] = a[c], b[c]
    return first, second


def aggregates(matrices: dict, reps: int = REPS, seed: int = SEED) -> dict:
    """``{controller: {"iqm": (point, lo, hi), "og": (point, lo, hi)}}`` (rliable, 95 % CIs)."""
    reps = _reps(matrices, reps)
    point, ci = _per_controller(lambda m: _estimates(m, bootstrap.iqm_and_gap, reps), matrices, seed)
    return {
        c: {
            "iqm": (float(point[c][0]), float(ci[c][0, 0]), float(ci[c][1, 0])),
            "og": (float(point[c][1]), float(ci[c][0, 1]), float(ci[c][1, 1])),
        }
        for c in matrices
    }


def improvement(matrices: dict, over: str = BASELINE, reps: int = POI_REPS, seed: int = SEED) -> dict:
    """``{controller: (P(controller > over), lo, hi)}`` for every other controller (rliable)."""
    if over not in matrices:
        return {}
    pairs = {c: (m, matrices[over]) for c, m in matrices.items() if c != over}
    if not pairs:
        return {}
    reps = _reps(pairs, reps)
    point, ci = _per_controller(lambda m: _estimates(m, bootstrap.improvement_probability, reps), pairs, seed)
    return {c: (float(point[c][0]), float(ci[c][0, 0]), float(ci[c][1, 0])) for c in pairs}


def profiles(matrices: dict, taus=TAUS, reps: int = REPS, seed: int = SEED):
    """rliable's performance profiles: ``(profiles, cis)`` by controller over ``taus``."""
    reps = _reps(matrices, reps)
    profile = bootstrap.score_distribution(taus)
    return _per_controller(lambda m: _estimates(m, profile, reps), matrices, seed)


def _estimates(one: dict, statistic, reps: int) -> tuple[dict, dict]:
    """rliable's ``get_interval_estimates`` on a one-controller dict, the statistic vectorised."""
    ((c, scores),) = one.items()
    point, ci = bootstrap.interval_estimates(scores, statistic, reps)
    return {c: point}, {c: ci}


# ---- figures ------------------------------------------------------------------------------------


def draw_profiles(suites: dict, label=lambda c: c, taus=TAUS):
    """profiles.png: one panel per suite (``{title: matrices}``), rliable's
    ``plot_performance_profiles`` with one colour per controller and 95 % bands."""
    from rliable import plot_utils

    from baselines.figures import controller_color

    suites = {k: v for k, v in suites.items() if v}
    fig, axes = subplots(1, len(suites), figsize=(6.2 * len(suites), 4.6), squeeze=False)
    names = list(dict.fromkeys(c for m in suites.values() for c in m))
    for ax, (title, mats) in zip(axes[0], suites.items()):
        prof, cis = profiles(mats, taus)
        plot_utils.plot_performance_profiles(
            prof,
            taus,
            performance_profile_cis=cis,
            ax=ax,
            colors={c: controller_color(c, names) for c in mats},
            xlabel="normalised score τ (0: ZeroControl, 1: no deflection)",
            ylabel="fraction of episodes with score > τ",
            labelsize="medium",
            ticklabelsize="small",
        )
        n_runs, n_tasks = next(iter(mats.values())).shape
        ax.set_title(f"{title}: {n_tasks} scenarios x {n_runs} seeds", fontsize=10)
        ax.axvline(0.0, color="0.6", lw=0.8, ls=":")
    from matplotlib.lines import Line2D

    handles = [Line2D([], [], color=controller_color(c, names), lw=2, label=label(c)) for c in names]
    fig.legend(handles=handles, loc="lower center", ncol=min(4, len(handles)), fontsize=8, frameon=False)
    fig.suptitle(
        "Performance profiles (rliable): score = mean over f, g of 1 − RMS / RMS of ZeroControl "
        "(same scenario and seed); band: 95 % stratified bootstrap",
        fontsize=10,
    )
    rows = -(-len(handles) // 4)
    fig.tight_layout(rect=(0, 0.045 * rows + 0.02, 1, 0.95))
    return fig


def draw_aggregates(results: dict, label=lambda c: c):
    """aggregates.png: IQM and optimality gap with 95 % CIs, per suite (``{title: aggregates}``)."""
    from baselines.figures import controller_color

    results = {k: v for k, v in results.items() if v}
    names = list(dict.fromkeys(c for a in results.values() for c in a))
    fig, axes = subplots(
        len(results), 2, figsize=(10, 0.42 * len(names) * len(results) + 1.6 * len(results)), squeeze=False
    )
    for r, (title, agg) in enumerate(results.items()):
        ctrls = list(agg)
        y = np.arange(len(ctrls))[::-1]
        for col, (key, name) in enumerate(
            (("iqm", "IQM (higher is better)"), ("og", "optimality gap (lower is better)"))
        ):
            ax = axes[r, col]
            for yi, c in zip(y, ctrls):
                p, lo, hi = agg[c][key]
                ax.barh(yi, hi - lo, left=lo, height=0.6, color=controller_color(c, names), alpha=0.75)
                ax.plot([p, p], [yi - 0.3, yi + 0.3], color="k", lw=1.5)
            ax.set_yticks(y, [label(c) for c in ctrls] if col == 0 else [""] * len(ctrls), fontsize=8)
            ax.set_title(f"{title}: {name}", fontsize=9, loc="left")
            ax.grid(axis="x", color="0.9", lw=0.6)
            ax.set_axisbelow(True)
            lo_all = min(agg[c][key][1] for c in ctrls)
            hi_all = max(agg[c][key][2] for c in ctrls)
            pad = max(0.05, 0.1 * (hi_all - lo_all))
            ax.set_xlim(lo_all - pad, hi_all + pad)
            ax.tick_params(labelsize=8)
    for ax in axes[-1]:
        ax.set_xlabel("normalised score (0: ZeroControl, 1: no deflection)", fontsize=8)
    fig.suptitle(
        "Aggregate scores (rliable): point estimate (line) and 95 % stratified bootstrap CI (bar)",
        fontsize=10,
    )
    fig.tight_layout(rect=(0, 0, 1, 0.96))
    return fig


# ---- summary.md ---------------------------------------------------------------------------------


def _ci(t, d=3):
    p, lo, hi = t
    return f"{p:.{d}f} [{lo:.{d}f}, {hi:.{d}f}]"


def definition_markdown() -> str:
    return (
        "Normalised score of an episode: the mean over the transverse directions d = f, g of "
        "1 − rms_d / rms_d(ZeroControl, same scenario and seed), clipped to [−1, 1]; a terminated "
        "episode scores −1 (0: ZeroControl's level, 1: no deflection). IQM (interquartile mean) and "
        "optimality gap (γ = 1: mean of 1 − min(score, 1)) over the seeds x scenarios score matrix, "
        "probability of improvement P(X > AdaptiveFTC) (Mann-Whitney, averaged over the scenarios), "
        f"with 95 % stratified bootstrap percentile intervals (seeds resampled within each scenario; "
        f"{REPS} replications, {POI_REPS} for P; rliable)."
    )


def suite_table(
    matrices: dict,
    label=lambda c: c,
    baseline: str = BASELINE,
    agg: dict | None = None,
    poi: dict | None = None,
) -> str:
    agg = aggregates(matrices) if agg is None else agg
    poi = improvement(matrices, over=baseline) if poi is None else poi
    lines = [
        f"| controller | IQM [95 % CI] | optimality gap [95 % CI] | P(better than {label(baseline)}) [95 % CI] |",
        "|---|---|---|---|",
    ]
    for c, a in agg.items():
        p = "—" if c == baseline else (_ci(poi[c], 2) if c in poi else "n/a")
        lines.append(f"| {label(c)} | {_ci(a['iqm'])} | {_ci(a['og'])} | {p} |")
    return "\n".join(lines) + "\n"


def deepwater_note() -> str:
    """What the score and a failure mean on the deepwater task (summary.md)."""
    return (
        "On the deepwater task (`~realistic~operating`, `~realistic~stress`: 400 s episodes from the "
        "static start) the reference ZeroControl is **station keeping only**: the plant's DP loop keeps "
        "the vessel on station and no boundary control acts, so a score of 0 is the station-kept riser's "
        "level. There an episode fails on an engineering limit (flex-joint angle, tension, stress, "
        "stroke or offset; `riser_gym.layout.LIMIT_NAMES`), not on the 50 m bound.\n"
    )


def reference_label(scenario: str) -> str:
    """The name of the score's reference on ``scenario``: "station keeping only" on the deepwater
    task, else "ZeroControl"."""
    from riser_gym.scenarios import REALISTIC_TASK

    return "station keeping only" if scenario in REALISTIC_TASK else "ZeroControl"


def rliable_section(
    rows: list[dict], suites: dict, controllers, label=lambda c: c, out=None, numbers: dict | None = None
) -> tuple[str, list]:
    """Markdown of the rliable statistics for ``suites`` (``{title: scenario names}``) and, with
    ``out``, profiles.png and aggregates.png in it. Returns (markdown, figure paths); ``numbers``
    (a dict) gets ``{title: {"aggregates": ..., "improvement_over_ftc": ...}}`` of each suite scored."""
    numbers = {} if numbers is None else numbers
    problem = rliable_problem()
    if problem:
        return f"Aggregate statistics skipped: {problem}.\n", []
    if REFERENCE not in controllers:
        return (
            "Aggregate statistics skipped: the normalised score needs ZeroControl (`zero`) "
            "among the controllers.\n"
        ), []
    parts = [definition_markdown() + "\n"]
    mats_by, agg_by = {}, {}
    for title, scen in suites.items():
        scen, unscored = scored_scenarios(rows, scen)
        if not scen:
            continue
        mats = score_matrices(rows, scen, controllers)
        mats.pop(REFERENCE, None)  # ZeroControl scores 0 by definition
        if not mats:
            continue
        n_runs = next(iter(mats.values())).shape[0]
        parts.append(f"\n**{title}** ({len(scen)} scenarios x {n_runs} seeds: {', '.join(scen)})\n\n")
        if title == DEEPWATER:
            parts.append(deepwater_note() + "\n")
        if unscored:
            ref = " / ".join(dict.fromkeys(reference_label(s) for s in unscored))
            parts.append(
                f"Left out: {', '.join(unscored)} ({ref}, the score's reference, has no RMS there: "
                "its episodes ended before the averaging start).\n\n"
            )
        missing = [label(c) for c in controllers if c != REFERENCE and c not in mats]
        if missing:
            parts.append(f"Not scored (missing or non-finite episodes): {', '.join(missing)}.\n\n")
        mats_by[title], agg_by[title], poi = mats, aggregates(mats), improvement(mats)
        numbers[title] = {"aggregates": agg_by[title], "improvement_over_ftc": poi}
        parts.append(suite_table(mats, label, agg=agg_by[title], poi=poi))
    paths = []
    if out is not None and mats_by:
        from riser_gym.files import save_figure

        for name, fig in (
            ("profiles.png", draw_profiles(mats_by, label)),
            ("aggregates.png", draw_aggregates(agg_by, label)),
        ):
            save_figure(fig, out / name, dpi=110)
            paths.append(out / name)
    return "".join(parts), paths


def report_sections(rows: list[dict], scenarios, controllers, out=None, label=None) -> tuple[str, dict]:
    """summary.md's sections after the compact table: the randomised table, the rliable
    statistics (nominal and randomised suites; profiles.png, aggregates.png in ``out``) and the
    event table. Returns (markdown, numbers for results.json)."""
    from agents.bench import events, registry, tables
    from riser_gym import scenarios as sc

    label = label or registry.label
    rand = [s for s in scenarios if sc.is_randomized(s)]
    mismatch = [s for s in scenarios if s in sc.MISMATCH]
    deepwater = [s for s in scenarios if s in sc.REALISTIC_TASK]
    nominal = [s for s in scenarios if s not in rand and s not in mismatch and s not in deepwater]
    md = []
    if rand:
        n = len({int(r["seed"]) for r in rows if r["scenario"] in rand})
        md.append(
            f"\n## Randomised evaluation ({n} seeds from {sc.RANDOMIZED_SEED0}, `randomize=True`)\n\n"
            "Each seed draws T, M, m, EA, c, the current, the disturbance means, u_h and the fault timing "
            "(`riser_gym.scenarios.DEFAULT_RANDOMIZATION`) besides the signs of ω; the seeds are disjoint "
            "from every tuning and training seed. Same cells as above.\n\n"
            + tables.compact_markdown(rows, rand, controllers)
        )
    if deepwater:
        md.append(
            f"\n## Deepwater task (issue 34; reference: station keeping only)\n\n{deepwater_note()}\n"
            + tables.compact_markdown(
                rows, deepwater, controllers, labels={REFERENCE: "station keeping only"}
            )
        )
    suites = {"nominal": nominal, "model mismatch": mismatch, "randomised": rand, DEEPWATER: deepwater}
    numbers = {}
    stats_md, _paths = rliable_section(rows, suites, controllers, label=label, out=out, numbers=numbers)
    sc = episode_scores(rows)
    numbers["scores"] = {f"{k[0]}|{k[1]}|{k[2]}": v for k, v in sc.items()}
    md.append(
        "\n## Aggregate statistics (rliable)\n\n"
        + stats_md
        + (
            "\nFigures: `profiles.png` (performance profiles), `aggregates.png` (IQM and optimality gap).\n"
            if _paths
            else ""
        )
    )
    table = events.event_table(rows, scenarios, controllers, label=label)
    if table:
        md.append("\n## Event metrics\n\n" + events.definitions_markdown() + "\n\n" + table)
    return "".join(md), numbers
