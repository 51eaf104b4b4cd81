"""The controllers of the benchmark: the default list and the display names."""

from __future__ import annotations

import functools

CONTROLLERS = (
    "zero",
    "pd",
    "ftc",
    "ppo",
    "sac",
    "ppo_sign",
    "sac_sign",
    "sac_sign_sbx",
    "ppo_known",
    "sac_known",
    "ppo_lstm",
    "ppo_student",
    "ppo_rma",
)
LABELS = {
    "zero": "ZeroControl",
    "pd": "BoundaryPD",
    "ftc": "AdaptiveFTC (tuned)",
    "ppo": "PPO",
    "sac": "SAC",
    "ppo_sign": "PPO + learned sign estimator",
    "sac_sign": "SAC + learned sign estimator",
    "sac_sign_sbx": "SAC (SBX) + learned sign estimator",
    "ppo_known": "PPO, omega=+1 known (ablation)",
    "sac_known": "SAC, omega=+1 known (ablation)",
    "ppo_lstm": "RecurrentPPO (LSTM)",
    "ppo_student": "PPO student of a privileged teacher",
    "ppo_rma": "Privileged PPO teacher on a learned sign estimate (RMA)",
}


@functools.cache
def _import_label(path: str) -> str:
    """The label of a controller given by import path: its ``name``, else the path."""
    from riser_gym.policy import label_of, load_controller

    return label_of(load_controller(path), path)


def label(controller: str, labels: dict | None = None) -> str:
    """Display name: ``labels``, else a checked import path's (its ``name`` or the path), else LABELS."""
    from riser_gym.policy import is_import_path

    if labels and labels.get(controller):
        return labels[controller]
    return _import_label(controller) if is_import_path(controller) else LABELS.get(controller, controller)
