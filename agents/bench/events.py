"""Event metrics of one episode: how a controller rides out a sign flip or a fault onset.

The event onsets come from the episode's own actuator parameters (``omega_flip_time`` and the
fault schedules of :class:`riser_gym.params.ActuatorParams`: the scenario's values, shifted by the
drawn fault delay when ``randomize=True``), never from a list of times written here.

Definitions (also written into ``summary.md`` by :func:`definitions_markdown`):

* r(t) is the transverse top displacement sqrt(f(l, t)^2 + g(l, t)^2) [m] (the vessel's offset).
* Event onsets t_e: a sign flip of omega (any direction), the start of a fault window (a loss of
  effectiveness with u_h < 1 or a bias u_f != 0) with t_e > 0, and, for an intermittent
  (periodic) fault, every switch-on at or after the steady-state start t0 of the episode's RMS
  metrics (min(100 s, episode / 2)). An onset counts only if the 40 s before it lie in the episode
  (t_e >= 40 s) and the episode reaches it; so a fault active from t = 0 (the paper's u_h = 0.7,
  or shifted by a drawn delay of at most 20 s) is no event.
* Pre-event level L = RMS of r over [t_e - 40 s, t_e) (40 s: one beat of the uncontrolled
  response, whose 10 s RMS swings between about 1.2 and 5.5 m).
* Horizon of an event: [t_e, next onset) or to the end of the episode.
* Peak = max r over the horizon [m].
* Recovery time = the smallest tau >= 0 (counted from the first sample at or after t_e, on the
  sample grid) such that the RMS of r over [t_e + tau, t_e + tau + 10 s) is at most 1.2 L, with that 10 s window inside the horizon;
  nan ("not recovered") if there is none (or the episode terminated first).
* Per episode (several onsets: an intermittent fault): ``event_t`` the first onset, ``event_n``
  the number of onsets, ``event_pre_rms`` L of the first onset, ``event_peak`` the largest peak,
  ``event_recovery_s`` the longest recovery time (nan if any onset did not recover). An episode
  without events has event_n = 0 and nan elsewhere.
"""

from __future__ import annotations

import math

import numpy as np

from riser_gym.metrics import rms_start

#: seconds before the event whose RMS is the pre-event level
PRE_WINDOW = 40.0  # covers a beat of the uncontrolled response (~35-40 s) and two intermittent cycles
#: the recovery band: this factor times the pre-event RMS
BAND = 1.2
#: the recovered state must hold (as an RMS) over this long [s]
HOLD = 10.0
#: the per-episode columns :func:`event_metrics` returns (episodes.csv)
COLUMNS = ("event_t", "event_n", "event_pre_rms", "event_peak", "event_recovery_s")


def event_onsets(act, t_end: float, t_steady: float) -> list[float]:
    """Sorted onset times [s] in ``act`` (an :class:`~riser_gym.params.ActuatorParams`) for an
    episode of ``t_end`` seconds whose RMS metrics start at ``t_steady`` (see the module doc)."""
    times = []
    for d in range(3):
        tf = float(act.omega_flip_time[d])
        if math.isfinite(tf) and tf > 0:
            times.append(tf)
        for sched, active in (
            (act.u_h_schedule[d], float(act.u_h[d]) < 1.0),
            (act.u_f_schedule[d], float(act.u_f[d]) != 0.0),
        ):
            if not active:
                continue
            times += [float(a) for a, _ in sched.windows if a > 0]
            if sched.period > 0:
                k = max(0, math.ceil((t_steady - sched.start) / sched.period - 1e-9))
                while (a := sched.start + k * sched.period) < t_end and k < 100_000:
                    if a > 0:
                        times.append(float(a))
                    k += 1
    out = []
    for t in sorted(times):
        if PRE_WINDOW - 1e-9 <= t < t_end and not (out and abs(t - out[-1]) < 1e-9):
            out.append(t)
    return out


def scenario_onsets(scenario: str, episode_seconds: float = 200.0) -> list[float]:
    """The onsets of a benchmark scenario's nominal parameters (``SCENARIO_SUITE`` name; a
    randomised one's delay not drawn)."""
    from riser_gym.scenarios import BENCHMARK_SUITE as SCENARIO_SUITE
    from riser_gym.scenarios import build_config

    kw = {k: v for k, v in SCENARIO_SUITE[scenario].items() if k not in ("randomize",)}
    act = build_config(**kw, episode_seconds=episode_seconds).actuators
    return event_onsets(act, episode_seconds, rms_start(episode_seconds))


def top_transverse(traj) -> np.ndarray:
    """r(t) = sqrt(f(l, t)^2 + g(l, t)^2) [m] of a trajectory."""
    return np.hypot(traj.x[:, 0, -1], traj.x[:, 1, -1])


def event_response(t, r, t_e: float, t_next: float, dt: float) -> tuple[float, float, float]:
    """(pre-event RMS L, peak, recovery time) of one event at ``t_e`` with horizon ending at
    ``t_next``; samples ``r`` at times ``t`` (spacing ``dt``)."""
    t, r = np.asarray(t, float), np.asarray(r, float)
    eps = 1e-9 * max(1.0, abs(t_e))
    pre = (t >= t_e - PRE_WINDOW - eps) & (t < t_e - eps)
    level = float(np.sqrt(np.mean(r[pre] ** 2))) if pre.any() else float("nan")
    post = np.flatnonzero((t >= t_e - eps) & (t < t_next - eps))
    if len(post) == 0:
        return level, float("nan"), float("nan")
    peak = float(r[post].max())
    n = max(1, int(round(HOLD / dt)))
    seg = r[post[0] : post[-1] + 1] ** 2
    if len(seg) < n or not np.isfinite(level):
        return level, peak, float("nan")
    c = np.concatenate([[0.0], np.cumsum(seg)])
    win_rms = np.sqrt((c[n:] - c[:-n]) / n)  # window starting at each sample of the horizon
    ok = np.flatnonzero(win_rms <= BAND * level * (1 + 1e-12))
    rec = float(t[post[0] + ok[0]] - t[post[0]]) if len(ok) else float("nan")  # from the first sample >= t_e
    return level, peak, rec


def event_metrics(traj, onsets) -> dict:
    """The per-episode event columns (:data:`COLUMNS`) of a trajectory and its onset times."""
    nan = float("nan")
    out = {"event_t": nan, "event_n": 0, "event_pre_rms": nan, "event_peak": nan, "event_recovery_s": nan}
    if len(traj.t) == 0:
        return out
    dt = float(np.median(np.diff(traj.t))) if len(traj.t) > 1 else float(traj.control_period)
    t_last = float(traj.t[-1])
    onsets = [float(x) for x in onsets if x <= t_last]
    if not onsets:
        return out
    r = top_transverse(traj)
    end = t_last + 0.5 * dt
    peaks, recs, levels = [], [], []
    for i, te in enumerate(onsets):
        t_next = onsets[i + 1] if i + 1 < len(onsets) else end
        level, peak, rec = event_response(traj.t, r, te, t_next, dt)
        if traj.terminated and i + 1 == len(onsets):
            rec = nan  # the episode ended beyond the safety bound: not recovered
        levels.append(level)
        peaks.append(peak)
        recs.append(rec)
    out.update(
        event_t=onsets[0],
        event_n=len(onsets),
        event_pre_rms=levels[0],
        event_peak=float(np.nanmax(peaks)) if np.isfinite(peaks).any() else nan,
        event_recovery_s=nan if not np.all(np.isfinite(recs)) else float(max(recs)),
    )
    return out


def episode_event_metrics(traj, env, scenario_kwargs: dict, episode_seconds: float) -> dict:
    """:func:`event_metrics` with the onsets of the episode that ``env`` just ran (its drawn
    actuator parameters; the scenario's nominal ones if the env does not expose them)."""
    act = None
    params = getattr(env.unwrapped, "episode_params", None)
    if isinstance(params, dict):
        act = params.get("actuators")
    if act is None:
        from riser_gym.scenarios import build_config

        kw = {k: v for k, v in scenario_kwargs.items() if k not in ("include_action", "randomize")}
        act = build_config(**kw).actuators
    return event_metrics(traj, event_onsets(act, episode_seconds, rms_start(episode_seconds)))


# ---- summary.md ---------------------------------------------------------------------------------


def definitions_markdown() -> str:
    return (
        f"r(t) = sqrt(f(l,t)² + g(l,t)²), the transverse top displacement. Event onsets t_e from the "
        "episode's parameters: the sign flip of ω, the start of a fault window (u_h < 1 or u_f ≠ 0) "
        "after t = 0, and every switch-on of an intermittent fault from t0 = min(100 s, episode/2) "
        f"on; an onset needs the {PRE_WINDOW:g} s before it in the episode. Pre-event level L = RMS "
        f"of r over [t_e − {PRE_WINDOW:g} s, t_e). Peak = max r from t_e to the next onset (or the "
        f"end). Recovery = the first τ ≥ 0 with RMS of r over [t_e + τ, t_e + τ + {HOLD:g} s) ≤ "
        f"{BAND:g} L, inside that horizon; none = not recovered. Several onsets in one episode: "
        "the largest peak and the longest recovery. Worst seed: the episode with the largest peak. "
        "ZeroControl's rows show the uncontrolled variation alone (an event does not change its zero "
        'command): its beat of about 35-40 s can leave it "not recovered" within a 20 s intermittent cycle.'
    )


def _fmt(v, d=3):
    return "n/a" if v is None or not np.isfinite(v) else f"{v:.{d}g}"


def event_table(rows: list[dict], scenarios, controllers, label=lambda c: c) -> str:
    """Markdown: per (scenario with events, controller) the onsets, mean L, mean and max peak,
    mean recovery (over the recovered episodes) and how many did not recover, and the worst seed."""
    lines = [
        "| scenario | controller | onsets [s] | pre-event RMS L [m] | peak [m] (mean / max) | "
        "recovery [s] (mean of recovered) | not recovered | worst seed: peak [m], recovery [s] |",
        "|---|---|---|---|---|---|---|---|",
    ]
    any_row = False
    for sc in scenarios:
        for c in controllers:
            rs = [
                r
                for r in rows
                if r["scenario"] == sc and r["controller"] == c and float(r.get("event_n", 0) or 0) > 0
            ]
            if not rs:
                continue
            any_row = True
            ts = sorted(float(r["event_t"]) for r in rs)
            ns = sorted({int(float(r["event_n"])) for r in rs})
            onset = f"{ts[0]:.4g}" if ts[-1] - ts[0] < 1e-6 else f"{ts[0]:.4g}–{ts[-1]:.4g} (drawn)"
            if ns != [1]:
                onset += f", {ns[0]}" + (f"–{ns[-1]}" if len(ns) > 1 else "") + " onsets"
            pk = np.array([float(r["event_peak"]) for r in rs])
            rec = np.array([float(r["event_recovery_s"]) for r in rs])
            lev = np.array([float(r["event_pre_rms"]) for r in rs])
            fin = np.isfinite(pk)
            worst = rs[int(np.nanargmax(np.where(fin, pk, -np.inf)))] if fin.any() else rs[0]
            wrec = float(worst["event_recovery_s"])
            lines.append(
                f"| {sc} | {label(c)} | {onset} | {_fmt(np.nanmean(lev) if np.isfinite(lev).any() else np.nan)} | "
                f"{_fmt(np.nanmean(pk) if fin.any() else np.nan)} / {_fmt(np.nanmax(pk) if fin.any() else np.nan)} | "
                f"{_fmt(np.mean(rec[np.isfinite(rec)]) if np.isfinite(rec).any() else np.nan)} | "
                f"{int(np.sum(~np.isfinite(rec)))}/{len(rs)} | seed {int(worst['seed'])}: "
                f"{_fmt(float(worst['event_peak']))}, {_fmt(wrec) if np.isfinite(wrec) else 'not recovered'} |"
            )
    return "\n".join(lines) + "\n" if any_row else ""
