"""Deterministic against sampled actions of saved PPO runs, on each run's evaluation episodes.

For each run: the mean return of its deterministic policy (the action of its periodic
evaluations) and of its sampled policy (the Gaussian of training; torch seeded 0 .. samples-1,
one mean return per seed), with ZeroControl and AdaptiveFTC on the same episodes (the fixed
evaluation episodes of ``riser-gym train``, ``agents.studies.multiseed.evaluation_episodes``). One torch
thread.

    python benchmarks/sampled_evaluation.py RUN [RUN ...] [--samples 3]
"""

from __future__ import annotations

import argparse
import json

import numpy as np


class Sampled:
    """A saved agent acting with sampled actions, its torch generator seeded at each reset."""

    def __init__(self, agent, seed: int):
        self.agent, self.seed = agent, int(seed)

    def reset(self):
        import torch

        torch.manual_seed(self.seed)
        self.agent.reset()

    def predict(self, obs, episode_start=None):
        return self.agent.predict(obs, episode_start=episode_start, deterministic=False)


def main(argv=None) -> None:
    import agents
    from agents.policy import serialization as ser
    from agents.policy.agent import limit_torch_threads
    from agents.studies.multiseed import episodes_return, evaluation_episodes

    ap = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter, allow_abbrev=False
    )
    ap.add_argument("runs", nargs="+", help="run folders of riser-gym train (PPO, fixed evaluation episodes)")
    ap.add_argument("--samples", type=int, default=3, help="torch seeds of the sampled policy (default 3)")
    args = ap.parse_args(argv)
    if args.samples < 1:
        ap.error(f"--samples {args.samples}; allowed: an integer >= 1")
    checked = {}
    for run in args.runs:  # every run checked before any episode
        try:
            if ser.read_config(run).get("privileged"):
                ap.error(
                    f"run {run!r} is a privileged teacher; allowed: runs that act on the plain observation"
                )
            checked[run] = evaluation_episodes(run)
        except (FileNotFoundError, ValueError) as e:
            ap.error(f"run {run!r}: {e}")
    limit_torch_threads(1)
    print(
        "| run | episodes | ZeroControl | AdaptiveFTC | deterministic | sampled, mean [min, max] over seeds |"
    )
    print("|---|---|---|---|---|---|")
    references = {}  # (env kwargs, seed, episodes) -> ZeroControl's and AdaptiveFTC's returns
    for run, episodes in checked.items():
        agent = agents.load(run)
        key = (json.dumps(episodes[0], sort_keys=True), *episodes[1:])
        if key not in references:  # runs of one training seed share their episodes
            references[key] = [episodes_return(c, *episodes) for c in ("zero", "ftc")]
        zero, ftc = references[key]
        det = episodes_return(agent, *episodes)
        sampled = np.array([episodes_return(Sampled(agent, s), *episodes) for s in range(args.samples)])
        print(
            f"| {run} | {episodes[2]} (seed {episodes[1]}) | {zero:.0f} | {ftc:.0f} | {det:.0f} | "
            f"{sampled.mean():.0f} [{sampled.min():.0f}, {sampled.max():.0f}] |",
            flush=True,
        )


if __name__ == "__main__":
    main()
