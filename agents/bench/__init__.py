"""The benchmark harness: the controller registry, episode jobs and records, the benchmark run,
tables, statistics, event metrics, figures, the Ray backend and ``agents.evaluate``."""
