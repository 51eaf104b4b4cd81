"""The figures (issue #13 item 5): each plotting function writes a PNG; failures and events are drawn."""

import csv

import numpy as np
import pytest

pytest.importorskip("matplotlib")


def _traj(omega=(1.0, 1.0, 1.0), t_end=200.0, terminated=False, n_nodes=5, dt=0.5, amp=1.0):
    from riser_gym.metrics import Trajectory

    t = np.arange(dt, t_end + dt / 2, dt)
    z = np.linspace(0.0, 1000.0, n_nodes)
    x = amp * np.sin(2 * np.pi * t / 37.0)[:, None, None] * (z / z[-1])[None, None, :] * np.ones((1, 3, 1))
    u = 1.5e6 * np.sign(np.sin(7.0 * t))[:, None] * np.ones((1, 3))  # chattering
    return Trajectory(
        t=t,
        u_desired=u,
        x=x,
        u_command=u,
        u_saturated=u,
        u_quantized=u,
        u_applied=u,
        reward=-np.ones(len(t)),
        events=np.zeros(3, int),
        saturated=np.zeros(3, int),
        z=z,
        u_M=np.full(3, 2e6),
        control_period=dt,
        terminated=terminated,
        diverged=terminated,
        omega=np.asarray(omega),
    )


def _png(path):
    data = path.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 5_000
    return data


def _vlines(fig, gid):
    """x positions of the vertical lines with this gid, over all axes."""
    out = []
    for ax in fig.axes:
        for ln in ax.get_lines():
            if ln.get_gid() == gid:
                xs = np.unique(np.asarray(ln.get_xdata(), float))
                if len(xs) == 1:
                    out.append(float(xs[0]))
    return out


def _texts(fig):
    return [t.get_text() for ax in fig.axes for t in ax.texts] + [
        fig._suptitle.get_text() if fig._suptitle else ""
    ]


def _rows():
    rows = []
    for scen in ("paper", "sign_flip"):
        for c in ("zero", "pd", "ftc"):
            for seed in range(2):
                failed = c == "pd" and (scen == "sign_flip" or seed == 1)
                v = np.nan if failed and scen == "sign_flip" else 0.3 + 0.1 * seed
                rows.append(
                    dict(
                        scenario=scen,
                        controller=c,
                        seed=seed,
                        rms_f=v,
                        rms_g=v,
                        rms_h=2 * v,
                        terminated=failed,
                    )
                )
    return rows


def test_bars_png_and_failed_cells_are_marked(tmp_path):
    import matplotlib.pyplot as plt

    from agents.bench.benchmark import summarize
    from agents.bench.figures import draw_bars, plot_bars
    from agents.bench.tables import METRICS

    rows = _rows()
    for r in rows:
        r.update(
            {k: 0.0 for k in METRICS if k not in r},
            diverged=r["terminated"],
        )
    summary = summarize(rows)
    fig = draw_bars(summary, ["paper", "sign_flip"], ["zero", "pd", "ftc"], rows=rows, seconds=200)
    assert ("sign_flip", "pd", 2, 2) in fig.failed_cells and ("paper", "pd", 1, 2) in fig.failed_cells
    texts = _texts(fig)
    assert sum("failed 2/2" in t for t in texts) == 3  # f, g and h panels
    assert sum("1/2 failed" in t for t in texts) == 3
    # one panel per scenario and direction; the first column names the rows
    assert len(fig.axes) == 6 and [
        fig.panels["paper", k].get_ylabel() for k in ("rms_f", "rms_g", "rms_h")
    ] == [
        "RMS f [m]",
        "RMS g [m]",
        "RMS h [m]",
    ]
    hatched = [p for ax in fig.axes for p in ax.patches if p.get_gid() == "failed" and p.get_hatch()]
    assert len(hatched) == 6  # one all-failed bar per sign_flip panel, one partly failed per paper panel
    assert all(ax.get_yscale() == "linear" for ax in fig.axes)
    plt.close(fig)
    _png(plot_bars(summary, ["paper", "sign_flip"], ["zero", "pd", "ftc"], tmp_path / "bars.png", rows=rows))
    # from the summary alone (no per-episode rows) the failures are still marked
    fig = draw_bars(summary, ["paper", "sign_flip"], ["zero", "pd", "ftc"])
    assert ("sign_flip", "pd", 2, 2) in fig.failed_cells
    plt.close(fig)


def test_bars_one_scenario_does_not_flatten_the_others():
    """A scenario at 20-35 m (paper~realistic) gets its own scale; 0.2-1.5 m stay readable."""
    import matplotlib.pyplot as plt

    from agents.bench.benchmark import summarize
    from agents.bench.figures import draw_bars
    from agents.bench.tables import METRICS

    rows = []
    for scen, base in (("paper", 0.2), ("paper~realistic", 30.0)):
        for i, c in enumerate(("zero", "ftc")):
            r = dict(scenario=scen, controller=c, seed=0, terminated=False, diverged=False)
            r.update({k: 0.0 for k in METRICS}, rms_f=base * (1 + i), rms_g=base, rms_h=base)
            rows.append(r)
    scen = ["paper", "paper~realistic"]
    fig = draw_bars(summarize(rows), scen, ["zero", "ftc"], rows=rows, seconds=200)
    assert (
        fig.panels["paper", "rms_f"].get_ylim()[1]
        < 1.0
        < 60
        < fig.panels["paper~realistic", "rms_f"].get_ylim()[1]
    )
    labels = [t for t in fig.panels["paper", "rms_f"].texts if t.get_text() == "0.4"]
    assert labels and labels[0].get_fontsize() >= 7.5 and labels[0].get_rotation() == 0
    plt.close(fig)
    many = draw_bars(summarize(rows), scen * 4, ["zero", "ftc"], max_cols=3)  # rows of 3 scenarios
    assert many.panels["paper", "rms_h"].get_subplotspec().colspan.start == 0
    plt.close(many)


def test_timeseries_marks_only_the_events_inside_the_plotted_time():
    """A 60 s run of sign_flip (the flip at 100 s) or stuck_actuator (stuck from 50 s, plotted 40 s)
    draws no flip or onset and does not announce the flip as if it happened."""
    import matplotlib.pyplot as plt

    from agents.bench.figures import draw_timeseries

    fig = draw_timeseries({"zero": _traj(t_end=60.0), "ftc": _traj(t_end=60.0)}, "sign_flip")
    texts = _texts(fig)
    assert not _vlines(fig, "event:flip") and not any("→" in t for t in texts)
    assert any("ω flips at 100 s, after the plotted 60 s" in t for t in texts)
    assert not [h for h in fig.legends[0].get_texts() if "sign flip" in h.get_text()]
    plt.close(fig)
    fig = draw_timeseries({"ftc": _traj(t_end=40.0)}, "stuck_actuator")
    assert not _vlines(fig, "event:onset") and any("after the plotted 40 s" in t for t in _texts(fig))
    plt.close(fig)


def test_timeseries_marks_the_sign_flip_and_omega(tmp_path):
    import matplotlib.pyplot as plt

    from agents.bench.figures import draw_timeseries, plot_timeseries

    trajs = {"zero": _traj(), "pd": _traj(t_end=135.0, terminated=True, amp=30.0), "ftc": _traj(amp=0.3)}
    fig = draw_timeseries(trajs, "sign_flip")
    flips = _vlines(fig, "event:flip")
    assert flips and all(x == 100.0 for x in flips) and len(flips) == 3 * 6  # every panel, 3 rows x 6
    texts = _texts(fig)
    assert any("+1 → −1 at 100 s" in t for t in texts)
    assert any("terminated at 135 s" in t for t in texts)
    assert any("+u_M" in t for t in texts) and any("−u_M" in t for t in texts)
    assert not _vlines(fig, "event:onset")
    plt.close(fig)
    _png(plot_timeseries(trajs, "sign_flip", tmp_path / "ts.png"))


def test_timeseries_fault_windows_and_stuck_onset_from_the_scenario():
    import matplotlib.pyplot as plt

    from agents.bench.figures import draw_timeseries, scenario_events

    ev = scenario_events("intermittent_fault", t_end=200.0)
    assert (
        ev.windows[0][:2] == [(0.0, 10.0, "u_h = 0.3"), (20.0, 30.0, "u_h = 0.3")]
        and len(ev.windows[0]) == 10
    )
    fig = draw_timeseries({"ftc": _traj(omega=(-1, 1, 1))}, "intermittent_fault")
    spans = [p for ax in fig.axes for p in ax.patches if p.get_gid() == "event:fault"]
    assert len(spans) == 10 * 6
    assert any("(f, g, h) = (−1, +1, +1)" in t for t in _texts(fig))
    plt.close(fig)
    ev = scenario_events("stuck_actuator", t_end=200.0)
    assert ev.onsets[0] and ev.onsets[0][0][0] == 50.0 and not ev.onsets[1] and not ev.onsets[2]
    fig = draw_timeseries({"ftc": _traj()}, "stuck_actuator")
    assert _vlines(fig, "event:onset") == [50.0, 50.0]  # the f displacement and f force panels
    plt.close(fig)
    assert scenario_events("paper").windows == [[], [], []]  # u_h = 0.7 all episode: a note, no window
    assert "u_h = 0.7 all episode" in scenario_events("paper").notes


def test_omega_text_and_colours():
    from baselines.figures import CONTROLLER_COLORS, controller_color, omega_text

    assert omega_text((1, 1, 1)) == "+1"
    assert omega_text((1, 1, 1), (100.0,) * 3) == "+1 → −1 at 100 s"
    assert omega_text((-1, 1, 1)) == "(f, g, h) = (−1, +1, +1)"
    from agents.bench.registry import DEFAULT_CONTROLLERS as CONTROLLERS
    from baselines.figures import EXTRA_COLORS

    fixed = {n: c for n, c in CONTROLLER_COLORS.items() if n != "none"}  # "none": zero's alias
    assert set(CONTROLLERS) <= set(fixed)  # every default controller has its own colour
    assert len(set(fixed.values())) == len(fixed)
    assert not set(EXTRA_COLORS) & set(fixed.values())
    assert controller_color("my/run", ["my/run", "zero"]) == EXTRA_COLORS[0]


def test_episode_figure_and_heatmap(tmp_path):
    import matplotlib.pyplot as plt

    from baselines.figures import draw_heatmap, plot_episode

    _png(plot_episode(_traj(), tmp_path / "ep.png", title="paper / ftc"))
    # one force panel per direction, each with its ±u_M (not u_h's chatter drawn over u_f and u_g)
    import matplotlib.figure

    captured = {}
    orig = matplotlib.figure.Figure.savefig

    def keep(fig, *a, **k):
        captured["fig"] = fig
        return orig(fig, *a, **k)

    matplotlib.figure.Figure.savefig = keep
    try:
        tr = _traj(t_end=200.0)
        tr.omega_flip_time = np.array([100.0, 100.0, 100.0])
        plot_episode(tr, tmp_path / "ep2.png", title="sign_flip / ftc")
    finally:
        matplotlib.figure.Figure.savefig = orig
    fig = captured["fig"]
    forces = [a for a in fig.axes if a.get_ylabel().startswith("u_")]
    assert [a.get_ylabel() for a in forces] == ["u_f [MN]", "u_g [MN]", "u_h [MN]"]
    assert all(a.collections for a in forces)  # the min-max band
    assert _vlines(fig, "event:flip").count(100.0) == 5  # every time panel, not the riser shape
    fig = draw_heatmap(_traj(n_nodes=21), 0, "f(z, t)")
    assert fig.axes[0].images  # an image, not a 3-D surface
    plt.close(fig)


def _curve_axes(folder, returns, evaluations):
    """The axes of plot_curve for a run with these monitor returns and evaluation means."""
    import agents.training.curve as train_mod

    with open(folder / "monitor.csv", "w", newline="") as f:
        f.write('#{"t_start": 0, "env_id": "None"}\n')
        w = csv.writer(f)
        w.writerow(["r", "l", "t"])
        for i, r in enumerate(returns):
            w.writerow([r, 3333, i])
    ev = np.asarray(evaluations, float)
    np.savez(folder / "evaluations.npz", timesteps=(np.arange(len(ev)) + 1) * 80_000, results=ev)
    captured = {}
    orig = train_mod.save_figure

    def keep(fig, path, **kw):
        captured["fig"] = fig
        return orig(fig, path, **kw)

    train_mod.save_figure = keep
    try:
        _png(train_mod.plot_curve(folder))
    finally:
        train_mod.save_figure = orig
    return captured["fig"].axes[0]


def _ticks(ax):
    """The y ticks inside the axis, their labels, and their smallest distance [pixels]."""
    ax.figure.canvas.draw()
    lo, hi = ax.get_ylim()
    ticks = [t for t in ax.get_yticks() if lo <= t <= hi]
    labels = [lab.get_text() for lab in ax.get_yticklabels() if lo <= lab.get_position()[1] <= hi]
    px = np.sort(ax.transData.transform([(0.0, t) for t in ticks])[:, 1])
    return ticks, labels, (np.diff(px).min() if len(px) > 1 else np.inf)


# log10 of minus the returns: a span of a decade, and a narrow one (-6600 to -6800)
@pytest.mark.parametrize("decades, n_ticks", [((3.7, 4.4), 4), ((np.log10(6600), np.log10(6800)), 3)])
def test_training_curve_has_several_y_ticks(tmp_path, decades, n_ticks):
    rng = np.random.default_rng(0)
    ax = _curve_axes(tmp_path, -(10 ** rng.uniform(*decades, 200)), -(10 ** rng.uniform(*decades, (8, 3))))
    ticks, labels, gap = _ticks(ax)
    assert len(ticks) >= n_ticks, ticks
    assert len(set(labels)) == len(labels) and gap >= 10, (labels, gap)


@pytest.mark.parametrize(
    "returns",
    [
        np.r_[-(10 ** np.linspace(5, 3, 100)), -3.0],  # failures at -1e5 and one return near 0
        np.linspace(-6701, -6700, 50),  # 1 apart: ticks with decimals
    ],
)
def test_training_curve_ticks_do_not_crowd_or_repeat(tmp_path, returns):
    ticks, labels, gap = _ticks(_curve_axes(tmp_path, returns, np.reshape(returns[:6], (6, 1))))
    assert len(ticks) >= 3, ticks
    assert len(set(labels)) == len(labels), labels
    assert gap >= 10, (ticks, gap)


def test_training_curve_of_a_run_without_episodes_plots_without_warnings(tmp_path):
    import warnings

    from agents.training.curve import plot_curve

    (tmp_path / "monitor.csv").write_text('#{"t_start": 0, "env_id": "None"}\nr,l,t\n')  # no episode yet
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        _png(plot_curve(tmp_path))
