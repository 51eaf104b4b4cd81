"""Issue #16: the normalised score, the rliable aggregates, the event metrics and the randomised
suite's seeds. Synthetic rows and trajectories (no episode runs), each test well under a few seconds."""

import json
import math
from pathlib import Path

import numpy as np
import pytest

from agents.bench import benchmark as bm
from agents.bench import events, statistics

ROOT = Path(__file__).resolve().parents[1]


def row(controller, scenario, seed, rms_f, rms_g, terminated=False, **kw):
    return dict(
        controller=controller,
        scenario=scenario,
        seed=seed,
        rms_f=rms_f,
        rms_g=rms_g,
        terminated=terminated,
        **kw,
    )


# ---- the score ----------------------------------------------------------------------------------


def test_score_definition():
    assert statistics.normalized_score(1.0, 1.0, 2.0, 2.0) == pytest.approx(0.5)
    assert statistics.normalized_score(0.5, 1.5, 1.0, 3.0) == pytest.approx(0.5)  # per direction, mean
    assert statistics.normalized_score(2.0, 2.0, 2.0, 2.0) == 0.0  # ZeroControl's level
    assert statistics.normalized_score(0.0, 0.0, 2.0, 2.0) == 1.0
    assert statistics.normalized_score(10.0, 10.0, 1.0, 1.0) == -1.0  # clipped
    assert statistics.normalized_score(0.1, 0.1, 1.0, 1.0, terminated=True) == -1.0
    assert statistics.normalized_score(np.nan, np.nan, 1.0, 1.0) == -1.0  # failed before t0
    assert math.isnan(statistics.normalized_score(1.0, 1.0, np.nan, 1.0))


def test_scores_pair_with_zero_on_the_same_seed():
    rows = [
        row("zero", "a", 0, 2.0, 2.0),
        row("zero", "a", 1, 4.0, 4.0),
        row("ftc", "a", 0, 1.0, 1.0),
        row("ftc", "a", 1, 1.0, 1.0),
        row("ftc", "b", 0, 1.0, 1.0),
    ]
    sc = statistics.episode_scores(rows)
    assert sc["a", "ftc", 0] == pytest.approx(0.5) and sc["a", "ftc", 1] == pytest.approx(0.75)
    assert ("b", "ftc", 0) not in sc  # no ZeroControl episode there
    m = statistics.score_matrices(rows, ["a"], ["zero", "ftc"])
    assert m["ftc"].shape == (2, 1) and np.allclose(m["zero"], 0)
    assert statistics.score_matrices(rows, ["a", "b"], ["ftc"]) == {}  # incomplete: left out


# ---- rliable ------------------------------------------------------------------------------------


def synthetic_rows(n_seeds=6, scenarios=("a", "b", "c")):
    rng = np.random.default_rng(0)
    rows = []
    for sc in scenarios:
        for k in range(n_seeds):
            rows.append(row("zero", sc, k, 2.0, 2.0))
            rows.append(row("ftc", sc, k, *(2.0 * (1 - 0.5 + 0.05 * rng.standard_normal(2)))))
            rows.append(row("good", sc, k, *(2.0 * (1 - 0.8 + 0.05 * rng.standard_normal(2)))))
    return rows


def test_rliable_aggregates_and_improvement():
    pytest.importorskip("rliable")
    if not statistics.have_rliable():
        pytest.skip(statistics.rliable_problem())
    from scipy import stats

    rows = synthetic_rows()
    mats = statistics.score_matrices(rows, ["a", "b", "c"], ["ftc", "good"])
    agg = statistics.aggregates(mats, reps=300)
    for c, m in mats.items():
        p, lo, hi = agg[c]["iqm"]
        assert p == pytest.approx(stats.trim_mean(m, 0.25, axis=None)) and lo <= p <= hi
        og, lo, hi = agg[c]["og"]
        assert og == pytest.approx(1 - np.mean(np.minimum(m, 1))) and lo <= og <= hi
    assert agg["good"]["iqm"][0] == pytest.approx(0.8, abs=0.05)
    assert agg == statistics.aggregates(mats, reps=300)  # seeded: reproducible
    alone = statistics.aggregates({"good": mats["good"]}, reps=300)
    assert alone["good"] == agg["good"]  # a controller's interval does not depend on the others
    other = statistics.aggregates({"good": mats["good"]}, reps=300, seed=1)
    assert other["good"]["iqm"][1:] != agg["good"]["iqm"][1:]  # the seed does reach the bootstrap
    poi = statistics.improvement(mats, over="ftc", reps=100)
    assert set(poi) == {"good"} and poi["good"][0] == pytest.approx(1.0)
    mid = mats["ftc"] + 0.1 * np.sin(np.arange(mats["ftc"].size)).reshape(mats["ftc"].shape)
    mid_alone = statistics.improvement({"ftc": mats["ftc"], "mid": mid}, over="ftc", reps=100)["mid"]
    assert 0 < mid_alone[1] < mid_alone[0] < mid_alone[2] < 1  # a real interval, not a degenerate one
    mats_more = {**mats, "mid": mid, "worse": mats["good"] - 0.5}
    assert statistics.improvement(mats_more, over="ftc", reps=100)["mid"] == mid_alone
    prof, cis = statistics.profiles(mats_more, reps=50)
    prof1, cis1 = statistics.profiles({"good": mats["good"]}, reps=50)
    assert np.array_equal(cis["good"], cis1["good"]) and np.array_equal(prof["good"], prof1["good"])
    md, numbers = statistics.report_sections(
        rows + [row("zero", "a~rand", 0, 1.0, 1.0)], ["a", "b", "c"], ["zero", "ftc", "good"], label=str
    )
    assert "IQM" in md and "| good |" in md and "nominal" in numbers


@pytest.mark.parametrize("runs_x, runs_y", [(6, 6), (7, 5)])
def test_vectorised_bootstrap_equals_rliables_get_interval_estimates(runs_x, runs_y):
    """Each statistic of agents.bench.bootstrap gives rliable's point and interval bit for bit, on
    scores with ties and equal columns (the Mann-Whitney tie rule and rliable's 0.5 rule)."""
    pytest.importorskip("rliable")
    if not statistics.have_rliable():
        pytest.skip(statistics.rliable_problem())
    from rliable import library as rly
    from rliable import metrics

    from agents.bench import bootstrap

    rng = np.random.default_rng(3)
    x = np.round(rng.uniform(-1, 1, (runs_x, 5)), 1)  # rounded: many ties
    y = np.round(rng.uniform(-1, 1, (runs_y, 5)), 1)
    if runs_x == runs_y:
        y[:, 2] = x[:, 2]

    def iqm_og(m):
        return np.array([metrics.aggregate_iqm(m), metrics.aggregate_optimality_gap(m, gamma=1.0)])

    taus = np.linspace(-1, 1, 11)
    cases = [
        (x, iqm_og, bootstrap.iqm_and_gap),
        ((x, y), metrics.probability_of_improvement, bootstrap.improvement_probability),
        (x, lambda m: rly.score_distributions(m, taus), bootstrap.score_distribution(taus)),
    ]
    for scores, theirs, ours in cases:
        np.random.seed(11)
        p_ref, ci_ref = rly.get_interval_estimates({"c": scores}, theirs, reps=200)
        np.random.seed(11)
        p, ci = bootstrap.interval_estimates(scores, ours, reps=200)
        assert np.array_equal(np.ravel(p_ref["c"]), p) and np.array_equal(
            np.reshape(ci_ref["c"], ci.shape), ci
        )
        assert ci[1].max() > ci[0].min()  # a real interval


def test_a_scenario_where_zero_control_fails_is_left_out_and_named():
    pytest.importorskip("rliable")
    if not statistics.have_rliable():
        pytest.skip(statistics.rliable_problem())
    rows = synthetic_rows()
    for k in range(6):  # scenario "d": no control terminates, the controllers survive
        rows.append(row("zero", "d", k, float("nan"), float("nan"), terminated=True))
        rows.append(row("ftc", "d", k, 20.0, 20.0))
        rows.append(row("good", "d", k, 10.0, 10.0))
    assert statistics.scored_scenarios(rows, ["a", "d", "b"]) == (["a", "b"], ["d"])
    md, _ = statistics.rliable_section(rows, {"nominal": ["a", "b", "c", "d"]}, ["zero", "ftc", "good"])
    assert (
        "Left out: d (ZeroControl, the score's reference, has no RMS" in md and "3 scenarios x 6 seeds" in md
    )
    assert "Not scored" not in md  # both controllers keep their rows on a, b and c


def test_rliable_section_without_zero_or_rliable(monkeypatch):
    md, paths = statistics.rliable_section(synthetic_rows(), {"nominal": ["a"]}, ["ftc", "good"])
    assert "skipped" in md and paths == []
    monkeypatch.setattr(statistics, "rliable_problem", lambda: "the `rliable` package is not installed")
    md, paths = statistics.rliable_section(synthetic_rows(), {"nominal": ["a"]}, ["zero", "ftc"])
    assert md.startswith("Aggregate statistics skipped: the `rliable` package") and paths == []


# ---- event metrics ------------------------------------------------------------------------------


class Traj:
    """The fields event_metrics reads: t, x (n, 3, nodes), control_period, terminated."""

    def __init__(self, t, f, g=None, terminated=False):
        self.t = np.asarray(t, float)
        self.x = np.zeros((len(t), 3, 2))
        self.x[:, 0, -1] = f
        self.x[:, 1, -1] = 0.0 if g is None else g
        self.control_period = float(t[1] - t[0])
        self.terminated = terminated


def test_event_peak_and_recovery_by_hand():
    dt = 0.5
    t = np.arange(1, 401) * dt  # 0.5 .. 200 s
    f = np.ones_like(t)  # pre-event level L = 1 m
    hit = (t >= 100) & (t < 115)
    f[hit] = 3.0  # 15 s at 3 m, peak 4 m at t = 101
    f[t == 101.0] = 4.0
    m = events.event_metrics(Traj(t, f), [100.0])
    assert m["event_t"] == 100.0 and m["event_n"] == 1
    assert m["event_pre_rms"] == pytest.approx(1.0)
    assert m["event_peak"] == pytest.approx(4.0)
    # RMS over [100 + tau, 110 + tau) <= 1.2: a window of 20 samples with k samples at 3 m (the one
    # at 101 s out of it) and 20 - k at 1 m: (9k + 20 - k) / 20 <= 1.44 -> k <= 1.1 -> k = 1: the
    # window starts at the last 3 m sample, 114.5 s -> tau = 14.5 s
    assert m["event_recovery_s"] == pytest.approx(14.5)
    # the transverse magnitude: the same in g
    assert events.event_metrics(Traj(t, 0 * f, g=f), [100.0]) == m


def test_event_not_recovered_and_no_event():
    dt = 0.5
    t = np.arange(1, 401) * dt
    f = np.where(t < 100, 1.0, 2.0)  # a new, higher level
    m = events.event_metrics(Traj(t, f), [100.0])
    assert m["event_peak"] == 2.0 and math.isnan(m["event_recovery_s"])
    m = events.event_metrics(Traj(t, np.ones_like(t), terminated=True), [100.0])
    assert math.isnan(m["event_recovery_s"])  # terminated: not recovered
    m = events.event_metrics(Traj(t, np.ones_like(t)), [])
    assert m["event_n"] == 0 and math.isnan(m["event_peak"]) and set(m) == set(events.COLUMNS)
    # several onsets: the worst of them
    f = np.ones_like(t)
    f[(t >= 100) & (t < 103)] = 2.0
    f[(t >= 120) & (t < 130)] = 5.0
    m = events.event_metrics(Traj(t, f), [100.0, 120.0])
    # second onset: L^2 = (37 + 3 * 4) / 40 s = 1.225; a window with k samples at 5 m:
    # (25k + 20 - k) / 20 <= 1.44 * 1.225 -> k = 0 -> it starts at 130 s: tau = 10 s (the first: 3 s)
    assert m["event_n"] == 2 and m["event_peak"] == 5.0 and m["event_recovery_s"] == pytest.approx(10.0)


def test_event_times_from_the_scenarios():
    from riser_gym.scenarios import SCENARIOS

    assert events.scenario_onsets("paper") == []  # u_h = 0.7 from t = 0 is no event
    assert events.scenario_onsets("sign_flip") == [SCENARIOS["sign_flip"].overrides["omega_flip_time"]]
    assert events.scenario_onsets("stuck_actuator") == [50.0]
    s = SCENARIOS["intermittent_fault"].overrides["u_h_schedule"]
    assert events.scenario_onsets("intermittent_fault") == [100.0 + k * s.period for k in range(5)]
    assert events.scenario_onsets("heldout_T+20%") == []
    # a shifted schedule (a drawn fault delay) moves the onsets
    from riser_gym.params import ActuatorParams, FaultSchedule

    act = ActuatorParams(
        u_h=(0.0, 0.7, 0.7),
        u_h_schedule=(
            FaultSchedule.onset(63.5),
            FaultSchedule(windows=((12.0, math.inf),)),
            FaultSchedule(windows=((12.0, math.inf),)),
        ),
    )
    assert events.event_onsets(act, 200.0, 100.0) == [63.5]  # 12 s: fewer than 40 s before it


# ---- the randomised suite -----------------------------------------------------------------------


def used_seeds() -> list[range]:
    """Every seed range tuning and training use: baselines/tune.py, agents/training/train.py (seed + step,
    eval seed + 10000) and the sign estimator (agents/policy/sign_lift.py), from the shipped configs."""
    from baselines.tune import TUNING_SEEDS

    used = [range(min(TUNING_SEEDS), max(TUNING_SEEDS) + 1)]
    for p in (ROOT / "agents" / "models").glob("*/config.json"):
        cfg = json.loads(p.read_text())
        seed, n_envs = int(cfg.get("seed", 0)), int(cfg.get("n_envs", 1))
        if "history" in cfg:  # the sign estimator: seed + 1000 * iteration, n_envs each
            used.append(range(seed, seed + 1000 * len(cfg["history"]) + n_envs))
        else:  # training: seed + steps done (a resume) + env index; eval: seed + 10000
            used.append(range(seed, seed + int(cfg.get("timesteps", 0)) + n_envs + 1))
            used.append(range(seed + 10_000, seed + 10_001))
    return used


def test_randomized_suite_seeds_disjoint():
    rand = [k for k in bm.SCENARIO_SUITE if bm.is_randomized(k)]
    assert rand and all(bm.SCENARIO_SUITE[k]["randomize"] is True for k in rand)
    assert {k.removesuffix(bm.RANDOMIZED) for k in rand} <= set(bm.SCENARIO_SUITE)
    seeds = bm.suite_seeds(rand[0], 100)
    assert seeds[0] == bm.RANDOMIZED_SEED0 and bm.suite_seeds("paper", 3) == [0, 1, 2]
    for r in used_seeds():
        assert not set(seeds) & set(r), r
    nominal = set(bm.suite_seeds("paper", 100))
    assert not nominal & set(seeds)


def test_the_deepwater_task_is_its_own_suite_with_station_keeping_as_the_reference():
    from riser_gym.scenarios import REALISTIC_TASK

    scen = list(REALISTIC_TASK[:2])
    rows = [
        row(c, s, k, rms, rms, rms_h=0.1)
        for s in scen
        for k in range(4)
        for c, rms in (("zero", 2.0), ("ftc", 3.0 + 0.1 * k), ("pd", 1.0 + 0.1 * k))
    ]
    rows += [row(c, "paper", k, 1.0, 1.0, rms_h=0.1) for k in range(4) for c in ("zero", "ftc", "pd")]
    assert statistics.reference_label(scen[0]) == "station keeping only"
    assert statistics.reference_label("paper") == "ZeroControl"
    md, numbers = statistics.report_sections(rows, ["paper", *scen], ["zero", "ftc", "pd"], label=str)
    assert "## Deepwater task (issue 34; reference: station keeping only)" in md
    assert "| scenario | station keeping only | AdaptiveFTC (tuned) | BoundaryPD |" in md
    sc = numbers["scores"]
    assert sc[f"{scen[0]}|pd|0"] == pytest.approx(0.5) and sc[f"{scen[1]}|ftc|0"] == pytest.approx(-0.5)
    if statistics.have_rliable():  # its own suite, not mixed into the paper's nominal one
        assert set(numbers) >= {"nominal", statistics.DEEPWATER}
        assert "**deepwater task** (2 scenarios x 4 seeds" in md and "station keeping only" in md
        agg = numbers[statistics.DEEPWATER]["aggregates"]
        assert agg["pd"]["iqm"][0] == pytest.approx(0.425) and agg["ftc"]["iqm"][0] < 0
        assert numbers["nominal"]["aggregates"]["pd"]["iqm"][0] == pytest.approx(0.0)
