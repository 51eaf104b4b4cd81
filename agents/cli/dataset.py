"""``riser-gym dataset``."""

from __future__ import annotations

from agents.cli.common import CONTROLLER_HELP, command, suite_names


def run(a):
    import sys

    from agents.studies.dataset import DatasetInterrupted, make_dataset

    try:
        ds = _make(make_dataset, a)
    except DatasetInterrupted as e:
        print(f"riser-gym: {e}", file=sys.stderr)
        raise SystemExit(130) from None
    except KeyboardInterrupt:
        print("riser-gym: interrupted before any episode was recorded", file=sys.stderr)
        raise SystemExit(130) from None
    meta = ds.storage.metadata
    print(
        f"wrote Minari dataset {meta['dataset_id']} ({ds.total_episodes} episodes, {ds.total_steps} steps) in "
        f"{ds.spec.data_path}; ref_min_score {meta['ref_min_score']:.1f} (ZeroControl), ref_max_score "
        f"{meta['ref_max_score']:.1f}; load it with minari.load_dataset({meta['dataset_id']!r})"
    )


def _make(make_dataset, a):
    return make_dataset(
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
        resume=a.resume,
    )


def add(sub) -> None:
    d = command(
        sub,
        "dataset",
        "record roll-outs of a controller as a Minari offline-RL dataset (needs pip install -e '.[dataset]')",
    )
    d.add_argument("--controller", default="ftc", help=CONTROLLER_HELP)
    d.add_argument(
        "--scenario",
        default="paper",
        metavar="NAME",
        help="suite scenario: " + ", ".join(suite_names()).replace("%", "%%"),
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
    g = d.add_mutually_exclusive_group()
    g.add_argument("--force", action="store_true", help="replace a dataset with the same id")
    g.add_argument(
        "--resume",
        action="store_true",
        help="finish the interrupted run of these settings (its episodes are kept)",
    )
    d.add_argument("--no-progress", action="store_true", help="no progress bar")
    d.set_defaults(fn=run)
