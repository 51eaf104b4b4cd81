"""Evidence for the deepwater task (issue 34): the baselines on the realistic preset's current cases.

For each case (``<scenario>~realistic~operating`` and ``~stress``) and controller (``zero`` =
station keeping only, ``pd`` = BoundaryPD, ``ftc`` = AdaptiveFTC with its paper-plant tuning,
``ftc-realistic`` = AdaptiveFTC re-tuned for this riser by ``python -m baselines.tune --plant realistic``;
a trained agent by its run folder or shipped name), one episode per seed from the static start; prints how long it ran, the limit that ended it, and the
mean and peak flex-joint angles, the peak stress ratio, the peak offset and the smallest tension.

    python benchmarks/realistic_task.py [--scenario nominal] [--seeds 0 1] [--seconds 400]
"""

from __future__ import annotations

import argparse

import gymnasium as gym
import numpy as np

import riser_gym  # noqa: F401
from riser_gym.layout import LIMIT_NAMES


def episode(scenario: str, controller: str, seed: int, seconds: float | None) -> dict:
    """One episode of a baseline (by name) or a trained agent (a run folder or a shipped name, on
    the observation it was trained with)."""
    from baselines.controllers import BASELINE_NAMES, make_controller

    if controller in BASELINE_NAMES:
        env = gym.make("RiserVessel-v0", scenario=scenario, episode_seconds=seconds)
        pol = make_controller(controller, env)
    else:
        import agents

        pol = agents.load(controller)
        env = pol.make_env(scenario=scenario, episode_seconds=seconds)
    obs, info = env.reset(seed=seed)
    pol.reset()
    rows, ret = [], 0.0
    while True:
        a, _ = pol.predict(obs, deterministic=True)
        obs, r, te, tr, info = env.step(a)
        ret += r
        rows.append(
            [info[k] for k in ("angle_top", "angle_bottom", "stress_ratio", "offset_pct", "tension_min")]
        )
        if te or tr:
            break
    a = np.asarray(rows)
    return {
        "t": info["t"],
        "end": LIMIT_NAMES[info["limit"]] if te else "time",
        "top mean/peak": (a[:, 0].mean(), a[:, 0].max()),
        "bottom mean/peak": (a[:, 1].mean(), a[:, 1].max()),
        "stress peak": a[:, 2].max(),
        "offset peak %": a[:, 3].max(),
        "T_min kN": a[:, 4].min() / 1e3,
        "return": ret,
    }


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--scenario", default="nominal", help="base scenario (actuator chain)")
    ap.add_argument("--seeds", type=int, nargs="+", default=[0])
    ap.add_argument("--seconds", type=float, default=None, help="default: the preset's 400 s")
    ap.add_argument("--controllers", nargs="+", default=["zero", "pd", "ftc", "ftc-realistic"])
    a = ap.parse_args(argv)
    print(
        "| case | controller | seed | t [s] | end | top angle mean / peak [deg] | bottom angle mean / peak "
        "[deg] | peak stress / yield | peak offset [% depth] | min tension [kN] | return |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    for case in ("operating", "stress"):
        scen = f"{a.scenario}~realistic~{case}"
        for c in a.controllers:
            for s in a.seeds:
                e = episode(scen, c, s, a.seconds)
                print(
                    f"| {scen} | {c} | {s} | {e['t']:.1f} | {e['end']} | {e['top mean/peak'][0]:.2f} / "
                    f"{e['top mean/peak'][1]:.2f} | {e['bottom mean/peak'][0]:.2f} / {e['bottom mean/peak'][1]:.2f} | "
                    f"{e['stress peak']:.3f} | {e['offset peak %']:.2f} | {e['T_min kN']:.0f} | {e['return']:.0f} |",
                    flush=True,
                )


if __name__ == "__main__":
    main()
