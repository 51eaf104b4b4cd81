"""``riser-gym simulate``."""

from __future__ import annotations

from pathlib import Path

from agents.cli.common import (
    CONTROLLER_HELP,
    command,
    modifier_help,
    parse_set,
    scenario,
    scenario_names,
    writable_parent,
)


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
    writable_parent(path, "--out")
    return path


def _simulate_policy(a, overrides):
    """(policy, env) for ``simulate``: the controller name checked before anything runs."""
    import gymnasium as gym

    from agents.policy.loading import SHIPPED, is_path
    from baselines.controllers import BASELINE_NAMES, PlantInfo, make_controller
    from riser_gym.policy import is_import_path, load_controller, refuse_file_path

    base = {"scenario": a.scenario, "episode_seconds": a.seconds}
    refuse_file_path(a.controller)
    if is_import_path(a.controller):  # your own controller: importing it runs its module (the opt-in)
        env = gym.make(
            "RiserVessel-v0", **{"include_action": True, **base, **overrides}
        )  # as the benchmark's
        return load_controller(a.controller, PlantInfo.from_env(env)), env
    if a.controller in BASELINE_NAMES:
        env = gym.make("RiserVessel-v0", **base, **overrides)
        return make_controller(a.controller, env), env
    if a.controller in SHIPPED or is_path(a.controller):
        from agents.policy.loading import limit_torch_threads, load_agent

        limit_torch_threads()  # as in the benchmark's workers
        policy = load_agent(a.controller)
        return policy, gym.make("RiserVessel-v0", **{**policy.env_kwargs, **base, **overrides})
    from agents.bench.registry import unknown_name_hint

    hint = unknown_name_hint(a.controller)
    raise ValueError(f"--controller {a.controller!r} is unknown{hint}; allowed: {CONTROLLER_HELP}")


def run(a):
    import numpy as np

    import riser_gym  # noqa: F401
    from riser_gym.metrics import episode_metrics, rms_start, rollout

    overrides = parse_set(a.set)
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
        writable_parent(Path(a.video), "--video")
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


def add(sub) -> None:
    scen = scenario_names()
    s = command(
        sub, "simulate", "run one episode with a controller, print a summary, write a figure (and a video)"
    )
    s.add_argument(
        "--scenario",
        default="paper",
        type=scenario,
        metavar="NAME",
        help=f"one of {', '.join(scen)}, optionally with plant modifiers ({modifier_help()})",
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
    s.set_defaults(fn=run)
