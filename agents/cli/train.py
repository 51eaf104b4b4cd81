"""``riser-gym train``."""

from __future__ import annotations

import sys
from pathlib import Path

from agents.cli.common import TRAIN_ALGOS, command, parse_set, scenario, scenario_names


def run(a):
    from agents.training.train import TrainingInterrupted, train

    ekw = None
    if a.scenario or a.set:
        from agents.training.config import load_env_kwargs

        ekw = load_env_kwargs()
        if a.scenario:
            ekw["scenario"] = a.scenario
        ekw.update(parse_set(a.set))
    resume = a.resume is not None
    run = a.resume if isinstance(a.resume, str) else (a.out or f"runs/{a.algo or 'ppo'}")
    if isinstance(a.resume, str) and a.out and Path(a.out) != Path(a.resume):
        raise ValueError(f"--out {a.out} and --resume {a.resume} name different runs; give one of them")
    try:
        out = train(
            a.algo,
            out=run,
            timesteps=a.timesteps,
            budget_s=a.budget_seconds,
            seed=a.seed,
            config=a.config,
            env_kwargs=ekw,
            n_envs=a.n_envs,
            eval_freq=a.eval_freq,
            checkpoint_freq=a.checkpoint_freq,
            tensorboard=a.tensorboard,
            resume=resume,
            force=a.force,
            progress=not a.no_progress,
            init_from=a.init_from,
        )
    except TrainingInterrupted as e:
        print(
            f"riser-gym: training interrupted at step {e.timesteps} of {e.total}; saved {e.run} "
            f"(loadable); resume with: {e.resume_command()}",
            file=sys.stderr,
            flush=True,
        )
        raise SystemExit(130) from None
    print(f"saved {out}/policy.safetensors, normalization.json, config.json, curve.png")


def add(sub) -> None:
    scen = scenario_names()
    t = command(
        sub,
        "train",
        "train PPO, SAC (Stable-Baselines3; SAC also on SBX's JAX learner: library: sbx in the config) or "
        "RecurrentPPO (sb3-contrib, ppo_lstm) on the batched env; --budget-seconds S stops after S "
        "seconds of training (a wall-clock budget); Ctrl-C saves a resumable run",
    )
    t.add_argument(
        "--algo", choices=TRAIN_ALGOS, default=None, help="algorithm (default ppo; a resumed run: its own)"
    )
    t.add_argument(
        "--scenario",
        default=None,
        type=scenario,
        metavar="NAME",
        help=f"training scenario (default: agents/configs/env.yml, 'paper'): {', '.join(scen)}",
    )
    t.add_argument(
        "--timesteps",
        type=float,
        default=None,
        help="the run's total steps (default: n_timesteps of the YAML; resumed: the run's budget)",
    )
    t.add_argument(
        "--budget-seconds",
        type=float,
        default=None,
        metavar="SECONDS",
        help="wall-clock budget: stop once the run has trained this many seconds, periodic evaluations "
        "not counted, and save it (default: wall_budget_s of the YAML, else none; whichever of it and "
        "--timesteps comes first ends the run); the run stays resumable with a larger budget",
    )
    t.add_argument("--config", default=None, help="rl-zoo3 YAML (default agents/configs/<algo>.yml)")
    t.add_argument("--n-envs", type=int, default=None, help="parallel envs (default: n_envs of the YAML)")
    t.add_argument("--seed", type=int, default=None, help="training seed (default 0)")
    t.add_argument("--out", default=None, help="run folder (default runs/<algo>)")
    t.add_argument(
        "--eval-freq", type=int, default=None, help="steps between evaluations (default 50000; 0: none)"
    )
    t.add_argument(
        "--checkpoint-freq",
        type=int,
        default=None,
        help="steps between checkpoints (default 200000; 0: none)",
    )
    t.add_argument("--tensorboard", default=None, help="TensorBoard log folder (needs tensorboard installed)")
    t.add_argument(
        "--resume",
        nargs="?",
        const=True,
        default=None,
        metavar="RUN",
        help="continue the run in RUN (or --out): its latest state, with its own settings",
    )
    t.add_argument("--force", action="store_true", help="delete the results of a run already in --out first")
    t.add_argument(
        "--init-from",
        default=None,
        metavar="RUN",
        help="start the policy and normalisation from this run's final agent (or its best/): the same "
        "algorithm, network and observation; a new run only (a config's init_log_std resets its "
        "action noise)",
    )
    t.add_argument("--set", nargs="*", metavar="KEY=VALUE", default=None, help="env keyword overrides")
    t.add_argument("--no-progress", action="store_true", help="no progress bar")
    t.set_defaults(fn=run)
