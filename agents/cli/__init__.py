"""The ``riser-gym`` console command (``python -m agents.cli``): simulate, figures, benchmark,
train, train-sign, convert-run, sweep, dataset, tune. Every input is checked before any work starts."""

from __future__ import annotations

import argparse
import shlex
import sys
from pathlib import Path

from agents.policy.agent import SHIPPED
from riser_gym.errors import MissingExtra


def _kv(items):
    """Parse ``key=value`` pairs (values as Python literals where possible)."""
    import ast

    out = {}
    for it in items or []:
        if "=" not in it:
            raise ValueError(f"--set {it!r} is invalid; allowed: key=value pairs, e.g. T=8.11e7")
        k, v = it.split("=", 1)
        try:
            out[k] = ast.literal_eval(v)
        except (ValueError, SyntaxError):
            out[k] = v
    return out


def _figure_path(out: str) -> Path | None:
    """The figure file of ``simulate --out`` checked before the episode runs (None: no figure)."""
    if not out:
        return None
    path = Path(out)
    if path.is_dir():
        raise ValueError(
            f"--out {out} is a folder; allowed: a figure file path such as {path / 'simulation.png'}"
        )
    if path.suffix.lower() not in (".png", ".pdf", ".svg"):
        raise ValueError(f"--out {out} has no figure suffix; allowed: a path ending in .png, .pdf or .svg")
    _writable_parent(path, "--out")
    return path


def _writable_parent(path: Path, what: str) -> None:
    import os

    parent = path.resolve().parent
    if not parent.is_dir():
        raise ValueError(f"{what} {path}: folder {parent} does not exist")
    if not os.access(parent, os.W_OK):
        raise ValueError(f"{what} {path}: folder {parent} is not writable")


def _simulate_policy(a, overrides):
    """(policy, env) for ``simulate``: the controller name checked before anything runs."""
    import gymnasium as gym

    from agents.policy.loading import SHIPPED, is_path
    from baselines.controllers import CONTROLLERS, PlantInfo, make_controller
    from riser_gym.policy import is_import_path, load_controller, refuse_file_path

    base = {"scenario": a.scenario, "episode_seconds": a.seconds}
    refuse_file_path(a.controller)
    if is_import_path(a.controller):  # your own controller: importing it runs its module (the opt-in)
        env = gym.make(
            "RiserVessel-v0", **{"include_action": True, **base, **overrides}
        )  # as the benchmark's
        return load_controller(a.controller, PlantInfo.from_env(env)), env
    if a.controller in CONTROLLERS or a.controller == "ftc-table1":
        env = gym.make("RiserVessel-v0", **base, **overrides)
        return make_controller(a.controller, env), env
    if a.controller in SHIPPED or is_path(a.controller):
        from agents.policy.loading import limit_torch_threads, load_agent

        limit_torch_threads()  # as in the benchmark's workers
        policy = load_agent(a.controller)
        return policy, gym.make("RiserVessel-v0", **{**policy.env_kwargs, **base, **overrides})
    raise ValueError(f"--controller {a.controller!r} is unknown; allowed: {CONTROLLER_HELP}")


def cmd_simulate(a):
    import numpy as np

    import riser_gym  # noqa: F401
    from riser_gym.metrics import episode_metrics, rms_start, rollout

    overrides = _kv(a.set)
    for key, option in (("scenario", "--scenario"), ("episode_seconds", "--seconds")):
        if key in overrides:
            raise ValueError(f"--set {key}={overrides[key]!r}: {key} has its own option; allowed: {option}")
    figure = _figure_path(a.out)
    if a.video:
        from riser_gym.render import require_video

        try:
            require_video()
        except ImportError as e:
            raise ValueError(f"--video needs the [video] extra: {e}") from None
        _writable_parent(Path(a.video), "--video")
        if a.video_every < 1:
            raise ValueError(f"--video-every {a.video_every} is invalid; allowed: an integer >= 1")
    from baselines.figures import omega_text

    policy, env = _simulate_policy(a, overrides)
    traj = rollout(policy, env, seed=a.seed)
    m = episode_metrics(traj, t0=rms_start(a.seconds))
    peak = np.abs(traj.x[:, :, :]).max(axis=(0, 2))
    print(
        f"scenario {a.scenario}, controller {a.controller}, seed {a.seed}, "
        f"omega {omega_text(traj.omega, traj.omega_flip_time)}, "
        f"{traj.t[-1]:.1f} s{' (terminated)' if traj.terminated else ''}"
    )
    print(f"  peak deflection   f {peak[0]:.3f} m   g {peak[1]:.3f} m   h {peak[2]:.3f} m")
    print(
        f"  RMS over riser, t >= {rms_start(a.seconds):g} s: f {m['rms_f']:.3f} m   "
        f"g {m['rms_g']:.3f} m   h {m['rms_h']:.3f} m"
    )
    print(
        f"  control effort    {m['control_energy']:.3e} N^2 s, peak |u_d|/u_M {m['peak_u_over_uM']:.2f}, "
        f"saturated {100 * m['saturation_fraction']:.1f} % of samples"
    )
    print(f"  quantizer events  {traj.events.tolist()} ({m['quantizer_events_per_s']:.2f} /s)")
    print(f"  episode return    {m['return']:.1f}")
    if figure is not None:
        from baselines.figures import plot_episode

        plot_episode(traj, figure, title=f"{a.scenario} / {a.controller}")
        print(f"  figure            {figure}")
    if a.video:
        import gymnasium as gym

        from riser_gym.render import record_episode

        venv = gym.make("RiserVessel-v0", render_mode="rgb_array", **env.unwrapped.spec.kwargs)
        rec = record_episode(venv, policy, a.video, seed=a.seed, every=a.video_every)
        print(f"  video             {a.video} ({rec['frames']} frames)")


def cmd_figures(a):
    from baselines.figures import paper_figures

    if Path(a.out).exists() and not Path(a.out).is_dir():
        raise ValueError(f"--out {a.out} is a file; allowed: a folder (it is created if missing)")
    for p in paper_figures(a.out, seed=a.seed):
        print(p)


def cmd_benchmark(a):
    ctrls = [c.strip() for c in a.controllers.split(",")] if a.controllers else None
    scen = [c.strip() for c in a.scenarios.split(",")] if a.scenarios else None
    try:
        from agents.bench.benchmark import benchmark

        benchmark(
            a.out,
            controllers=ctrls,
            scenarios=scen,
            seeds=a.seeds,
            episode_seconds=a.seconds,
            workers=a.workers,
            quick=a.quick,
            progress=not a.no_progress,
            resume=a.resume,
            force=a.force,
            backend=a.backend,
            address=a.address,
        )
    except KeyboardInterrupt as e:
        msg = str(e) if type(e).__name__ == "BenchmarkInterrupted" else "interrupted before any episode ran"
        print(f"riser-gym: {msg}", file=sys.stderr)
        raise SystemExit(130) from None
    print((Path(a.out) / "summary.md").read_text())
    print(f"wrote {a.out}/episodes.csv, results.json, summary.md, bars.png, timeseries_*.png, trajectories/")


def cmd_sweep(a):
    from agents.studies.sweep import parse_grid, parse_seeds, sweep

    try:
        sweep(
            a.out,
            algo=a.algo,
            seeds=parse_seeds(a.seeds),
            grid=parse_grid(a.set),
            timesteps=a.timesteps,
            eval_seeds=a.eval_seeds,
            eval_scenario=a.eval_scenario,
            eval_seconds=a.eval_seconds,
            metric=a.metric,
            workers=a.workers,
            address=a.address,
            resume=a.resume,
            force=a.force,
        )
    except KeyboardInterrupt:
        print(
            f"riser-gym: sweep interrupted; resume with: riser-gym sweep --resume --out {a.out}",
            file=sys.stderr,
        )
        raise SystemExit(130) from None


def cmd_dataset(a):
    from agents.studies.dataset import make_dataset

    ds = make_dataset(
        a.controller,
        a.scenario,
        episodes=a.episodes,
        episode_seconds=a.seconds,
        seed=a.seed,
        noise=a.noise,
        dataset_id=a.id,
        out=a.out,
        ref_episodes=a.ref_episodes,
        force=a.force,
        progress=not a.no_progress,
    )
    meta = ds.storage.metadata
    print(
        f"wrote Minari dataset {meta['dataset_id']} ({ds.total_episodes} episodes, {ds.total_steps} steps) in "
        f"{ds.spec.data_path}; ref_min_score {meta['ref_min_score']:.1f} (ZeroControl), ref_max_score "
        f"{meta['ref_max_score']:.1f}; load it with minari.load_dataset({meta['dataset_id']!r})"
    )


def cmd_train(a):
    from agents.training.train import TrainingInterrupted, train

    ekw = None
    if a.scenario or a.set:
        from agents.training.config import load_env_kwargs

        ekw = load_env_kwargs()
        if a.scenario:
            ekw["scenario"] = a.scenario
        ekw.update(_kv(a.set))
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


def cmd_train_sign(a):
    from agents.training.sign_estimator import train

    out = train(
        a.out,
        base=a.base,
        window=a.window,
        iterations=a.iterations,
        n_envs=a.n_envs,
        seed=a.seed,
        force=a.force,
    )
    print(f"saved {out}/estimator.pt, config.json")


def cmd_distill(a):
    from agents.training.distill import distill

    over = {} if a.budget_seconds is None else {"budget_s": a.budget_seconds}
    out = distill(a.teacher, a.out, seed=a.seed, config=a.config, force=a.force, **over)
    print(f"saved {out}/policy.safetensors, normalization.json, config.json, evaluations.npz")


def cmd_convert_run(a):
    from agents.training.run_state import convert_legacy_run

    out = convert_legacy_run(a.run, a.out, trust_pickle=a.trust_pickle)
    print(f"converted {a.run} -> {out} (policy.safetensors, normalization.json, config.json)")


def cmd_tune(a):
    try:
        from baselines.tune import main as tune_main

        flags = [f for f, on in (("--quick", a.quick), ("--resume", a.resume), ("--force", a.force)) if on]
        tune_main(["--out", a.out, *flags])
    except KeyboardInterrupt:
        from baselines.tune import episodes_log

        print(
            f"riser-gym: tune interrupted; {a.out} not written; the finished episodes are in "
            f"{episodes_log(a.out)}; continue with: riser-gym tune --resume --out {shlex.quote(a.out)}"
            + (" --quick" if a.quick else ""),
            file=sys.stderr,
        )
        raise SystemExit(130) from None


DESCRIPTION = """riser-gym: boundary vibration control of a 3-D marine riser (Gymnasium env RiserVessel-v0).

simulate and figures need only the core install; benchmark, train, train-sign, distill and convert-run
need the [rl] extra (pip install -e ".[rl]"); benchmark --backend ray and sweep the [ray] extra,
dataset the [dataset] extra."""


class _Formatter(argparse.RawDescriptionHelpFormatter):
    """Help with each option's default (unless the help states it or there is none)."""

    def _get_help_string(self, action):
        text = action.help or ""
        if "default" not in text and not any(action.default is v for v in (None, False, argparse.SUPPRESS)):
            text += " (default: %(default)s)"
        return text


def _modifier_help() -> str:
    from riser_gym.scenarios import MODIFIERS, RANDOM_MODIFIER

    return ", ".join(f"~{m}" for m in [*MODIFIERS, RANDOM_MODIFIER])


def _scenario_names() -> list[str]:
    from riser_gym.scenarios import SCENARIOS

    return list(SCENARIOS)


def _scenario(text: str) -> str:
    """argparse type: a scenario name with optional plant modifiers (``paper~realistic``)."""
    from riser_gym.errors import InvalidArgument
    from riser_gym.scenarios import split_scenario

    try:
        split_scenario(text)
    except InvalidArgument as e:
        raise argparse.ArgumentTypeError(str(e)) from None
    return text


def _suite_names() -> list[str]:
    from riser_gym.scenarios import BENCHMARK_SUITE

    return list(BENCHMARK_SUITE)


#: the algorithms of ``riser-gym train`` and ``sweep`` (agents.training.train.ALGOS; named here so that the
#: parser does not import torch; tests/test_cli.py checks they agree)
TRAIN_ALGOS = ("ppo", "sac", "ppo_lstm")

CONTROLLER_HELP = (
    "a baseline (zero, pd, ftc, ftc-table1), a shipped agent ("
    + ", ".join(SHIPPED)
    + "), a run folder given as a path (./run, runs/ppo) or your own controller as module:attr "
    "(imports that module)"
)


def build_parser() -> argparse.ArgumentParser:
    from agents.bench.registry import CONTROLLERS as BENCHMARK_CONTROLLERS
    from riser_gym import __version__

    # allow_abbrev=False: a misspelt long option (--resum) is an error, not another option
    p = argparse.ArgumentParser(
        prog="riser-gym", description=DESCRIPTION, formatter_class=_Formatter, allow_abbrev=False
    )
    p.add_argument("--version", action="version", version=f"riser-gym {__version__}")
    sub = p.add_subparsers(dest="cmd", required=True, metavar="COMMAND")

    def command(name, help_, **kw):
        return sub.add_parser(
            name, help=help_, description=help_, formatter_class=_Formatter, allow_abbrev=False, **kw
        )

    scen = _scenario_names()
    s = command(
        "simulate", "run one episode with a controller, print a summary, write a figure (and a video)"
    )
    s.add_argument(
        "--scenario",
        default="paper",
        type=_scenario,
        metavar="NAME",
        help=f"one of {', '.join(scen)}, optionally with plant modifiers ({_modifier_help()})",
    )
    s.add_argument("--controller", default="ftc", help=CONTROLLER_HELP)
    s.add_argument("--seed", type=int, default=0, help="reset seed (draws omega's sign in 'paper')")
    s.add_argument("--seconds", type=float, default=200.0, help="episode length [s]")
    s.add_argument("--out", default="simulation.png", help="figure file (.png, .pdf or .svg; '' for none)")
    s.add_argument(
        "--video",
        default=None,
        metavar="FILE.mp4",
        help="also write a video of the episode (needs pip install -e '.[video]')",
    )
    s.add_argument(
        "--video-every", type=int, default=2, metavar="K", help="draw every K-th step in the video"
    )
    s.add_argument(
        "--set",
        nargs="*",
        metavar="KEY=VALUE",
        default=None,
        help="env keyword overrides, e.g. T=8.11e7 'omega=(-1,1,1)' (values as Python literals)",
    )
    s.set_defaults(fn=cmd_simulate)

    f = command("figures", "reproduce the paper's Figs. 3-14 for this model as PNG files")
    f.add_argument("--out", default="figures", help="output folder")
    f.add_argument("--seed", type=int, default=0, help="reset seed")
    f.set_defaults(fn=cmd_figures)

    b = command("benchmark", "learned vs Nussbaum control over the scenario suite (resumable)")
    b.add_argument(
        "--out",
        default="benchmark_results",
        help="output folder (refused if it holds results, unless --resume or --force)",
    )
    b.add_argument(
        "--controllers",
        default=None,
        metavar="LIST",
        help="comma list, each " + CONTROLLER_HELP + " (default: " + ",".join(BENCHMARK_CONTROLLERS) + ")",
    )
    b.add_argument(
        "--scenarios",
        default=None,
        metavar="LIST",
        help="comma list of suite scenarios (default: all of them): "
        + ", ".join(_suite_names()).replace("%", "%%"),
    )
    b.add_argument(
        "--seeds",
        type=int,
        default=None,
        help="seeds per scenario and controller: 0..N-1, randomised scenarios from 1e8 (default 10)",
    )
    b.add_argument("--seconds", type=float, default=None, help="episode length [s] (default 200)")
    b.add_argument(
        "--workers",
        type=int,
        default=None,
        help="processes, or local Ray CPUs (default: min(2, CPU count); on a Ray cluster: all episodes "
        "in flight)",
    )
    b.add_argument(
        "--backend",
        choices=["process", "ray"],
        default="process",
        help="where the episodes run: a local process pool, or Ray tasks (the same episodes.csv; "
        "needs pip install -e '.[ray]')",
    )
    b.add_argument(
        "--address",
        default=None,
        metavar="ADDR",
        help="with --backend ray: the Ray cluster to run on (auto, HOST:6379 or ray://HOST:10001; "
        "default: an embedded local Ray)",
    )
    b.add_argument(
        "--quick",
        action="store_true",
        help="2 scenarios and 1 seed unless given, episodes of at most 30 s (a smoke run)",
    )
    b.add_argument("--no-progress", action="store_true", help="no progress bar")
    g = b.add_mutually_exclusive_group()
    g.add_argument(
        "--resume",
        action="store_true",
        help="finish the interrupted run in --out (settings from its run.json)",
    )
    g.add_argument(
        "--force",
        action="store_true",
        help="delete the benchmark's own files in --out first (other files stay)",
    )
    b.set_defaults(fn=cmd_benchmark)

    t = command(
        "train",
        "train PPO, SAC (Stable-Baselines3; SAC also on SBX's JAX learner: library: sbx in the config) or "
        "RecurrentPPO (sb3-contrib, ppo_lstm) on the batched env; "
        "Ctrl-C saves a resumable run",
    )
    t.add_argument(
        "--algo", choices=TRAIN_ALGOS, default=None, help="algorithm (default ppo; a resumed run: its own)"
    )
    t.add_argument(
        "--scenario",
        default=None,
        type=_scenario,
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
        help="stop once the run has trained this many seconds (default: wall_budget_s of the YAML, else "
        "none); the run stays resumable with a larger budget",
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
    t.set_defaults(fn=cmd_train)

    e = command(
        "train-sign",
        "train the sign estimator that lifts a known-direction policy to any direction, or stands in "
        "for omega in a privileged teacher's input (DAgger; agents/training/sign_estimator.py)",
    )
    e.add_argument(
        "--base",
        default="ppo_known",
        help="known-direction agent to lift (shipped name or run folder path), or a privileged teacher "
        "run (its best/) to run on the estimate (RMA)",
    )
    e.add_argument("--out", default="runs/sign_adaptive", help="output folder")
    e.add_argument("--iterations", type=int, default=4, help="DAgger rounds")
    e.add_argument("--n-envs", type=int, default=64, help="episodes per round")
    e.add_argument("--window", type=int, default=32, help="transitions the estimator looks at")
    e.add_argument(
        "--seed",
        type=int,
        default=10_000,
        help="torch seed; round k's rollouts reset with SEED + 1000 k + i (keep clear of the benchmark's 0-9)",
    )
    e.add_argument("--force", action="store_true", help="delete the results already in --out first")
    e.set_defaults(fn=cmd_train_sign)

    d = command(
        "distill",
        "distil a privileged teacher run (agents/configs/ppo_teacher.yml) into a history-based "
        "student by DAgger (agents/distill.py)",
    )
    d.add_argument("--teacher", required=True, help="run folder of agents/configs/ppo_teacher.yml")
    d.add_argument("--out", required=True, help="student run folder")
    d.add_argument("--seed", type=int, default=0, help="seed of the rollouts, the init and the eval episodes")
    d.add_argument("--config", default=None, help="settings YAML (default agents/configs/student.yml)")
    d.add_argument(
        "--budget-seconds",
        type=float,
        default=None,
        help="seconds of distillation (default: budget_s of the YAML)",
    )
    d.add_argument("--force", action="store_true", help="delete the results already in --out first")
    d.set_defaults(fn=cmd_distill)

    c = command(
        "convert-run",
        "convert a legacy pickle-based run folder (model.zip, vecnormalize.pkl) to the safe format",
    )
    c.add_argument("run", metavar="LEGACY_DIR", help="the legacy run folder")
    c.add_argument("--out", required=True, metavar="NEW_DIR", help="new folder for the converted run")
    c.add_argument(
        "--trust-pickle",
        action="store_true",
        help="required: reading the legacy files unpickles them, which can run code from that folder",
    )
    c.set_defaults(fn=cmd_convert_run)

    w = command(
        "sweep",
        "train over seeds and hyperparameters with Ray Tune, evaluate each run with the "
        "benchmark's metrics (resumable; needs pip install -e '.[ray]')",
    )
    w.add_argument("--algo", choices=TRAIN_ALGOS, default="ppo", help="algorithm")
    w.add_argument("--seeds", default="0", metavar="LIST", help="training seeds: 0-9, 0,3,7 or 2 (one seed)")
    w.add_argument(
        "--set",
        nargs="*",
        metavar="KEY=V1,V2",
        default=None,
        help="hyperparameter grid, e.g. lr=1e-4,3e-4 n_steps=256 (lr: learning_rate; any key of the "
        "algorithm's YAML or SB3 constructor, and n_envs)",
    )
    w.add_argument(
        "--timesteps", type=float, default=None, help="each run's total steps (default: the YAML's)"
    )
    w.add_argument(
        "--eval-seeds",
        type=int,
        default=3,
        help="evaluation episodes per run, reset seeds 20000.. (disjoint from the training and benchmark seeds)",
    )
    w.add_argument(
        "--eval-scenario", default="paper", metavar="NAME", help="suite scenario of the evaluation"
    )
    w.add_argument("--eval-seconds", type=float, default=200.0, help="evaluation episode length [s]")
    w.add_argument(
        "--metric",
        default="return",
        help="benchmark metric that picks the best config (return: highest; any other, e.g. rms_f: lowest)",
    )
    w.add_argument("--workers", type=int, default=None, help="trials at once (default: min(2, CPU count))")
    w.add_argument(
        "--address", default=None, metavar="ADDR", help="a Ray cluster (default: an embedded local Ray)"
    )
    w.add_argument(
        "--out",
        default="sweeps/ppo",
        help="sweep folder: trials/<trial>/ run folders, results.csv, summary.md, best_config.json",
    )
    g = w.add_mutually_exclusive_group()
    g.add_argument(
        "--resume",
        action="store_true",
        help="finish the interrupted sweep in --out (finished trials "
        "are kept, interrupted runs continue from their last state)",
    )
    g.add_argument("--force", action="store_true", help="delete the sweep's own files in --out first")
    w.set_defaults(fn=cmd_sweep)

    d = command(
        "dataset",
        "record roll-outs of a controller as a Minari offline-RL dataset (needs pip install -e '.[dataset]')",
    )
    d.add_argument("--controller", default="ftc", help=CONTROLLER_HELP)
    d.add_argument(
        "--scenario",
        default="paper",
        metavar="NAME",
        help="suite scenario: " + ", ".join(_suite_names()).replace("%", "%%"),
    )
    d.add_argument("--episodes", type=int, default=10, help="episodes to record")
    d.add_argument("--seconds", type=float, default=200.0, help="episode length [s]")
    d.add_argument("--seed", type=int, default=0, help="episode i is reset with seed SEED + i")
    d.add_argument(
        "--noise", type=float, default=0.0, help="std of Gaussian action noise (action units, [-1, 1] box)"
    )
    d.add_argument(
        "--ref-episodes",
        type=int,
        default=3,
        help="episodes per controller for ref_min_score (ZeroControl) and ref_max_score (best shipped)",
    )
    d.add_argument("--id", default=None, help="Minari dataset id (default riser/<scenario>/<controller>-v0)")
    d.add_argument(
        "--out", default=None, help="datasets folder (sets MINARI_DATASETS_PATH; default ~/.minari/datasets)"
    )
    d.add_argument("--force", action="store_true", help="replace a dataset with the same id")
    d.add_argument("--no-progress", action="store_true", help="no progress bar")
    d.set_defaults(fn=cmd_dataset)

    from baselines.tune import add_options as tune_options

    u = command("tune", "rerun the AdaptiveFTC gain search")
    tune_options(u)
    u.set_defaults(fn=cmd_tune)
    return p


def main(argv=None):
    args = build_parser().parse_args(argv)
    try:
        args.fn(args)
    # bad input, an unusable path or an optional extra not installed: one line, no traceback
    except (ValueError, OSError, MissingExtra) as e:
        msg = str(e).splitlines()[0] if str(e) else type(e).__name__
        print(f"riser-gym: error: {msg}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
