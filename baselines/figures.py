"""The paper's Figs. 3-14 (and a one-episode summary figure) from simulations in the env.

Figs. 3-5: f, g, h over (z, t) without control; 6-8: with AdaptiveFTC ("tuned"); 9-11: top
displacements; 12-14: the control inputs (quantized, inside +-u_M) with the comparison control
(BoundaryPD, whose commands exceed u_M).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

DIRS = ("f", "g", "h")


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def plot_episode(traj, path, title=""):
    """Top displacements, applied forces and the final riser shape of one episode."""
    plt = _plt()
    fig, ax = plt.subplots(2, 2, figsize=(10, 6))
    for d in range(3):
        ax[0, 0].plot(traj.t, traj.x[:, d, -1], lw=0.8, label=f"{DIRS[d]}_l")
        ax[0, 1].plot(traj.t, traj.u_applied[:, d] / 1e6, lw=0.6, label=DIRS[d])
        ax[1, 0].plot(traj.x[-1, d], traj.z, label=DIRS[d])
    for s in (1, -1):
        ax[0, 1].axhline(s * traj.u_M[0] / 1e6, color="k", ls="--", lw=0.7)
    rms = np.sqrt((traj.x[:, :2] ** 2).mean(axis=(1, 2)))
    ax[1, 1].semilogy(traj.t, rms + 1e-9)
    ax[0, 0].set(xlabel="t [s]", ylabel="top displacement [m]")
    ax[0, 1].set(xlabel="t [s]", ylabel="applied force [MN]")
    ax[1, 0].set(xlabel="displacement at the end [m]", ylabel="z [m]")
    ax[1, 1].set(xlabel="t [s]", ylabel="RMS transverse deflection [m]")
    for a in ax.flat[:3]:
        a.legend(fontsize=7)
    fig.suptitle(title)
    return _save(fig, path)


def _save(fig, path, dpi=110):
    fig.tight_layout()
    fig.savefig(path, dpi=dpi)
    _plt().close(fig)
    return path


def _surface(traj, d, title, path, stride=10):
    plt = _plt()
    fig = plt.figure(figsize=(6.4, 4.8))
    ax = fig.add_subplot(projection="3d")
    T, Z = np.meshgrid(traj.t[::stride], traj.z)
    ax.plot_surface(Z, T, traj.x[::stride, d, :].T, cmap="viridis", linewidth=0, antialiased=False)
    ax.set(xlabel="z [m]", ylabel="t [s]", zlabel=f"{DIRS[d]}(z, t) [m]", title=title)
    return _save(fig, path, dpi=100)


def paper_figures(out="figures", seed=0, omega=(-1.0, -1.0, -1.0)):
    """Write Figs. 3-14 of the paper as PNG files into ``out``; return the paths.

    The paper scenario with the control direction reversed (omega = -1, unknown to the
    controller) unless ``omega`` says otherwise.
    """
    import gymnasium as gym

    import riser_gym  # noqa: F401
    from baselines.controllers import AdaptiveFTC, BoundaryPD, PlantInfo, ZeroControl
    from riser_gym.metrics import rollout

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    env = gym.make("RiserVessel-v0", scenario="paper", omega=omega)
    plant = PlantInfo.from_env(env)
    runs = {name: rollout(c, env, seed=seed) for name, c in
            (("none", ZeroControl(plant)), ("ftc", AdaptiveFTC(plant, "tuned")))}
    # the comparison control assumes omega = +1; run it where that holds (it diverges otherwise)
    runs["pd"] = rollout(BoundaryPD(plant), gym.make("RiserVessel-v0", scenario="paper", omega=(1, 1, 1)), seed=seed)
    paths = []
    for d in range(3):
        paths.append(_surface(runs["none"], d, f"Fig. {3 + d}: {DIRS[d]}(z, t) without control",
                              out / f"fig{3 + d:02d}_{DIRS[d]}_no_control.png"))
    for d in range(3):
        paths.append(_surface(runs["ftc"], d, f"Fig. {6 + d}: {DIRS[d]}(z, t) with AdaptiveFTC",
                              out / f"fig{6 + d:02d}_{DIRS[d]}_ftc.png"))
    plt = _plt()
    for d in range(3):
        fig, ax = plt.subplots(figsize=(6.4, 3.6))
        ax.plot(runs["none"].t, runs["none"].x[:, d, -1], lw=0.7, color="0.6", label="no control")
        ax.plot(runs["ftc"].t, runs["ftc"].x[:, d, -1], lw=0.9, label="AdaptiveFTC (tuned)")
        ax.set(xlabel="t [s]", ylabel=f"{DIRS[d]}(l, t) [m]", title=f"Fig. {9 + d}: top displacement {DIRS[d]}_l")
        ax.legend(fontsize=8)
        paths.append(_save(fig, out / f"fig{9 + d:02d}_{DIRS[d]}_top.png"))
    uM = runs["ftc"].u_M
    for d in range(3):
        fig, ax = plt.subplots(figsize=(6.4, 3.6))
        ax.plot(runs["pd"].t, runs["pd"].u_desired[:, d] / 1e6, lw=0.6, color="tab:orange",
                label="comparison control (BoundaryPD, omega = +1), commanded")
        ax.step(runs["ftc"].t, runs["ftc"].u_quantized[:, d] / 1e6, lw=0.8, where="pre",
                label="AdaptiveFTC, saturated + quantized")
        for s in (1, -1):
            ax.axhline(s * uM[d] / 1e6, color="k", ls="--", lw=0.8)
        ax.set(xlabel="t [s]", ylabel=f"u_{DIRS[d]} [MN]",
               title=f"Fig. {12 + d}: control input {DIRS[d]} (dashed: +-u_M)")
        lim = max(3 * uM[d], 1.2 * uM[d]) / 1e6
        ax.set_ylim(-lim, lim)
        ax.legend(fontsize=7)
        paths.append(_save(fig, out / f"fig{12 + d:02d}_u_{DIRS[d]}.png"))
    return paths
