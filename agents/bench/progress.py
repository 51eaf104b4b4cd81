"""The benchmark's progress bar: episodes weighted by their expected cost, so that its estimate of
the time left stays steady while cheap baselines and costly agents alternate.

An episode's cost is its length times its controller's cost per simulated second
(:data:`COST_PER_SECOND`, measured on the shipped run: the mean ``wall_s`` per controller in
docs/benchmark/episodes.csv, one torch thread). The zero controller and a torch agent differ by a
factor 4 to 8 there (a factor 30 on the one-episode path), and the jobs run controller by
controller, so a bar that counts episodes swings. The bar shows the episodes done; its rate and time
left are in cost (smoothing 0: the average over the run).
"""

from __future__ import annotations

#: wall seconds per simulated second on the shipped run (mean wall_s per controller, each episode's
#: wall_s over its length; batched episodes, fixed-order inference)
COST_PER_SECOND = {
    "zero": 0.062 / 200,
    "pd": 0.064 / 200,
    "ftc": 0.096 / 200,
    "ftc-table1": 0.096 / 200,
    "ftc-realistic": 0.094 / 200,
    "ppo": 0.235 / 200,
    "ppo_known": 0.21 / 200,
    "ppo_lstm": 0.457 / 200,
    "ppo_rma": 0.421 / 200,
    "ppo_rma_fast": 0.35 / 200,
    "ppo_sign": 0.488 / 200,
    "ppo_student": 0.463 / 200,
    "sac": 0.366 / 200,
    "sac_known": 0.351 / 200,
    "sac_sign": 0.427 / 200,
    "sac_sign_sbx": 0.447 / 200,
}
#: a run folder or your own controller: about a torch agent's cost
OTHER_COST_PER_SECOND = 0.4 / 200


def expected_cost(job) -> float:
    """Expected wall seconds of one episode (``job``: controller, episode_seconds)."""
    return COST_PER_SECOND.get(job.controller, OTHER_COST_PER_SECOND) * float(job.episode_seconds)


class EpisodeProgress:
    """tqdm bar over the jobs' expected cost; ``update(job)`` when one finishes."""

    def __init__(self, jobs, done_keys, key, disable: bool = False, desc: str = "benchmark"):
        from tqdm import tqdm

        self.n_total = len(jobs)
        done = [j for j in jobs if key(j) in done_keys]
        self.n_done = len(done)
        total = sum(expected_cost(j) for j in jobs)
        self.bar = tqdm(
            total=total,
            initial=sum(expected_cost(j) for j in done),
            desc=desc,
            disable=disable,
            smoothing=0,
            bar_format="{desc}: {percentage:3.0f}%|{bar}| {postfix} [{elapsed}<{remaining}]",
        )
        self._show()

    def _show(self) -> None:
        self.bar.set_postfix_str(f"{self.n_done}/{self.n_total} episodes", refresh=False)

    def update(self, job) -> None:
        self.n_done += 1
        self._show()
        self.bar.update(expected_cost(job))

    def close(self) -> None:
        self.bar.close()
