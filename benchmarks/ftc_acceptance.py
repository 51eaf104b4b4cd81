"""Full-length acceptance cases of AdaptiveFTC against ZeroControl (and BoundaryPD), 200 s each.

The "paper" scenario with omega = +1 and omega = -1 (fixed), then sign_flip and
intermittent_fault (omega = +1 and -1). Prints a Markdown table: RMS deflection over the riser
and over t in [100, 200] s per direction, its reduction against ZeroControl, the RMS about the
time mean (vibration), the peak command over u_M and the quantizer events per second.

    python benchmarks/ftc_acceptance.py
"""

from __future__ import annotations

import gymnasium as gym

import riser_gym  # noqa: F401
from baselines.controllers import AdaptiveFTC, BoundaryPD, PlantInfo, ZeroControl
from riser_gym.metrics import episode_metrics, rollout

CASES = [
    ("paper", (1, 1, 1)),
    ("paper", (-1, -1, -1)),
    ("sign_flip", None),
    ("intermittent_fault", (1, 1, 1)),
    ("intermittent_fault", (-1, -1, -1)),
]


def main():
    print(
        "| scenario | omega | controller | RMS f [m] | RMS g [m] | RMS h [m] | reduction f / g / h | "
        "vib. RMS f (reduction) | max |u_d|/u_M | quant. ev/s | terminated |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    for scen, om in CASES:
        kw = {} if om is None else {"omega": om}
        env = gym.make("RiserVessel-v0", scenario=scen, **kw)
        plant = PlantInfo.from_env(env)
        z = episode_metrics(rollout(ZeroControl(plant), env, seed=0))
        omega_txt = "+1 -> -1 at 100 s" if om is None else f"{om[0]:+d}"
        for name, ctrl in (
            ("ZeroControl", ZeroControl(plant)),
            ("AdaptiveFTC tuned", AdaptiveFTC(plant, "tuned")),
            ("BoundaryPD", BoundaryPD(plant)),
        ):
            m = z if name == "ZeroControl" else episode_metrics(rollout(ctrl, env, seed=0))
            red = " / ".join(f"{100 * (1 - m[f'rms_{d}'] / z[f'rms_{d}']):.0f} %" for d in "fgh")
            vib = 100 * (1 - m["vib_rms_f"] / z["vib_rms_f"])
            print(
                f"| {scen} | {omega_txt} | {name} | {m['rms_f']:.3f} | {m['rms_g']:.3f} | {m['rms_h']:.3f} | "
                f"{red} | {m['vib_rms_f']:.3f} ({vib:.0f} %) | {m['peak_u_over_uM']:.2f} | "
                f"{m['quantizer_events_per_s']:.1f} | {m['terminated']} |"
            )


if __name__ == "__main__":
    main()
