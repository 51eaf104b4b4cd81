"""Matplotlib picture of the riser shape, the vessel and the applied forces."""

from __future__ import annotations

import numpy as np


class RiserRenderer:
    """Draws env b of a :class:`~riser_gym.simulator.Simulator` as an RGB array (or a window)."""

    def __init__(self, human: bool = False, size=(6.4, 4.8), dpi=100):
        import matplotlib

        if not human:
            matplotlib.use("Agg", force=False)
        import matplotlib.pyplot as plt
        from matplotlib.backends.backend_agg import FigureCanvasAgg

        self.plt = plt
        self.human = human
        if human:
            plt.ion()
            self.fig = plt.figure(figsize=size, dpi=dpi)
        else:
            from matplotlib.figure import Figure

            self.fig = Figure(figsize=size, dpi=dpi)
            FigureCanvasAgg(self.fig)
        self.ax3 = self.fig.add_subplot(1, 2, 1, projection="3d")
        self.axu = self.fig.add_subplot(2, 2, 2)
        self.axh = self.fig.add_subplot(2, 2, 4)

    def draw(self, sim, b: int, x_scale: float):
        from riser_gym.layout import LAST_APPLIED, LAST_CMD, P_L

        z = sim.z(b)
        f, g, h = sim.x[b]
        l = sim.P[b, P_L]
        lim = max(2.0 * x_scale, float(np.abs(sim.x[b, :2]).max()) * 1.1)
        ax = self.ax3
        ax.cla()
        ax.plot(f, g, z + h, color="tab:blue", lw=2)
        ax.plot([0, 0], [0, 0], [0, l], color="0.7", lw=0.8, ls="--")
        ax.scatter([f[-1]], [g[-1]], [l + h[-1]], s=120, marker="s", color="tab:gray")
        u = sim.last[b, LAST_APPLIED]
        umax = max(float(np.abs(u).max()), 1.0)
        ax.quiver(f[-1], g[-1], l + h[-1], u[0] / umax * lim * 0.5, u[1] / umax * lim * 0.5,
                  u[2] / umax * 0.1 * l, color="tab:red")
        ax.set_xlim(-lim, lim)
        ax.set_ylim(-lim, lim)
        ax.set_zlim(0, 1.15 * l)
        ax.set_xlabel("f [m]")
        ax.set_ylabel("g [m]")
        ax.set_zlabel("z + h [m]")
        ax.set_title(f"t = {sim.t[b]:.1f} s")
        ax = self.axu
        ax.cla()
        labels = ["f", "g", "h"]
        xs = np.arange(3)
        ax.bar(xs - 0.2, sim.last[b, LAST_CMD] / 1e6, 0.4, label="command")
        ax.bar(xs + 0.2, u / 1e6, 0.4, label="applied")
        ax.set_xticks(xs, labels)
        ax.set_ylabel("force [MN]")
        ax.legend(fontsize=7)
        ax = self.axh
        ax.cla()
        for d, c in zip(range(3), ("tab:blue", "tab:orange", "tab:green")):
            ax.plot(sim.x[b, d], z, color=c, label=labels[d])
        ax.set_xlabel("displacement [m]")
        ax.set_ylabel("z [m]")
        ax.legend(fontsize=7)
        self.fig.tight_layout()
        self.fig.canvas.draw()
        if self.human:
            self.plt.pause(0.001)
            return None
        buf = np.asarray(self.fig.canvas.buffer_rgba())
        return buf[..., :3].copy()

    def close(self):
        if self.human:
            self.plt.close(self.fig)
