"""Matplotlib frames of the riser, the vessel and the actuator forces; videos of episodes.

:class:`RiserRenderer` builds one figure and its artists once; each frame only updates their
data and redraws them over a cached background (blitting). Panels:

* side view: the transverse shapes f(z) and g(z), the vessel at the sea surface (z = l); the
  horizontal axis is stretched (the factor is in its label);
* axial: h(z);
* top view: the vessel's position (f_l, g_l) with its recent track, the riser's projection and
  the applied force as an arrow (true aspect);
* force: commanded and applied force per direction [MN], the saturation bound +-u_M dashed;
* history: the top displacements f_l, g_l, h_l over time;
* a header: time, the control gain omega(t), the fault state u_h(t), u_f(t), the status.

Axis limits follow the state: they grow as soon as it comes near them and shrink only after it
has stayed well inside them for 5 s of simulated time (each change redraws the whole figure).

:func:`write_video` and :func:`record_episode` need the optional ``video`` extra
(``pip install "riser-gym[video]"``: imageio and imageio-ffmpeg).
"""

from __future__ import annotations

import math
import os
import sys
import warnings
from collections import deque
from pathlib import Path

import numpy as np

from riser_gym.errors import require_extra

__all__ = ["RiserRenderer", "write_video", "record_episode", "headless_reason"]

_COLORS = {"f": "tab:blue", "g": "tab:orange", "h": "tab:green"}
_NICE = (1.0, 1.5, 2.0, 3.0, 4.0, 5.0, 6.0, 8.0, 10.0)
_SHRINK_AFTER = 5.0  # s of simulated time well inside the limits before they shrink
_TRACK = 160  # vessel positions kept for the top view's track (frames)
_HUMAN_WARNED = False


def _nice(v: float) -> float:
    """Smallest 1-1.5-2-3-4-5-6-8 x 10^k at or above v (v > 0)."""
    e = math.floor(math.log10(v))
    m = v / 10.0**e
    return next(n for n in _NICE if n >= m - 1e-12) * 10.0**e


class _Limit:
    """A symmetric axis limit that grows at once and shrinks only after a quiet spell."""

    def __init__(self, floor: float, margin: float = 1.25):
        self.floor, self.margin = float(floor), margin
        self.value = None
        self._quiet_since = None

    def reset(self):
        self.value, self._quiet_since = None, None

    def update(self, m: float, t: float) -> bool:
        """Adapt to the current magnitude m at time t; True when the limit changed."""
        want = max(self.floor, _nice(self.margin * m)) if m > 0 and math.isfinite(m) else self.floor
        if self.value is None or m > 0.9 * self.value:  # keep some headroom
            changed = want != self.value
            self.value, self._quiet_since = want, None
            return changed
        if want < self.value / 2.5:
            if self._quiet_since is None:
                self._quiet_since = t
            elif t - self._quiet_since >= _SHRINK_AFTER:
                self.value, self._quiet_since = want, None
                return True
        else:
            self._quiet_since = None
        return False


def headless_reason() -> str | None:
    """Why a matplotlib window cannot appear here, or None when one can."""
    if sys.platform.startswith("linux") and not (
        os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")
    ):
        return "neither DISPLAY nor WAYLAND_DISPLAY is set (no display)"
    import matplotlib

    backend = str(matplotlib.get_backend())
    name = backend.lower()
    try:
        from matplotlib.backends import BackendFilter, backend_registry

        non_interactive = backend_registry.list_builtin(BackendFilter.NON_INTERACTIVE)
    except ImportError:  # matplotlib < 3.9
        from matplotlib import rcsetup

        non_interactive = [b.lower() for b in rcsetup.non_interactive_bk]
    if name in non_interactive or "inline" in name:
        return f"matplotlib's backend {backend!r} is non-interactive"
    return None


def _warn_headless(reason: str):
    global _HUMAN_WARNED
    if _HUMAN_WARNED:
        return
    _HUMAN_WARNED = True
    warnings.warn(
        f"render_mode='human' shows nothing: {reason}. Use render_mode='rgb_array' and "
        "riser_gym.render.write_video (or record_episode) to save a video instead.",
        UserWarning,
        stacklevel=4,
    )


class RiserRenderer:
    """Draws env b of a :class:`~riser_gym.simulator.Simulator` as an RGB array (or in a window).

    Args:
        human: show a matplotlib window (needs a display and an interactive backend; otherwise
            warns once and draws nothing).
        size: figure size [in]; the frame is ``size * dpi`` pixels (width, height).
        dpi: pixels per inch.
        label: shown in the header (e.g. the scenario's name).
        t_span: the history panel's time range [s] (e.g. the episode length); None: it grows.
    """

    def __init__(
        self,
        human: bool = False,
        size=(9.6, 5.4),
        dpi=100,
        label: str | None = None,
        t_span: float | None = None,
    ):
        self.human = bool(human)
        self.label = label
        self.t_span = t_span
        self.disabled = False
        if self.human:
            reason = headless_reason()
            if reason is not None:
                _warn_headless(reason)
                self.disabled = True
                self.fig = None
                return
            import matplotlib.pyplot as plt

            self.plt = plt
            self.fig = plt.figure(figsize=size, dpi=dpi)
        else:
            from matplotlib.backends.backend_agg import FigureCanvasAgg
            from matplotlib.figure import Figure

            self.fig = Figure(figsize=size, dpi=dpi)
            FigureCanvasAgg(self.fig)
        self._bg = None
        self._shown = False
        self._build()
        self.fig.canvas.mpl_connect("draw_event", self._on_draw)

    # ---- figure, built once ---------------------------------------------------------------
    def _build(self):
        fig = self.fig
        gs = fig.add_gridspec(
            2,
            4,
            width_ratios=[1.0, 0.55, 1.15, 1.15],
            left=0.07,
            right=0.985,
            bottom=0.1,
            top=0.9,
            wspace=0.42,
            hspace=0.42,
        )
        self.ax_side = fig.add_subplot(gs[:, 0])
        self.ax_h = fig.add_subplot(gs[:, 1], sharey=self.ax_side)
        self.ax_top = fig.add_subplot(gs[0, 2])
        self.ax_u = fig.add_subplot(gs[0, 3])
        self.ax_hist = fig.add_subplot(gs[1, 2:])
        anim = []

        def line(ax, *args, **kw):
            (ln,) = ax.plot(*args, animated=True, **kw)
            anim.append(ln)
            return ln

        # side view f(z), g(z)
        ax = self.ax_side
        ax.axvline(0.0, color="0.75", lw=0.8, ls="--", zorder=0)
        self._sea = ax.axhline(1.0, color="tab:cyan", lw=1.0, alpha=0.7, zorder=0)
        ax.axhline(0.0, color="saddlebrown", lw=2.0, zorder=0)
        self.ln_f = line(ax, [], [], color=_COLORS["f"], lw=1.8, label="f")
        self.ln_g = line(ax, [], [], color=_COLORS["g"], lw=1.8, ls=(0, (4, 2)), label="g")
        self.mk_f = line(ax, [], [], "s", ms=9, mfc=_COLORS["f"], mec="0.25")
        self.mk_g = line(ax, [], [], "s", ms=9, mfc=_COLORS["g"], mec="0.25")
        ax.set_ylabel("z [m] (0: sea bed, l: vessel)")
        ax.set_title("side view", fontsize=9)
        ax.legend(loc="lower left", fontsize=7, handlelength=1.2, framealpha=0.8)
        # axial h(z)
        ax = self.ax_h
        ax.axvline(0.0, color="0.75", lw=0.8, ls="--", zorder=0)
        ax.axhline(0.0, color="saddlebrown", lw=2.0, zorder=0)
        self.ln_h = line(ax, [], [], color=_COLORS["h"], lw=1.8)
        self.mk_h = line(ax, [], [], "s", ms=7, mfc=_COLORS["h"], mec="0.25")
        ax.set_xlabel("h [m]")
        ax.set_title("axial", fontsize=9)
        ax.tick_params(labelleft=False)
        # top view
        ax = self.ax_top
        ax.set_aspect("equal", adjustable="box")
        ax.plot([0.0], [0.0], "+", color="0.5", ms=8)  # above the wellhead
        self.ln_proj = line(ax, [], [], color="0.55", lw=1.0)
        self.ln_track = line(ax, [], [], color="0.35", lw=0.8, alpha=0.6)
        self.ln_force = line(ax, [], [], color="tab:red", lw=2.0, solid_capstyle="butt")
        self.mk_force = line(ax, [], [], ">", color="tab:red", ms=5)
        self.mk_vessel = line(ax, [], [], "s", ms=9, mfc="0.6", mec="0.1")
        ax.set_xlabel("f [m]", labelpad=1)
        ax.set_ylabel("g [m]", labelpad=1)
        ax.set_title("top view: vessel, force", fontsize=9)
        # forces
        ax = self.ax_u
        xs = np.arange(3)
        ax.axhline(0.0, color="0.3", lw=0.8)
        self.bar_cmd = ax.bar(
            xs - 0.19, np.zeros(3), 0.36, color="0.78", edgecolor="0.4", lw=0.8, label="commanded"
        ).patches
        self.bar_app = ax.bar(
            xs + 0.19,
            np.zeros(3),
            0.36,
            color=list(_COLORS.values()),
            edgecolor="0.2",
            lw=0.8,
            label="applied",
        ).patches
        for p in (*self.bar_cmd, *self.bar_app):
            p.set_animated(True)
            anim.append(p)
        self.ln_um = [line(ax, [], [], color="tab:red", lw=1.2, ls="--") for _ in range(2)]
        ax.set_xticks(xs, ["f", "g", "h"])
        ax.set_xlim(-0.6, 2.6)
        ax.set_title("force [MN]", fontsize=9)
        self.ln_um[0].set_label("\u00b1u_M")
        ax.legend(
            loc="upper center",
            fontsize=6.5,
            handlelength=1.0,
            framealpha=0.8,
            ncol=3,
            columnspacing=0.8,
            borderaxespad=0.2,
        )
        # history of the top displacements
        ax = self.ax_hist
        ax.axhline(0.0, color="0.75", lw=0.8, ls="--", zorder=0)
        self.ln_hist = [line(ax, [], [], color=c, lw=1.2, label=f"{d}_l") for d, c in _COLORS.items()]
        self.ln_flip = line(ax, [], [], color="tab:purple", lw=1.0, ls=":", label="\u03c9 sign change")
        ax.set_xlabel("t [s]", labelpad=1)
        ax.set_ylabel("top [m]")
        ax.legend(
            loc="lower right",
            bbox_to_anchor=(1.0, 1.0),
            fontsize=7,
            ncol=4,
            handlelength=1.5,
            frameon=False,
            borderaxespad=0.1,
        )
        ax.set_title("top displacements", fontsize=9, loc="left")
        for a in (self.ax_side, self.ax_h, self.ax_top, self.ax_u, self.ax_hist):
            a.tick_params(labelsize=7.5)
            a.xaxis.label.set_size(8.5)
            a.yaxis.label.set_size(8.5)
        self.txt_head = fig.text(0.012, 0.975, "", fontsize=10, va="top", family="monospace", animated=True)
        anim.append(self.txt_head)
        # the state changes rarely: a static text, its changes redraw the figure
        self.txt_state = fig.text(0.988, 0.975, "", fontsize=10, va="top", ha="right", family="monospace")
        self._anim = anim
        self._lim_x = _Limit(0.25)  # transverse [m]
        self._lim_h = _Limit(0.25)  # axial [m]
        self._lim_u = _Limit(0.1)  # force [MN], used only without a finite u_M
        self._lim_hist = _Limit(0.25)
        self._t_hist = None
        self._reset_episode()

    def _reset_episode(self):
        self._t_last = -math.inf
        self._hist_t, self._hist = [], [[], [], []]
        self._track = deque(maxlen=_TRACK)
        self._omega_sign = None
        self._flip_t = None
        for lim in (self._lim_x, self._lim_h, self._lim_u, self._lim_hist):
            lim.reset()
        self._t_hist = None
        self._key = None

    def _on_draw(self, event):
        """After a full draw (static artists only): cache the background, add the frame."""
        canvas = self.fig.canvas
        self._bg = canvas.copy_from_bbox(self.fig.bbox)
        self._draw_animated()

    def _draw_animated(self):
        for a in self._anim:
            self.fig.draw_artist(a)

    def _set_limits(self, l, ux, uh, uu, uhist, t_hist, um):
        """Apply new axis limits and labels (then a full redraw is due)."""
        self.ax_side.set_ylim(-0.03 * l, 1.1 * l)
        self._sea.set_ydata([l, l])
        self.ax_side.set_xlim(-ux, ux)
        self.ax_h.set_xlim(-uh, uh)
        self.ax_top.set_xlim(-ux, ux)
        self.ax_top.set_ylim(-ux, ux)
        self.ax_u.set_ylim(*((-1.2 * um, 1.6 * um) if math.isfinite(um) else (-uu, 1.3 * uu)))
        self.ax_hist.set_ylim(-uhist, uhist)
        self.ax_hist.set_xlim(0.0, t_hist)
        # stretch of the side view: (m per pixel vertically) / (m per pixel horizontally)
        box = self.ax_side.get_position()
        w, h = box.width * self.fig.get_figwidth(), box.height * self.fig.get_figheight()
        stretch = (1.13 * l / h) / (2 * ux / w)
        self.ax_side.set_xlabel(f"f, g [m] (stretched \u00d7{stretch:,.0f})")

    # ---- one frame --------------------------------------------------------------------------
    def draw(self, sim, b: int = 0, x_scale: float | None = None):
        """Draw env b's current state; returns an (H, W, 3) uint8 array (None in human mode).

        ``x_scale`` is accepted for compatibility and unused (the limits follow the state).
        """
        from riser_gym import layout as Y

        if self.disabled:
            return None
        t = float(sim.t[b])
        if t < self._t_last:  # a new episode
            self._reset_episode()
        self._t_last = t
        x = sim.x[b]
        z = sim.z(b)
        l = float(sim.length[b])
        f, g, h = x
        last = sim.last[b]
        cmd, app = last[Y.LAST.command] / 1e6, last[Y.LAST.applied] / 1e6
        um = sim.u_M[b] / 1e6
        fault = sim.fault_active[b]  # (2, 3): u_h, u_f schedule flags
        uh_val = sim.fault_u_h[b]
        uf_val = sim.fault_u_f[b]
        omega = sim.omega[b]

        # history
        self._hist_t.append(t)
        for d in range(3):
            self._hist[d].append(float(x[d, -1]))
        self._track.append((float(f[-1]), float(g[-1])))
        sign = tuple(np.sign(omega))
        if self._omega_sign is not None and sign != self._omega_sign:
            self._flip_t = t
        self._omega_sign = sign

        # limits (rarely change)
        finite_x = np.isfinite(x).all()
        mx = float(np.abs(x[:2]).max()) if finite_x else math.inf
        mh = float(np.abs(x[2]).max()) if finite_x else math.inf
        changed = self._lim_x.update(mx, t)
        changed |= self._lim_h.update(mh, t)
        changed |= self._lim_hist.update(float(np.abs(x[:, -1]).max()) if finite_x else math.inf, t)
        um_max = float(um.max())
        if not math.isfinite(um_max):
            changed |= self._lim_u.update(float(np.abs(np.r_[cmd, app]).max()), t)
        if self.t_span is not None:
            t_hist = float(self.t_span)
        else:
            t_hist = self._t_hist or 20.0
            while t > t_hist:
                t_hist *= 2
        if t_hist != self._t_hist:
            self._t_hist, changed = t_hist, True
        key = (l, um_max)
        if key != self._key:
            self._key, changed = key, True
        ux, uh = self._lim_x.value, self._lim_h.value

        # artists
        self.ln_f.set_data(f, z)
        self.ln_g.set_data(g, z)
        self.mk_f.set_data([f[-1]], [l])
        self.mk_g.set_data([g[-1]], [l])
        self.ln_h.set_data(h, z)
        self.mk_h.set_data([h[-1]], [l])
        self.ln_proj.set_data(f, g)
        tr = np.asarray(self._track)
        self.ln_track.set_data(tr[:, 0], tr[:, 1])
        self.mk_vessel.set_data([f[-1]], [g[-1]])
        scale = 0.6 * ux / (um_max if math.isfinite(um_max) else max(self._lim_u.value, 1e-9))
        tip = (f[-1] + scale * app[0], g[-1] + scale * app[1])
        self.ln_force.set_data([f[-1], tip[0]], [g[-1], tip[1]])
        self.mk_force.set_data([tip[0]], [tip[1]])
        self.mk_force.set_marker((3, 0, math.degrees(math.atan2(app[1], app[0])) - 90.0))
        self.mk_force.set_visible(bool(np.hypot(app[0], app[1]) > 0))
        for d in range(3):
            self.bar_cmd[d].set_height(cmd[d])
            self.bar_app[d].set_height(app[d])
            sat = math.isfinite(um[d]) and abs(cmd[d]) >= um[d] * (1 - 1e-9)
            self.bar_cmd[d].set_edgecolor("tab:red" if sat else "0.4")
            self.bar_cmd[d].set_linewidth(1.6 if sat else 0.8)
        xs, ys = [], []
        for d in range(3):
            if math.isfinite(um[d]):
                xs += [d - 0.45, d + 0.45, np.nan]
                ys += [um[d], um[d], np.nan]
        self.ln_um[0].set_data(xs, ys)
        self.ln_um[1].set_data(xs, [-y for y in ys])
        th = np.asarray(self._hist_t)
        for d in range(3):
            self.ln_hist[d].set_data(th, self._hist[d])
        if self._flip_t is not None:
            self.ln_flip.set_data([self._flip_t, self._flip_t], [-1e9, 1e9])
        else:
            self.ln_flip.set_data([], [])

        head = f"t = {t:6.1f} s"
        self.txt_head.set_text(f"{self.label}   {head}" if self.label else head)
        state = (
            "\u03c9(t) = "
            + _triple(omega, "{:+.2g}")
            + "   fault: u_h = "
            + _triple(uh_val, "{:.2f}")
            + _flags(fault[0])
            + "  u_f = "
            + _triple(uf_val, "{:.3g}")
            + " N"
            + _flags(fault[1])
        )
        status = int(sim.status[b])
        if status != Y.OK:
            state += "   " + ("UNSAFE" if status == Y.UNSAFE else "DIVERGED")
        if state != self.txt_state.get_text():
            self.txt_state.set_text(state)
            self.txt_state.set_color("tab:red" if status != Y.OK else "black")
            changed = True

        if changed:
            self._set_limits(l, ux, uh, self._lim_u.value, self._lim_hist.value, t_hist, um_max)
        return self._render(changed)

    def _render(self, full: bool):
        canvas = self.fig.canvas
        if self.human and not self._shown:
            self.plt.show(block=False)
            self._shown = True
            full = True
        if full or self._bg is None or not canvas.supports_blit:
            canvas.draw()  # fires draw_event: caches the background, draws the frame
        else:
            canvas.restore_region(self._bg)
            self._draw_animated()
        if self.human:
            if canvas.supports_blit:
                canvas.blit(self.fig.bbox)
            canvas.flush_events()
            return None
        return np.asarray(canvas.buffer_rgba())[..., :3].copy()

    def close(self):
        if self.fig is not None and self.human:
            self.plt.close(self.fig)
        self.fig = None
        self.disabled = True


def _triple(v, fmt: str) -> str:
    v = [float(a) for a in v]
    if v[0] == v[1] == v[2]:
        return fmt.format(v[0])
    return "(" + ", ".join(fmt.format(a) for a in v) + ")"


def _flags(on) -> str:
    on = [bool(a) for a in on]
    if on[0] == on[1] == on[2]:
        return " (on)" if on[0] else " (off)"
    return " (on: " + "".join(d for d, o in zip("fgh", on) if o) + ")"


# ---- videos -------------------------------------------------------------------------------------
def _imageio():
    require_extra("imageio_ffmpeg", "video", "writing videos")  # the ffmpeg binary imageio writes with
    return require_extra("imageio.v2", "video", "writing videos")


def require_video() -> None:
    """ImportError naming the ``[video]`` extra unless imageio with ffmpeg is installed."""
    _imageio()


def write_video(frames, path, fps: float = 30, macro_block_size: int = 2, **kwargs) -> int:
    """Write RGB frames ((H, W, 3) uint8 arrays, a list or any iterable) to a video file.

    The container follows the suffix of ``path`` (``.mp4``, ``.mkv``, ``.webm``, ...; written by
    ffmpeg through imageio). Frames are consumed one at a time, so a generator streams to disk.
    Frame sizes not divisible by ``macro_block_size`` are resized by ffmpeg. Extra keyword
    arguments go to ``imageio.get_writer`` (e.g. ``quality``, ``codec``). Returns the number of
    frames written; raises ``ValueError`` when there are none. Needs ``pip install "riser-gym[video]"``.
    """
    iio = _imageio()
    path = Path(path)
    it = iter(frames)
    first = next(it, None)
    if first is None:
        raise ValueError("write_video: no frames to write")
    if path.parent != Path(""):
        path.parent.mkdir(parents=True, exist_ok=True)
    n = 0
    with iio.get_writer(
        path, format="FFMPEG", mode="I", fps=fps, macro_block_size=macro_block_size, **kwargs
    ) as w:
        for frame in _chain(first, it):
            w.append_data(np.asarray(frame))
            n += 1
    return n


def _chain(first, rest):
    yield first
    yield from rest


def record_episode(
    env,
    policy,
    path,
    seed: int | None = 0,
    every: int = 1,
    fps: float | None = None,
    max_steps: int | None = None,
) -> dict:
    """Roll out ``policy`` for one episode of ``env`` and write every ``every``-th frame to ``path``.

    Args:
        env: an env made with ``render_mode="rgb_array"`` (e.g. ``gym.make("RiserVessel-v0",
            render_mode="rgb_array")``); the episode ends when it terminates or truncates.
        policy: anything with ``predict(obs, state=None, episode_start=None, deterministic=True)``
            returning ``(action, state)`` (Stable-Baselines3 models, ``baselines.controllers``);
            a plain callable ``obs -> action`` also works.
        path: the video file (see :func:`write_video`).
        seed: passed to ``env.reset``.
        every: render every k-th step (the first and the last state are always drawn).
        fps: frames per second of the video; None: ``env.metadata["render_fps"]`` (30). The
            video then runs ``fps * every * control_period`` times faster than real time.
        max_steps: stop after this many steps (None: the end of the episode).

    Returns:
        dict with ``path``, ``frames``, ``steps``, ``return`` (sum of rewards), ``terminated``,
        ``truncated``, ``t`` (the final time [s]).
    """
    every = int(every)
    if every < 1:
        raise ValueError(f"every must be a positive integer, got {every}")
    if getattr(env, "render_mode", None) != "rgb_array":
        raise ValueError(
            "record_episode needs an env made with render_mode='rgb_array', got "
            f"render_mode={getattr(env, 'render_mode', None)!r}"
        )
    _imageio()  # fail before the rollout when the video extra is missing
    if fps is None:
        fps = (getattr(env, "metadata", None) or {}).get("render_fps") or 30
    predict = getattr(policy, "predict", None)
    out = {
        "path": str(path),
        "frames": 0,
        "steps": 0,
        "return": 0.0,
        "terminated": False,
        "truncated": False,
        "t": 0.0,
    }

    def frames():
        obs, info = env.reset(seed=seed)
        state, start = None, np.ones((1,), bool)
        yield env.render()
        k = 0
        while max_steps is None or k < max_steps:
            if predict is not None:
                action, state = predict(obs, state=state, episode_start=start, deterministic=True)
            else:
                action = policy(obs)
            start = np.zeros((1,), bool)
            obs, reward, terminated, truncated, info = env.step(action)
            k += 1
            out["steps"], out["return"] = k, out["return"] + float(reward)
            out["terminated"], out["truncated"] = bool(terminated), bool(truncated)
            out["t"] = float(info.get("t", out["t"])) if isinstance(info, dict) else out["t"]
            done = terminated or truncated or (max_steps is not None and k >= max_steps)
            if k % every == 0 or done:
                yield env.render()
            if done:
                break

    out["frames"] = write_video(frames(), path, fps=fps)
    return out
