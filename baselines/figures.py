"""The paper's Figs. 3-14 (and a one-episode summary figure) from simulations in the env.

Figs. 3-5: f, g, h over (z, t) without control; 6-8: with AdaptiveFTC ("tuned"), as heat maps
(depth z against time t, one colour scale per direction for both); 9-11: top displacements;
12-14: the control inputs (quantized, inside +-u_M) with the comparison control (BoundaryPD, which
assumes omega = +1: it is run on the omega = +1 plant, since it diverges on omega = -1, and the
figure says so). Every title says which plant (omega) it shows.

Also the shared look of every figure: :data:`CONTROLLER_COLORS` (Okabe-Ito, colour-blind safe,
one colour per controller in all figures), :func:`omega_text` and :func:`fault_text`.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from riser_gym.files import save_figure, subplots

DIRS = ("f", "g", "h")

#: Okabe & Ito (2008), colour-blind safe
OKABE_ITO = {
    "black": "#000000",
    "orange": "#E69F00",
    "sky": "#56B4E9",
    "green": "#009E73",
    "yellow": "#F0E442",
    "blue": "#0072B2",
    "vermillion": "#D55E00",
    "purple": "#CC79A7",
    "grey": "#8C8C8C",
}
#: one colour per controller, the same in every figure
CONTROLLER_COLORS = {
    "zero": OKABE_ITO["grey"],
    "none": OKABE_ITO["grey"],
    "pd": OKABE_ITO["orange"],
    "ftc": OKABE_ITO["blue"],
    "ftc-table1": OKABE_ITO["sky"],
    "ftc-realistic": "#882255",
    "ppo": OKABE_ITO["vermillion"],
    "sac": OKABE_ITO["purple"],
    "ppo_sign": OKABE_ITO["green"],
    "sac_sign": "#44AA99",
    "ppo_known": OKABE_ITO["black"],
    "sac_known": "#999933",
    "ppo_lstm": "#332288",
    "ppo_student": "#117733",
    "ppo_rma": "#661100",
    "ppo_rma_fast": "#CC6677",
    "sac_sign_sbx": "#AA4499",
}
#: for controllers not named above (run folders), in order of appearance (Tol's muted scheme)
EXTRA_COLORS = ("#DDCC77", "#88CCEE")
#: directions f, g, h inside one controller's figure
DIR_COLORS = (OKABE_ITO["blue"], OKABE_ITO["orange"], OKABE_ITO["green"])


def controller_color(name: str, names=()) -> str:
    """The controller's colour (an unknown name: the next of EXTRA_COLORS by its place in ``names``)."""
    if name in CONTROLLER_COLORS:
        return CONTROLLER_COLORS[name]
    others = [n for n in names if n not in CONTROLLER_COLORS]
    i = others.index(name) if name in others else abs(hash(name))
    return EXTRA_COLORS[i % len(EXTRA_COLORS)]


def _sign(v: float) -> str:
    v = float(v)
    return ("+1" if v > 0 else "−1") if abs(abs(v) - 1) < 1e-9 else f"{v:+g}".replace("-", "−")


def omega_text(omega, flips=(math.inf,) * 3) -> str:
    """omega as a reader wants it: "+1", "+1 → −1 at 100 s" or "(f, g, h) = (+1, −1, +1)"."""
    flips = list(flips) if np.ndim(flips) else [float(flips)] * 3
    parts = []
    for v, t in zip(np.asarray(omega, float).reshape(-1), flips):
        p = _sign(v)
        if math.isfinite(t):
            p += f" → {_sign(-v)} at {t:g} s"
        parts.append(p)
    if len(set(parts)) == 1:
        return parts[0]
    return "(f, g, h) = (" + ", ".join(parts) + ")"


def fault_text(act, t_end: float = math.inf) -> list[str]:
    """The actuator faults of ``act`` (ActuatorParams) as short phrases, per kind."""
    out = []

    def dirs(ds):
        return "" if len(ds) == 3 else " (" + ", ".join(DIRS[d] for d in ds) + ")"

    def always(s):
        return s.period == 0 and any(a <= 0 and b >= t_end for a, b in s.windows)

    by = {}
    for d in range(3):
        s, uh = act.u_h_schedule[d], act.u_h[d]
        if uh >= 1.0:
            continue
        what = "stuck (u_h = 0)" if uh == 0 else f"u_h = {uh:g}"
        if always(s):
            key = f"{what} all episode"
        elif s.period > 0:
            key = f"{what} on for {s.on_time:g} s every {s.period:g} s"
        elif s.windows:
            key = (
                f"{what} from "
                + ", ".join(f"{a:g}" + ("" if math.isinf(b) else f"-{b:g}") for a, b in s.windows)
                + " s"
                + (f", after the plotted {t_end:g} s" if all(a >= t_end for a, _ in s.windows) else "")
            )
        else:
            continue
        by.setdefault(key, []).append(d)
    out += [k + dirs(ds) for k, ds in by.items()]
    by = {}
    for d in range(3):
        s, uf = act.u_f_schedule[d], act.u_f[d]
        if uf != 0 and (s.windows or s.period > 0):
            by.setdefault(f"bias u_f = {uf:g} N" + ("" if always(s) else " (scheduled)"), []).append(d)
    out += [k + dirs(ds) for k, ds in by.items()]
    return out


def plot_episode(traj, path, title=""):
    """One episode: top displacements, the transverse RMS and the final riser shape (left), the
    applied force per direction (right, one panel each: min-max band and mean over 2 s, so that a
    chattering force stays readable, with ±u_M)."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=(11, 7.6))
    gs = fig.add_gridspec(3, 2)
    ax_top, ax_rms, ax_shape = (fig.add_subplot(gs[i, 0]) for i in range(3))
    ax_u = [fig.add_subplot(gs[d, 1]) for d in range(3)]
    styles = ("-", (0, (5, 2)), "-")  # g dashed: f and g often coincide
    n = max(1, int(round(2.0 / traj.control_period))) if len(traj.t) else 1
    uM = np.asarray(traj.u_M, float)
    for d in range(3):
        c = DIR_COLORS[d]
        ax_top.plot(traj.t, traj.x[:, d, -1], lw=1.0, color=c, ls=styles[d], label=f"{DIRS[d]}(l, t)")
        ax_shape.plot(traj.x[-1, d], traj.z, color=c, ls=styles[d], label=f"{DIRS[d]}(z, t_end)")
        ax = ax_u[d]
        lo, hi, mean = moving_min_max_mean(traj.u_applied[:, d] / 1e6, n)
        ax.fill_between(traj.t, lo, hi, color=c, alpha=0.3, lw=0, label="min-max over 2 s")
        ax.plot(traj.t, mean, color=c, lw=1.0, label="mean over 2 s")
        if np.isfinite(uM[d]):
            for s in (1, -1):
                ax.axhline(s * uM[d] / 1e6, color="k", ls="--", lw=0.7, label="±u_M" if s > 0 else None)
            ax.set_ylim(-1.25 * uM[d] / 1e6, 1.25 * uM[d] / 1e6)
        ax.set_ylabel(f"u_{DIRS[d]} [MN]")
        ax.set_title(f"applied force u_{DIRS[d]}" + (f" (u_M = {uM[d] / 1e6:g} MN)" if np.isfinite(uM[d]) else ""),
                     fontsize=9, loc="left")  # fmt: skip
    ax_u[-1].set_xlabel("t [s]")
    rms = np.sqrt((traj.x[:, :2] ** 2).mean(axis=(1, 2)))
    ax_rms.semilogy(traj.t, rms + 1e-9, color="k", lw=0.8)
    ax_top.set(xlabel="t [s]", ylabel="top displacement [m]")
    ax_top.set_title("top of the riser (vessel end)", fontsize=9, loc="left")
    ax_top.legend(fontsize=7, ncol=3, loc="lower right", bbox_to_anchor=(1.0, 1.0), frameon=False)
    ax_rms.set(xlabel="t [s]", ylabel="RMS of f, g [m]")
    ax_rms.set_title("transverse deflection over the riser", fontsize=9, loc="left")
    ax_shape.set(xlabel="displacement [m]", ylabel="z [m] (0: sea floor)")
    ax_shape.set_title(f"riser shape at t = {traj.t[-1]:.0f} s" if len(traj.t) else "riser shape", fontsize=9,
                       loc="left")  # fmt: skip
    ax_shape.legend(fontsize=7, ncol=3, loc="lower right", bbox_to_anchor=(1.0, 1.0), frameon=False)
    t_end = float(traj.t[-1]) if len(traj.t) else 1.0
    flips = sorted({float(t) for t in np.ravel(traj.omega_flip_time) if t < t_end})
    for ax in (ax_top, ax_rms, *ax_u):
        ax.set_xlim(0, t_end)
        for t in flips:  # only the flips inside the episode
            ax.axvline(t, color="k", ls="-.", lw=0.9, gid="event:flip")
    handles, labels = ax_u[0].get_legend_handles_labels()
    if flips:
        from matplotlib.lines import Line2D

        handles.append(Line2D([], [], color="k", ls="-.", lw=0.9))
        labels.append("sign flip of ω")
    fig.legend(handles, [f"force: {lab}" if "2 s" in lab else lab for lab in labels], loc="lower right",
               ncol=len(labels), fontsize=8, frameon=False)  # fmt: skip
    end = f"terminated at {traj.t[-1]:.1f} s" if traj.terminated else "ran to the end"
    om = omega_text(traj.omega, [t if t < t_end else math.inf for t in np.ravel(traj.omega_flip_time)])
    fig.suptitle(f"{title}: ω = {om}, {end}" if title else f"ω = {om}, {end}")
    fig.tight_layout(rect=(0, 0.035, 1, 1))
    save_figure(fig, path, dpi=110)
    return Path(path)


def moving_min_max_mean(y, n: int):
    """Moving min, max and mean of ``y`` over ``n`` samples (centred): an envelope for chattering."""
    from numpy.lib.stride_tricks import sliding_window_view

    y = np.asarray(y, float)
    if n <= 1 or len(y) < n:
        return y, y, y
    win = sliding_window_view(np.pad(y, (n // 2, n - 1 - n // 2), mode="edge"), n)
    return win.min(axis=1), win.max(axis=1), win.mean(axis=1)


def _save(fig, path, dpi=110):
    fig.tight_layout()
    save_figure(fig, path, dpi=dpi)
    return Path(path)


def draw_heatmap(traj, d, title, vmax=None):
    """Heat map of direction ``d`` over depth z (y) and time t (x), symmetric diverging colours."""
    fig, ax = subplots(figsize=(8.0, 4.2))
    x = traj.x[:, d, :].T
    vmax = vmax or float(np.abs(x).max()) or 1.0
    t, z = np.asarray(traj.t, float), np.asarray(traj.z, float)
    # an image, filtered when shrunk to the pixels (no moire from the ~1 s axial oscillation), cells
    # centred on the samples; z and t are uniform grids
    dt = (t[-1] - t[0]) / max(len(t) - 1, 1)
    dz = (z[-1] - z[0]) / max(len(z) - 1, 1)
    im = ax.imshow(
        x,
        cmap="RdBu_r",
        vmin=-vmax,
        vmax=vmax,
        origin="lower",
        aspect="auto",
        extent=(t[0] - dt / 2, t[-1] + dt / 2, z[0] - dz / 2, z[-1] + dz / 2),
        interpolation="auto",
        interpolation_stage="data",
    )
    cb = fig.colorbar(im, ax=ax, pad=0.02)
    cb.set_label(f"{DIRS[d]}(z, t) [m]")
    ax.set(xlabel="t [s]", ylabel="z [m] (0: sea floor, l: vessel)")
    ax.set_title(title, fontsize=9)
    return fig


def paper_figures(out="figures", seed=0, omega=(-1.0, -1.0, -1.0)):
    """Write Figs. 3-14 of the paper as PNG files into ``out``; return the paths.

    The paper scenario with the control direction reversed (omega = -1, unknown to the
    controller) unless ``omega`` says otherwise. Figs. 3-8 are heat maps (z against t).
    """
    import gymnasium as gym

    import riser_gym  # noqa: F401
    from baselines.controllers import AdaptiveFTC, BoundaryPD, PlantInfo, ZeroControl
    from riser_gym.metrics import rollout

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    env = gym.make("RiserVessel-v0", scenario="paper", omega=omega)
    plant = PlantInfo.from_env(env)
    runs = {
        name: rollout(c, env, seed=seed)
        for name, c in (("none", ZeroControl(plant)), ("ftc", AdaptiveFTC(plant, "tuned")))
    }
    # the comparison control assumes omega = +1; run it where that holds (it diverges otherwise)
    pd_omega = (1.0, 1.0, 1.0)
    runs["pd"] = rollout(
        BoundaryPD(plant), gym.make("RiserVessel-v0", scenario="paper", omega=pd_omega), seed=seed
    )
    om = omega_text(runs["ftc"].omega)
    plant_txt = f"paper scenario, ω = {om} (unknown to the controller), seed {seed}"
    col = {"none": controller_color("zero"), "ftc": controller_color("ftc"), "pd": controller_color("pd")}
    paths = []
    for name, first, what in (("none", 3, "without control"), ("ftc", 6, "with AdaptiveFTC (tuned)")):
        for d in range(3):
            vmax = max(float(np.abs(runs[r].x[:, d]).max()) for r in ("none", "ftc"))
            fig = draw_heatmap(
                runs[name],
                d,
                f"Fig. {first + d}: {DIRS[d]}(z, t) {what}\n{plant_txt}; "
                "same colour scale as Fig. " + f"{(6 if name == 'none' else 3) + d}",
                vmax=vmax,
            )
            suffix = "no_control" if name == "none" else "ftc"
            paths.append(_save(fig, out / f"fig{first + d:02d}_{DIRS[d]}_{suffix}.png", dpi=110))
    for d in range(3):
        fig, ax = subplots(figsize=(6.8, 3.8))
        ax.plot(runs["none"].t, runs["none"].x[:, d, -1], lw=0.8, color=col["none"], label="no control")
        ax.plot(runs["ftc"].t, runs["ftc"].x[:, d, -1], lw=0.9, color=col["ftc"], label="AdaptiveFTC (tuned)")
        ax.axhline(0, color="0.85", lw=0.5, zorder=0)
        ax.set(xlabel="t [s]", ylabel=f"{DIRS[d]}(l, t) [m]")
        ax.set_title(f"Fig. {9 + d}: top displacement {DIRS[d]}(l, t)\n{plant_txt}", fontsize=9)
        ax.legend(fontsize=8)
        paths.append(_save(fig, out / f"fig{9 + d:02d}_{DIRS[d]}_top.png"))
    uM = runs["ftc"].u_M
    ftc, pd = runs["ftc"], runs["pd"]
    n = max(1, int(round(2.0 / ftc.control_period)))
    for d in range(3):
        fig, ax = subplots(figsize=(7.2, 4.6))
        lo, hi, mean = moving_min_max_mean(ftc.u_quantized[:, d] / 1e6, n)
        ax.fill_between(
            ftc.t,
            lo,
            hi,
            color=col["ftc"],
            alpha=0.3,
            lw=0,
            label=f"AdaptiveFTC (ω = {om} plant), saturated + quantized: min-max over 2 s",
        )
        ax.plot(ftc.t, mean, color=col["ftc"], lw=0.9, label="AdaptiveFTC: mean over 2 s")
        ax.plot(
            pd.t,
            pd.u_desired[:, d] / 1e6,
            lw=1.1,
            color=col["pd"],
            zorder=3,
            label=f"comparison BoundaryPD, commanded; run on the ω = {omega_text(pd_omega)} plant "
            "(it assumes ω = +1)",
        )
        for s in (1, -1):
            ax.axhline(
                s * uM[d] / 1e6,
                color="k",
                ls="--",
                lw=0.8,
                label=f"±u_M = ±{uM[d] / 1e6:g} MN (saturation bound)" if s > 0 else None,
            )
        ax.set(xlabel="t [s]", ylabel=f"u_{DIRS[d]} [MN]")
        ax.set_title(
            f"Fig. {12 + d}: control input u_{DIRS[d]}, paper scenario, seed {seed}\n"
            f"AdaptiveFTC on ω = {om} (unknown to it); BoundaryPD on ω = +1 (it would push the "
            "wrong way on ω = −1)",
            fontsize=8.5,
        )
        lim = max(3 * uM[d], 1.2 * uM[d]) / 1e6
        ax.set_ylim(-lim, lim)
        ax.legend(fontsize=7, loc="upper center", bbox_to_anchor=(0.5, -0.15), ncol=1, frameon=False)
        paths.append(_save(fig, out / f"fig{12 + d:02d}_u_{DIRS[d]}.png"))
    return paths
