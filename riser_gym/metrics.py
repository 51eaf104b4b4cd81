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


def rollout_batch(policy, env_kwargs: list[dict], seeds: list[int], record_every: int = 1):
    """Run one episode per ``(env_kwargs[b], seeds[b])`` as one batch: one simulator, one batched
    ``policy.predict`` (n, n_obs) per control step. Returns ``[(Trajectory, episode parameters)]``
    in that order; each trajectory equals :func:`rollout`'s of ``gym.make(ENV_ID, **env_kwargs[b])``
    reset with ``seeds[b]`` whenever the policy treats every row as :func:`rollout` treats its one
    observation (the kernel steps every env as the single env does).

    The envs may differ in scenario, plant, loads, actuators, faults and randomisation; they must
    share the grid, the numerics, the task settings (observation, rewards) and the episode length
    (InvalidArgument otherwise, before anything runs). An env whose episode ended (terminated) is
    stepped on with a zero action and a zero observation row until the batch ends; its recording
    stops at its last step."""
    from gymnasium.utils import seeding

    from riser_gym import layout as Y
    from riser_gym.env import checked_actions, checked_seed, draw_episode, not_finite, start_episode
    from riser_gym.errors import InvalidArgument
    from riser_gym.scenarios import build_config
    from riser_gym.simulator import Simulator

    if len(env_kwargs) != len(seeds) or not env_kwargs:
        raise InvalidArgument(
            f"rollout_batch: {len(env_kwargs)} env configurations and {len(seeds)} seeds; allowed: "
            "one seed per configuration, at least one"
        )
    record_every = int(record_every)
    cfgs = [build_config(**kw) for kw in env_kwargs]
    c0 = cfgs[0]
    for b, c in enumerate(cfgs):
        if (c.numerics, c.task, c.max_episode_steps, c.info) != (
            c0.numerics,
            c0.task,
            c0.max_episode_steps,
            c0.info,
        ):
            raise InvalidArgument(
                f"rollout_batch: env {b} ({env_kwargs[b]}) has other numerics, task settings or episode "
                f"length than env 0 ({env_kwargs[0]}); allowed: one grid, task and episode length per batch"
            )
    seeds = [checked_seed(s, f"seeds[{b}]") for b, s in enumerate(seeds)]
    B, limit = len(cfgs), c0.max_episode_steps
    episodes = [draw_episode(c, seeding.np_random(s)[0]) for c, s in zip(cfgs, seeds)]
    sim = Simulator(B, c0.numerics, c0.task, episode_steps=limit)
    params = [start_episode(sim, b, c, e) for b, (c, e) in enumerate(zip(cfgs, episodes))]
    if hasattr(policy, "reset"):
        policy.reset()
    n_rec = limit // record_every + 1
    n1 = sim.n_cells + 1
    rec_t = np.zeros((n_rec, B))
    rec_x = np.zeros((n_rec, B, 3, n1))
    rec_chain = np.zeros((n_rec, B, 4, 3))
    rec_desired = np.zeros((n_rec, B, 3))
    rec_reward = np.zeros((n_rec, B))
    n_taken = np.zeros(B, np.int64)  # rows recorded per env
    last = [None] * B  # an env's final sample when it ended off the record grid
    ended = np.zeros(B, bool)
    end = [None] * B  # (terminated, diverged, events, saturated) at the env's end
    obs = sim.obs.copy()
    state, start = None, np.ones(B, bool)
    k = 0
    for step in range(1, limit + 1):
        if ended.any():
            obs[ended] = 0.0
        action, state = policy.predict(obs, state=state, episode_start=start, deterministic=True)
        start = np.zeros(B, bool)
        a = checked_actions(action, (B, 3))
        if ended.any():
            a = a.copy()
            a[ended] = 0.0
        if not sim.act(a):
            raise not_finite(action)
        status = sim.status
        terminated = ((status == Y.DIVERGED) | (status == Y.UNSAFE)) & ~ended
        done = terminated | ((sim.steps >= limit) & ~ended)
        desired = getattr(policy, "last_command", None)
        chain = sim.last
        if desired is not None:
            desired = np.reshape(desired, (B, -1))[:, :3]
        on_grid = step % record_every == 0
        if on_grid or done.any():
            sample = (sim.t.copy(), sim.x.copy(), chain[:, :4].copy(), sim.reward.copy())
            if on_grid:
                rec_t[k], rec_x[k], rec_chain[k], rec_reward[k] = sample
                rec_desired[k] = chain[:, 0] if desired is None else desired
                k += 1
                n_taken[~ended] = k
            for b in np.flatnonzero(done):
                if not on_grid:
                    d = chain[b, 0] if desired is None else desired[b]
                    last[b] = (sample[0][b], sample[1][b], sample[2][b], d.copy(), sample[3][b])
                end[b] = (bool(terminated[b]), bool(status[b] == Y.DIVERGED), sim.events[b], sim.saturated[b])
        ended |= done
        obs = sim.obs.copy()
        if ended.all():
            break
    out = []
    for b, (cfg, p) in enumerate(zip(cfgs, params)):
        n = n_taken[b]
        t, x, chain, desired, reward = (
            rec_t[:n, b],
            rec_x[:n, b],
            rec_chain[:n, b],
            rec_desired[:n, b],
            rec_reward[:n, b],
        )
        if last[b] is not None:
            t, x, chain, desired, reward = (
                np.concatenate([arr, np.asarray(extra)[None]])
                for arr, extra in zip((t, x, chain, desired, reward), last[b])
            )
        terminated, diverged, events, saturated = end[b]
        traj = Trajectory(
            t=np.ascontiguousarray(t),
            u_desired=np.ascontiguousarray(desired),
            x=np.ascontiguousarray(x),
            u_command=np.ascontiguousarray(chain[:, 0]),
            u_saturated=np.ascontiguousarray(chain[:, 1]),
            u_quantized=np.ascontiguousarray(chain[:, 2]),
            u_applied=np.ascontiguousarray(chain[:, 3]),
            reward=np.ascontiguousarray(reward),
            events=events,
            saturated=saturated,
            z=sim.z(b),
            u_M=np.asarray(cfg.actuators.u_M),
            control_period=cfg.numerics.control_period,
            terminated=terminated,
            diverged=diverged,
            omega=np.asarray(p["omega"]),
            omega_flip_time=np.asarray(cfg.actuators.omega_flip_time, float),
        )
        out.append((traj, p))
    return out
