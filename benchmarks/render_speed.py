"""Frames per second of ``render_mode="rgb_array"`` (RiserVessel-v0 under the tuned AdaptiveFTC).

Steps the env and calls ``env.render()`` every ``--every`` steps; prints the frame size, the
render-only rate (median and mean over frames, full redraws after a change of axis limits
included in the mean) and the rate of a whole recording loop (steps + renders). With
``--video PATH`` it also writes the frames with :func:`riser_gym.render.write_video` and prints
that rate.

    python benchmarks/render_speed.py [--frames 300] [--every 1] [--scenario paper] [--video /tmp/r.mp4]
"""

from __future__ import annotations

import argparse
import time

import gymnasium as gym
import numpy as np

import riser_gym  # noqa: F401  (registers the env)
from baselines.controllers import AdaptiveFTC, PlantInfo


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0], allow_abbrev=False)
    ap.add_argument("--frames", type=int, default=300)
    ap.add_argument("--every", type=int, default=1)
    ap.add_argument("--scenario", default="paper")
    ap.add_argument("--video", default=None)
    a = ap.parse_args(argv)

    env = gym.make("RiserVessel-v0", scenario=a.scenario, render_mode="rgb_array")
    obs, _ = env.reset(seed=0)
    pol = AdaptiveFTC(PlantInfo.from_env(env), "tuned")
    frame = env.render()  # builds the figure (not timed)
    times, frames, start = [], [], np.ones(1, bool)
    t_loop = time.perf_counter()
    k = 0
    while len(times) < a.frames:
        action, _ = pol.predict(obs, episode_start=start)
        start = np.zeros(1, bool)
        obs, _, terminated, truncated, _ = env.step(action)
        k += 1
        if terminated or truncated:
            obs, _ = env.reset()
            start = np.ones(1, bool)
        if k % a.every == 0:
            t0 = time.perf_counter()
            frame = env.render()
            times.append(time.perf_counter() - t0)
            if a.video:
                frames.append(frame)
    t_loop = time.perf_counter() - t_loop
    times = np.asarray(times)
    print(
        f"frame: {frame.shape[1]} x {frame.shape[0]} px, {frame.dtype}, scenario {a.scenario}, "
        f"render every {a.every} step(s)"
    )
    print(
        f"render only: {1 / np.median(times):6.1f} frames/s (median), {1 / times.mean():6.1f} frames/s "
        f"(mean over {len(times)} frames; slowest {1e3 * times.max():.0f} ms)"
    )
    print(f"steps + renders: {len(times) / t_loop:6.1f} frames/s")
    if a.video:
        from riser_gym.render import write_video

        t0 = time.perf_counter()
        n = write_video(frames, a.video, fps=30)
        dt = time.perf_counter() - t0
        print(f"write_video: {n} frames to {a.video} at {n / dt:6.1f} frames/s")
    env.close()


if __name__ == "__main__":
    main()
