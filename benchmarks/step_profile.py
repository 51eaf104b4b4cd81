"""Where one single-env step goes: timeit of each part of ``RiserVesselEnv.step`` (n_cells 20).

Each line is the minimum over ``--repeat`` runs of ``--number`` calls (the minimum is the least
disturbed by other work on a shared machine), in microseconds per call. The parts add up to the
unwrapped step up to the few Python operations between them; the wrapped step adds the three
wrappers of ``gym.make`` (TimeLimit, PassiveEnvChecker, OrderEnforcing).

    python benchmarks/step_profile.py [--number 50000] [--repeat 15]
"""

from __future__ import annotations

import argparse
import os
import timeit


def main():
    ap = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter, allow_abbrev=False
    )
    ap.add_argument("--number", type=int, default=50000)
    ap.add_argument("--repeat", type=int, default=15)
    args = ap.parse_args()
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    import gymnasium as gym
    import numpy as np

    import riser_gym  # noqa: F401
    from riser_gym.env import checked_actions
    from riser_gym.info import full_info_and_reward, info_and_reward

    cart = gym.make("CartPole-v1")
    cart.reset(seed=0)

    def cart_step():
        if any(cart.step(0)[2:4]):
            cart.reset()

    env = gym.make("RiserVessel-v0")
    env.reset(seed=0)
    a = np.zeros(3, np.float32)
    env.step(a)
    u = env.unwrapped
    sim, row = u.sim, u._info_row
    compiled = u._acts[a.dtype]
    parts = [
        ("CartPole-v1 step (gym.make, with its resets)", cart_step),
        ("RiserVessel-v0 step (gym.make)", lambda: env.step(a)),
        ("  unwrapped RiserVesselEnv.step", lambda: u.step(a)),
        ("    action check (checked_actions)", lambda: checked_actions(a, (3,))),
        ("    kernel call, compiled entry (what step uses)", lambda: compiled(a)),
        ("    kernel call through numba's dispatcher", lambda: sim.act(a)),
        ("    info='standard' dict", lambda: info_and_reward(row)),
        ("    info='full' dict", lambda: full_info_and_reward(row)),
        ("    observation copy", lambda: u._obs_row.copy()),
    ]
    print(f"{'part':<50} {'us/call':>8}")
    for name, fn in parts:
        fn()
        t = min(timeit.repeat(fn, number=args.number, repeat=args.repeat)) / args.number
        print(f"{name:<50} {t * 1e6:>8.3f}")


if __name__ == "__main__":
    main()
