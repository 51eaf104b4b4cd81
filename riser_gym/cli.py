"""``riser-gym`` console command: simulate, figures, benchmark, train, tune.

``simulate`` needs only the core install; ``benchmark`` and ``train`` need the ``[rl]`` extra.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path


def _kv(items):
    """Parse ``key=value`` pairs (values as Python literals where possible)."""
    import ast

    out = {}
    for it in items or []:
        if "=" not in it:
            raise SystemExit(f"--set expects key=value, got {it!r}")
        k, v = it.split("=", 1)
        try:
            out[k] = ast.literal_eval(v)
        except (ValueError, SyntaxError):
            out[k] = v
    return out


def cmd_simulate(a):
    import gymnasium as gym
    import numpy as np

    import riser_gym  # noqa: F401
    from agents.policies import is_agent, load_agent
    from baselines.controllers import make_controller
    from riser_gym.evaluation import is_import_path, load_controller
    from riser_gym.metrics import episode_metrics, rollout

    if is_import_path(a.controller):  # your own controller: importing it runs its module (the opt-in)
        from baselines.controllers import PlantInfo

        env = gym.make("RiserVessel-v0", **{"include_action": True, "scenario": a.scenario,
                                            "episode_seconds": a.seconds, **_kv(a.set)})  # as the benchmark's
        policy = load_controller(a.controller, PlantInfo.from_env(env))
    elif is_agent(a.controller):

        policy = load_agent(a.controller)
        env = gym.make("RiserVessel-v0", **{**policy.env_kwargs, "scenario": a.scenario,
                                            "episode_seconds": a.seconds, **_kv(a.set)})
    else:
        env = gym.make("RiserVessel-v0", scenario=a.scenario, episode_seconds=a.seconds, **_kv(a.set))
        policy = make_controller(a.controller, env)
    traj = rollout(policy, env, seed=a.seed)
    m = episode_metrics(traj, t0=min(100.0, a.seconds / 2))
    peak = np.abs(traj.x[:, :, :]).max(axis=(0, 2))
    print(f"scenario {a.scenario}, controller {a.controller}, seed {a.seed}, omega {traj.omega.tolist()}, "
          f"{traj.t[-1]:.1f} s{' (terminated)' if traj.terminated else ''}")
    print(f"  peak deflection   f {peak[0]:.3f} m   g {peak[1]:.3f} m   h {peak[2]:.3f} m")
    print(f"  RMS over riser, t >= {min(100.0, a.seconds / 2):g} s: f {m['rms_f']:.3f} m   "
          f"g {m['rms_g']:.3f} m   h {m['rms_h']:.3f} m")
    print(f"  control effort    {m['control_energy']:.3e} N^2 s, peak |u_d|/u_M {m['peak_u_over_uM']:.2f}, "
          f"saturated {100 * m['saturation_fraction']:.1f} % of samples")
    print(f"  quantizer events  {traj.events.tolist()} ({m['quantizer_events_per_s']:.2f} /s)")
    print(f"  episode return    {m['return']:.1f}")
    if a.out:
        from baselines.figures import plot_episode

        plot_episode(traj, a.out, title=f"{a.scenario} / {a.controller}")
        print(f"  figure            {a.out}")


def cmd_figures(a):
    from baselines.figures import paper_figures

    for p in paper_figures(a.out, seed=a.seed):
        print(p)


def cmd_benchmark(a):
    ctrls = a.controllers.split(",") if a.controllers else None
    scen = a.scenarios.split(",") if a.scenarios else None
    try:
        from agents.benchmark import benchmark

        benchmark(a.out, controllers=ctrls, scenarios=scen, seeds=a.seeds, episode_seconds=a.seconds,
                  workers=a.workers, quick=a.quick, progress=not a.no_progress, resume=a.resume, force=a.force)
    except KeyboardInterrupt as e:
        msg = str(e) if type(e).__name__ == "BenchmarkInterrupted" else "interrupted before any episode ran"
        print(f"riser-gym: {msg}", file=sys.stderr)
        raise SystemExit(130) from None
    print((Path(a.out) / "summary.md").read_text())
    print(f"wrote {a.out}/episodes.csv, results.json, summary.md, bars.png, timeseries_*.png, trajectories/")


def cmd_train(a):
    from agents.train import TrainingInterrupted, train

    ekw = None
    if a.scenario or a.set:
        from agents.train import load_env_kwargs

        ekw = load_env_kwargs()
        if a.scenario:
            ekw["scenario"] = a.scenario
        ekw.update(_kv(a.set))
    resume = a.resume is not None
    run = a.resume if isinstance(a.resume, str) else (a.out or f"runs/{a.algo or 'ppo'}")
    if isinstance(a.resume, str) and a.out and Path(a.out) != Path(a.resume):
        raise ValueError(f"--out {a.out} and --resume {a.resume} name different runs; give one of them")
    try:
        out = train(a.algo, out=run, timesteps=a.timesteps, seed=a.seed, config=a.config, env_kwargs=ekw,
                    n_envs=a.n_envs, eval_freq=a.eval_freq, checkpoint_freq=a.checkpoint_freq,
                    tensorboard=a.tensorboard, resume=resume, force=a.force, progress=not a.no_progress)
    except TrainingInterrupted as e:
        print(f"riser-gym: training interrupted at step {e.timesteps}; saved {e.run} (loadable); "
              f"resume with: riser-gym train --resume {e.run}", file=sys.stderr, flush=True)
        raise SystemExit(130) from None
    print(f"saved {out}/policy.safetensors, normalization.json, config.json, curve.png")


def cmd_train_sign(a):
    from agents.sign_adaptive import train

    out = train(a.out, base=a.base, window=a.window, iterations=a.iterations, n_envs=a.n_envs, force=a.force)
    print(f"saved {out}/estimator.pt, config.json")


def cmd_convert_run(a):
    from agents.serialization import convert_legacy_run

    out = convert_legacy_run(a.run, a.out, trust_pickle=a.trust_pickle)
    print(f"converted {a.run} -> {out} (policy.safetensors, normalization.json, config.json)")


def cmd_tune(a):
    from baselines.tune import main as tune_main

    tune_main(["--out", a.out] + (["--quick"] if a.quick else []))


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="riser-gym", description=__doc__)
    sub = p.add_subparsers(dest="cmd", required=True)

    s = sub.add_parser("simulate", help="run one episode with a controller, print a summary, write a figure")
    s.add_argument("--scenario", default="paper")
    s.add_argument("--controller", default="ftc", help="zero, pd, ftc, ftc-table1, a shipped agent (ppo, sac, ppo_sign, sac_sign, "
                        "ppo_known, sac_known) or a run folder path (./run, runs/ppo)")
    s.add_argument("--seed", type=int, default=0)
    s.add_argument("--seconds", type=float, default=200.0)
    s.add_argument("--out", default="simulation.png", help="figure path ('' for none)")
    s.add_argument("--set", nargs="*", help="env keyword overrides, e.g. T=8.11e7 omega=(-1,1,1)")
    s.set_defaults(fn=cmd_simulate)

    f = sub.add_parser("figures", help="reproduce the paper's Figs. 3-14 as PNG files")
    f.add_argument("--out", default="figures")
    f.add_argument("--seed", type=int, default=0)
    f.set_defaults(fn=cmd_figures)

    b = sub.add_parser("benchmark", help="learned vs Nussbaum control over the scenario suite")
    b.add_argument("--out", default="benchmark_results")
    b.add_argument("--controllers", default=None, help="comma list (default: zero,pd,ftc,ppo,sac,ppo_sign,sac_sign,ppo_known)")
    b.add_argument("--scenarios", default=None, help="comma list (default: the whole suite)")
    b.add_argument("--seeds", type=int, default=None, help="default 5")
    b.add_argument("--seconds", type=float, default=None, help="episode length [s], default 200")
    b.add_argument("--workers", type=int, default=None)
    b.add_argument("--quick", action="store_true", help="2 scenarios, 1 seed, 30 s (CI)")
    b.add_argument("--no-progress", action="store_true")
    g = b.add_mutually_exclusive_group()
    g.add_argument("--resume", action="store_true",
                   help="finish the interrupted run in --out (settings from its run.json)")
    g.add_argument("--force", action="store_true",
                   help="delete the benchmark's own files in --out first (other files stay)")
    b.set_defaults(fn=cmd_benchmark)

    t = sub.add_parser("train", help="train PPO or SAC on the batched env (SB3)")
    t.add_argument("--algo", choices=["ppo", "sac"], default=None, help="default ppo (a resumed run: its own)")
    t.add_argument("--scenario", default=None)
    t.add_argument("--timesteps", type=float, default=None,
                   help="the run's total steps (default: n_timesteps of the YAML; resumed: the run's budget)")
    t.add_argument("--config", default=None, help="rl-zoo3 YAML (default agents/configs/<algo>.yml)")
    t.add_argument("--n-envs", type=int, default=None)
    t.add_argument("--seed", type=int, default=None, help="default 0")
    t.add_argument("--out", default=None, help="run folder (default runs/<algo>)")
    t.add_argument("--eval-freq", type=int, default=None, help="steps between evaluations (default 50000; 0: none)")
    t.add_argument("--checkpoint-freq", type=int, default=None,
                   help="steps between checkpoints (default 200000; 0: none)")
    t.add_argument("--tensorboard", default=None, help="TensorBoard log folder")
    t.add_argument("--resume", nargs="?", const=True, default=None, metavar="RUN",
                   help="continue the run in RUN (or --out): its latest state, with its own settings")
    t.add_argument("--force", action="store_true", help="delete the results of a run already in --out first")
    t.add_argument("--set", nargs="*", help="env keyword overrides")
    t.add_argument("--no-progress", action="store_true")
    t.set_defaults(fn=cmd_train)

    e = sub.add_parser("train-sign", help="train the sign estimator that lifts a known-direction policy "
                                          "(DAgger; agents/sign_adaptive.py)")
    e.add_argument("--base", default="ppo_known", help="known-direction agent (shipped name or run folder path)")
    e.add_argument("--out", default="runs/sign_adaptive")
    e.add_argument("--iterations", type=int, default=4)
    e.add_argument("--n-envs", type=int, default=64)
    e.add_argument("--window", type=int, default=32)
    e.add_argument("--force", action="store_true", help="delete the results already in --out first")
    e.set_defaults(fn=cmd_train_sign)

    c = sub.add_parser("convert-run", help="convert a legacy pickle-based run folder (model.zip, "
                                           "vecnormalize.pkl) to the safe format")
    c.add_argument("run", metavar="LEGACY_DIR")
    c.add_argument("--out", required=True, metavar="NEW_DIR", help="new folder for the converted run")
    c.add_argument("--trust-pickle", action="store_true",
                   help="required: reading the legacy files unpickles them, which can run code from that folder")
    c.set_defaults(fn=cmd_convert_run)

    u = sub.add_parser("tune", help="rerun the AdaptiveFTC gain search")
    u.add_argument("--out", default="tune_results.json")
    u.add_argument("--quick", action="store_true")
    u.set_defaults(fn=cmd_tune)
    return p


def main(argv=None):
    args = build_parser().parse_args(argv)
    try:
        args.fn(args)
    except ValueError as e:
        print(f"riser-gym: error: {e}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
