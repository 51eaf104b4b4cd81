"""Episode roll-outs of any policy (``predict``-style) and the benchmark's metrics.

The roll-out reads the simulator's state for the metrics (the evaluator may; the policy only
gets the observation).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import gymnasium as gym
import numpy as np

from riser_gym.registration import ENV_ID


@dataclass
class Trajectory:
    """One episode: times (n,), riser shapes (n, 3, N+1), commands and applied forces (n, 3).

    ``u_desired`` is the policy's own command before the env clips the action (a baseline's
    ``last_command``; for other policies the clipped command). ``omega`` is the direction at
    reset; ``omega_flip_time`` (3,) when each direction reverses (inf: never).
    """

    t: np.ndarray
    u_desired: np.ndarray
    x: np.ndarray
    u_command: np.ndarray
    u_saturated: np.ndarray
    u_quantized: np.ndarray
    u_applied: np.ndarray
    reward: np.ndarray
    events: np.ndarray
    saturated: np.ndarray
    z: np.ndarray
    u_M: np.ndarray
    control_period: float
    terminated: bool
    diverged: bool
    omega: np.ndarray
    omega_flip_time: np.ndarray = field(default_factory=lambda: np.full(3, np.inf))


def rollout(
    policy, env: gym.Env | None = None, seed: int = 0, record_every: int = 1, **env_kwargs
) -> Trajectory:
    """Run one episode of ``policy`` (anything with ``predict``) and record it."""
    own = env is None
    if own:
        env = gym.make(ENV_ID, **env_kwargs)
    sim = env.unwrapped.sim
    obs, info = env.reset(seed=seed)
    if hasattr(policy, "reset"):
        policy.reset()
    rec = {
        k: []
        for k in ("t", "x", "u_desired", "u_command", "u_saturated", "u_quantized", "u_applied", "reward")
    }
    state, start = None, np.ones(1, bool)
    step = 0
    terminated = diverged = False
    while True:
        action, state = policy.predict(obs, state=state, episode_start=start, deterministic=True)
        start = np.zeros(1, bool)
        obs, r, terminated, truncated, info = env.step(action)
        step += 1
        if step % record_every == 0 or terminated or truncated:
            rec["t"].append(info["t"])
            rec["x"].append(sim.x[0].copy())
            chain = sim.last[0]  # commanded, saturated, quantized, applied, force [N]
            for k, row in (("u_command", 0), ("u_saturated", 1), ("u_quantized", 2), ("u_applied", 3)):
                rec[k].append(chain[row].copy())
            desired = getattr(policy, "last_command", None)
            rec["u_desired"].append(chain[0].copy() if desired is None else np.reshape(desired, -1)[:3])
            rec["reward"].append(r)
        if terminated or truncated:
            diverged = info["diverged"]
            break
    cfg = env.unwrapped.config
    traj = Trajectory(
        **{k: np.asarray(v) for k, v in rec.items()},
        events=sim.events[0],
        saturated=sim.saturated[0],
        z=sim.z(0),
        u_M=np.asarray(cfg.actuators.u_M),
        control_period=cfg.numerics.control_period,
        terminated=bool(terminated),
        diverged=bool(diverged),
        omega=np.asarray(env.unwrapped.episode_params["omega"]),
        omega_flip_time=np.asarray(cfg.actuators.omega_flip_time, float),
    )
    if own:
        env.close()
    return traj


def riser_rms(
    traj: Trajectory, t0: float = 100.0, t1: float = np.inf, about_mean: bool = False
) -> np.ndarray:
    """RMS deflection over the riser and over t in [t0, t1] per direction (f, g, h) [m].

    ``about_mean=True`` subtracts each node's time mean first: the vibration part only.
    """
    sel = (traj.t >= t0) & (traj.t <= t1)
    if not sel.any():
        return np.full(3, np.nan)
    x = traj.x[sel]
    if about_mean:
        x = x - x.mean(axis=0, keepdims=True)
    w = _trapz_weights(traj.z)
    return np.sqrt(np.einsum("tdj,j->d", x * x, w) / (traj.z[-1] * x.shape[0]))


def _trapz_weights(z):
    w = np.zeros_like(z)
    dz = np.diff(z)
    w[:-1] += 0.5 * dz
    w[1:] += 0.5 * dz
    return w


def settling_time(traj: Trajectory, band: float = 0.2) -> float:
    """First time after which |top displacement| stays within ``band`` of its final-50-s mean [s]."""
    top = traj.x[:, :2, -1]
    tail = traj.t >= traj.t[-1] - 50.0
    ref = top[tail].mean(axis=0)
    outside = np.any(np.abs(top - ref) > band, axis=1)
    if not outside.any():
        return 0.0
    last = np.flatnonzero(outside)[-1]
    return float(traj.t[last]) if last + 1 < len(traj.t) else float("nan")


#: start [s] of the benchmark's RMS window in an episode of at least twice its length
RMS_START = 100.0


def rms_start(episode_seconds: float) -> float:
    """Start [s] of the benchmark's RMS window: :data:`RMS_START`, or half of a shorter episode."""
    return min(RMS_START, float(episode_seconds) / 2)


def episode_metrics(traj: Trajectory, t0: float = RMS_START) -> dict:
    """The benchmark's metrics of one episode."""
    dt = traj.control_period
    rms = riser_rms(traj, t0)
    vib = riser_rms(traj, t0, about_mean=True)
    after = traj.t >= t0
    top_peak = float(np.abs(traj.x[after][:, :, -1]).max()) if after.any() else float("nan")
    duration = traj.t[-1] if len(traj.t) else 0.0
    uM = np.where(np.isfinite(traj.u_M), traj.u_M, np.nan)
    return {
        "rms_f": rms[0],
        "rms_g": rms[1],
        "rms_h": rms[2],
        "vib_rms_f": vib[0],
        "vib_rms_g": vib[1],
        "vib_rms_h": vib[2],
        "peak_top_after_t0": top_peak,
        "settling_time": settling_time(traj),
        "control_energy": float(np.sum(traj.u_applied**2) * dt),
        "peak_u_over_uM": float(np.nanmax(np.abs(traj.u_desired) / uM)),
        "saturation_fraction": float(np.mean(np.abs(traj.u_command) >= uM)),
        "quantizer_events_per_s": float(np.sum(traj.events) / max(duration, dt)),
        "return": float(np.sum(traj.reward)),
        "terminated": bool(traj.terminated),
        "diverged": bool(traj.diverged),
        "duration": float(duration),
    }
