"""Studies on top of the benchmark: hyperparameter sweeps, training-seed reports (multiseed, seed
spread) and offline-RL datasets."""
