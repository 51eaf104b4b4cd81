"""Benchmark every controller over a scenario suite and several seeds.

Controllers: ZeroControl, BoundaryPD, AdaptiveFTC ("tuned"), the shipped PPO and SAC agents
(trained on the paper scenario, control direction drawn per episode), the known-direction PPO and
SAC lifted to any direction by a learned sign estimator (``ppo_sign``, ``sac_sign``,
agents/sign_adaptive.py) and, as an ablation, that PPO agent alone (trained with omega = +1).
Scenarios: the named fault scenarios plus held-out physics (T and M shifted by +-20 % on the
paper scenario; no model was trained on them). Seeds draw the unknown control direction (and
nothing else: the scenarios are deterministic otherwise). Outputs in ``--out``:
``episodes.csv``, ``results.json``, ``summary.md`` (mean and 95 % t-interval), ``bars.png``
(per-scenario bars) and ``timeseries_<scenario>.png`` (controllers overlaid, seed 0).

    riser-gym benchmark                 # full suite, 5 seeds, shipped models
    riser-gym benchmark --quick         # CI: 2 scenarios, 1 seed, 30 s episodes
"""

from __future__ import annotations

import csv
import json
import math
import os
import time
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from pathlib import Path

import numpy as np

SCENARIO_SUITE = {
    "paper": dict(scenario="paper"),
    "sign_flip": dict(scenario="sign_flip"),
    "intermittent_fault": dict(scenario="intermittent_fault"),
    "stuck_actuator": dict(scenario="stuck_actuator"),
    "coarse_quantizer": dict(scenario="coarse_quantizer"),
    "tight_saturation": dict(scenario="tight_saturation"),
    "strong_current": dict(scenario="strong_current"),
    "heldout_T+20%": dict(scenario="paper", T=2.75e8 * 1.2),
    "heldout_T-20%": dict(scenario="paper", T=2.75e8 * 0.8),
    "heldout_M+20%": dict(scenario="paper", M=9.6e6 * 1.2),
    "heldout_M-20%": dict(scenario="paper", M=9.6e6 * 0.8),
}
CONTROLLERS = ("zero", "pd", "ftc", "ppo", "sac", "ppo_sign", "sac_sign", "ppo_known")
LABELS = {"zero": "ZeroControl", "pd": "BoundaryPD", "ftc": "AdaptiveFTC (tuned)", "ppo": "PPO", "sac": "SAC",
          "ppo_sign": "PPO + learned sign estimator", "sac_sign": "SAC + learned sign estimator",
          "ppo_known": "PPO, omega=+1 known (ablation)"}
METRICS = ("rms_f", "rms_g", "rms_h", "vib_rms_f", "peak_top_after_t0", "settling_time", "control_energy",
           "peak_u_over_uM", "saturation_fraction", "quantizer_events_per_s", "return", "terminated")


@dataclass(frozen=True)
class Job:
    controller: str
    scenario: str
    seed: int
    episode_seconds: float
    record_every: int = 1


def _make_policy(name: str, env):
    from agents.policies import is_agent, load_agent
    from baselines.controllers import make_controller

    return load_agent(name) if is_agent(name) else make_controller(name, env)


_POLICIES: dict = {}


def run_job(job: Job) -> tuple[dict, object]:
    import gymnasium as gym

    import riser_gym  # noqa: F401
    from riser_gym.metrics import episode_metrics, rollout

    kw = dict(SCENARIO_SUITE[job.scenario], include_action=True, episode_seconds=job.episode_seconds)
    env = gym.make("RiserVessel-v0", **kw)
    from agents.policies import is_agent

    key = job.controller
    if key not in _POLICIES or not is_agent(key):  # agents load once per process; baselines per job
        _POLICIES[key] = _make_policy(job.controller, env)
    policy = _POLICIES[key]
    if hasattr(policy, "plant"):
        # a baseline is designed on the nominal plant: held-out physics stays unknown to it
        from baselines.controllers import PlantInfo

        nominal = {k: v for k, v in kw.items() if k not in ("T", "M")}
        policy.plant = PlantInfo.from_env(gym.make("RiserVessel-v0", **nominal))
    t0 = time.perf_counter()
    traj = rollout(policy, env, seed=job.seed, record_every=job.record_every)
    m = episode_metrics(traj, t0=min(100.0, job.episode_seconds / 2))
    m.update(controller=job.controller, scenario=job.scenario, seed=job.seed,
             omega=traj.omega.tolist(), wall_s=time.perf_counter() - t0)
    env.close()
    keep = traj if job.seed == 0 else None
    return m, keep


def t_interval(x) -> tuple[float, float]:
    """Mean and half-width of the 95 % Student-t interval (nan half-width for one sample)."""
    from scipy import stats

    x = np.asarray([v for v in x if v is not None and np.isfinite(v)], dtype=float)
    if len(x) == 0:
        return float("nan"), float("nan")
    if len(x) == 1:
        return float(x[0]), float("nan")
    half = stats.t.ppf(0.975, len(x) - 1) * x.std(ddof=1) / math.sqrt(len(x))
    return float(x.mean()), float(half)


def summarize(rows: list[dict]) -> dict:
    out = {}
    for r in rows:
        out.setdefault((r["scenario"], r["controller"]), []).append(r)
    summary = {}
    for (scen, ctrl), rs in out.items():
        s = {"n": len(rs)}
        for k in METRICS:
            vals = [float(r[k]) for r in rs]
            s[k] = t_interval(vals)
        s["diverged"] = sum(bool(r["diverged"]) for r in rs)
        summary[f"{scen}|{ctrl}"] = s
    return summary


def _fmt(m, h, digits=3):
    if not np.isfinite(m):
        return "n/a"
    return f"{m:.{digits}g}" if not np.isfinite(h) else f"{m:.{digits}g} ± {h:.2g}"


def markdown(summary: dict, scenarios, controllers) -> str:
    cols = [("rms_f", "RMS f [m]"), ("rms_g", "RMS g [m]"), ("rms_h", "RMS h [m]"),
            ("vib_rms_f", "vib. RMS f [m]"), ("peak_top_after_t0", "peak top [m]"),
            ("settling_time", "settling [s]"), ("control_energy", "ctrl energy [N² s]"),
            ("peak_u_over_uM", "peak |u|/u_M"), ("saturation_fraction", "sat. frac."),
            ("quantizer_events_per_s", "quant. ev/s"), ("return", "return"),
            ("terminated", "terminated")]
    lines = []
    for scen in scenarios:
        lines.append(f"\n### {scen}\n")
        lines.append("| controller | " + " | ".join(c[1] for c in cols) + " |")
        lines.append("|---" * (len(cols) + 1) + "|")
        for ctrl in controllers:
            s = summary.get(f"{scen}|{ctrl}")
            if s is None:
                continue
            cells = [_fmt(*s[k]) for k, _ in cols]
            lines.append(f"| {LABELS.get(ctrl, ctrl)} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def compact_markdown(rows: list[dict], scenarios, controllers) -> str:
    """Scenario x controller: mean transverse RMS (f, g) over the riser and t >= 100 s [m],
    mean RMS h, and how many episodes terminated (their RMS counts only if they reached 100 s)."""
    head = "| scenario | " + " | ".join(LABELS.get(c, c) for c in controllers) + " |"
    lines = [head, "|---" * (len(controllers) + 1) + "|"]
    for scen in scenarios:
        cells = []
        for c in controllers:
            rs = [r for r in rows if r["scenario"] == scen and r["controller"] == c]
            fg = [0.5 * (r["rms_f"] + r["rms_g"]) for r in rs if np.isfinite(r["rms_f"])]
            hh = [r["rms_h"] for r in rs if np.isfinite(r["rms_h"])]
            term = sum(bool(r["terminated"]) for r in rs)
            txt = (f"{np.mean(fg):.2f} / {np.mean(hh):.2f}" if fg else "-") + (f" ({term}/{len(rs)} failed)" if term else "")
            cells.append(txt)
        lines.append(f"| {scen} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def plot_bars(summary, scenarios, controllers, path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(2, 1, figsize=(max(8, 1.1 * len(scenarios)), 7), sharex=True)
    w = 0.8 / len(controllers)
    x = np.arange(len(scenarios))
    for ax, key, label in ((axes[0], "rms_f", "RMS deflection f over riser, t >= 100 s [m]"),
                           (axes[1], "rms_h", "RMS deflection h over riser, t >= 100 s [m]")):
        for i, c in enumerate(controllers):
            vals = [summary.get(f"{s}|{c}", {}).get(key, (np.nan, np.nan)) for s in scenarios]
            m = np.array([v[0] for v in vals])
            e = np.array([v[1] for v in vals])
            ax.bar(x + (i - len(controllers) / 2 + 0.5) * w, m, w, yerr=np.nan_to_num(e), capsize=2,
                   label=LABELS.get(c, c))
        ax.set_ylabel(label, fontsize=8)
        ax.set_yscale("log")
    fig.legend(*axes[0].get_legend_handles_labels(), loc="upper center", ncol=4, fontsize=8)
    axes[1].set_xticks(x, scenarios, rotation=30, ha="right", fontsize=8)
    fig.tight_layout(rect=(0, 0, 1, 0.92))
    fig.savefig(path, dpi=110)
    plt.close(fig)


def plot_timeseries(trajs: dict, scenario: str, path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(3, 1, figsize=(9, 7), sharex=True)
    for ctrl, tr in trajs.items():
        axes[0].plot(tr.t, tr.x[:, 0, -1], lw=0.8, label=LABELS.get(ctrl, ctrl))
        axes[1].plot(tr.t, tr.x[:, 2, -1], lw=0.8)
        axes[2].plot(tr.t, tr.u_applied[:, 0] / 1e6, lw=0.6)
    any_tr = next(iter(trajs.values()))
    axes[2].axhline(any_tr.u_M[0] / 1e6, color="k", ls="--", lw=0.7)
    axes[2].axhline(-any_tr.u_M[0] / 1e6, color="k", ls="--", lw=0.7)
    axes[0].set_ylabel("f_l [m]")
    axes[1].set_ylabel("h_l [m]")
    axes[2].set_ylabel("applied u_f [MN]")
    axes[2].set_xlabel("t [s]")
    axes[0].legend(fontsize=7, ncol=3)
    axes[0].set_title(f"{scenario}, seed 0 (omega = {any_tr.omega.tolist()})")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def benchmark(out: str | Path = "benchmark_results", controllers=CONTROLLERS, scenarios=None,
              seeds: int = 5, episode_seconds: float = 200.0, workers: int | None = None,
              quick: bool = False, progress: bool = True) -> dict:
    """Run the suite; write CSV, JSON, Markdown and plots; return the summary."""
    from tqdm import tqdm

    if quick:
        scenarios = scenarios or ["paper", "heldout_T+20%"]
        seeds, episode_seconds = 1, min(episode_seconds, 30.0)
    scenarios = list(scenarios or SCENARIO_SUITE)
    for s in scenarios:
        if s not in SCENARIO_SUITE:
            raise ValueError(f"scenario {s!r} is unknown; allowed: {sorted(SCENARIO_SUITE)}")
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    jobs = [Job(c, s, seed, episode_seconds) for s in scenarios for c in controllers for seed in range(seeds)]
    workers = workers or min(2, os.cpu_count() or 1)
    rows, trajs = [], {}
    t0 = time.time()
    bar = tqdm(total=len(jobs), desc="benchmark", disable=not progress)
    if workers > 1:
        with ProcessPoolExecutor(workers) as ex:
            for job, (m, tr) in zip(jobs, ex.map(run_job, jobs)):
                rows.append(m)
                if tr is not None:
                    trajs.setdefault(job.scenario, {})[job.controller] = tr
                bar.update()
    else:
        for job in jobs:
            m, tr = run_job(job)
            rows.append(m)
            if tr is not None:
                trajs.setdefault(job.scenario, {})[job.controller] = tr
            bar.update()
    bar.close()
    summary = summarize(rows)
    fields = ["controller", "scenario", "seed", "omega"] + [k for k in rows[0] if k not in
                                                            ("controller", "scenario", "seed", "omega")]
    with open(out / "episodes.csv", "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=fields)
        w.writeheader()
        for r in rows:
            w.writerow({**r, "omega": " ".join(f"{v:+.0f}" for v in r["omega"])})
    meta = {"controllers": list(controllers), "scenarios": scenarios, "seeds": seeds,
            "episode_seconds": episode_seconds, "wall_s": round(time.time() - t0, 1)}
    (out / "results.json").write_text(json.dumps({"meta": meta, "episodes": rows, "summary": summary},
                                                 indent=1, default=float))
    md = markdown(summary, scenarios, controllers)
    compact = compact_markdown(rows, scenarios, controllers)
    (out / "summary.md").write_text(
        f"# Benchmark ({seeds} seeds, {episode_seconds:g} s episodes)\n\n"
        "RMS deflection over the riser and t >= 100 s, transverse (mean of f and g) / axial h [m]; "
        "failed = terminated beyond the 50 m safety bound (its RMS counts only if it reached 100 s).\n\n"
        + compact + "\nPer scenario: mean ± 95 % t-interval over the seeds.\n" + md)
    plot_bars(summary, scenarios, controllers, out / "bars.png")
    for scen in scenarios[:2] if quick else ("paper", "sign_flip", "intermittent_fault"):
        if scen in trajs:
            plot_timeseries(trajs[scen], scen, out / f"timeseries_{scen}.png")
    return summary
