"""Learner throughput in one run: SB3 (torch) against SBX (JAX) on the batched ``RiserVessel-v0``.

Each learner trains on the training stack of ``riser-gym train`` (batched env, VecMonitor, energy
shaping, 8-frame stack, VecNormalize) with the hyperparameters of ``agents/configs/{ppo,sac}.yml``
for ``--warmup`` seconds (JIT compilation, SAC's ``learning_starts``), then for ``--seconds``
more; it prints the env steps per second of the second part and the SBX / SB3 ratios. SBX's SAC
has no gSDE, so SAC is also measured without it on SB3 (the like-for-like pair); TQC and CrossQ
are SBX only. The process is pinned to one CPU core, with one thread for torch, BLAS and OpenMP
and XLA's Eigen kernels (set before the imports; XLA's runtime keeps a few threads of its own).

    python benchmarks/learner_speed.py [--seconds 20] [--warmup 15]
"""

from __future__ import annotations

import argparse
import os

for _k in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[_k] = "1"
from agents.sbx_sac import EIGEN_ONE_THREAD  # noqa: E402  (numpy only: before jax and torch)

os.environ["XLA_FLAGS"] = EIGEN_ONE_THREAD
os.sched_setaffinity(0, {min(os.sched_getaffinity(0))})  # one core, whatever threads a library starts

import time  # noqa: E402


def build(lib: str, algo: str, sde: bool = True):
    """(model, n_envs): the learner ``algo`` of ``lib`` ("sb3" or "sbx") on the training stack."""
    from agents.train import (
        load_env_kwargs,
        load_hyperparams,
        load_training_options,
        make_vec_env,
        split_hyperparams,
    )

    base = "ppo" if algo == "ppo" else "sac"
    hp, n_envs, _, norm, frame_stack = split_hyperparams(load_hyperparams(base))
    if base == "sac":
        hp["learning_starts"] = 1000
        if not sde or lib == "sbx":
            hp.pop("use_sde", None)
            hp.pop("sde_sample_freq", None)
    if algo == "crossq":
        hp.pop("tau")  # CrossQ has no target network
    if lib == "sbx":
        import sbx

        cls = {"ppo": sbx.PPO, "sac": sbx.SAC, "tqc": sbx.TQC, "crossq": sbx.CrossQ}[algo]
    else:
        import stable_baselines3 as sb3

        cls = {"ppo": sb3.PPO, "sac": sb3.SAC}[algo]
    venv = make_vec_env(
        n_envs,
        load_env_kwargs(),
        frame_stack,
        norm,
        seed=0,
        energy_shaping=float(load_training_options().get("energy_shaping", 0.0)),
    )
    return cls("MlpPolicy", venv, seed=0, device="cpu", **hp), n_envs


def measure(lib: str, algo: str, warmup: float, seconds: float, sde: bool = True) -> dict:
    from stable_baselines3.common.callbacks import BaseCallback

    model, n_envs = build(lib, algo, sde)
    marks = {}

    class Clock(BaseCallback):
        def _on_step(self) -> bool:
            t = time.perf_counter() - t0
            if "warm" not in marks and t >= warmup:
                marks["warm"] = (t, self.model.num_timesteps)
            return "warm" not in marks or t < marks["warm"][0] + seconds

    t0 = time.perf_counter()
    model.learn(10**9, callback=Clock())
    t_end, steps_end = time.perf_counter() - t0, model.num_timesteps
    t_w, s_w = marks["warm"]
    model.get_env().close()
    return {"rate": (steps_end - s_w) / (t_end - t_w), "steps": steps_end - s_w, "n_envs": n_envs}


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter, allow_abbrev=False
    )
    ap.add_argument("--seconds", type=float, default=20.0, help="measured seconds per learner")
    ap.add_argument("--warmup", type=float, default=15.0, help="seconds before the measurement")
    a = ap.parse_args(argv)
    if a.seconds <= 0 or a.warmup < 0:
        ap.error(f"--seconds {a.seconds} / --warmup {a.warmup}: allowed: seconds > 0, warmup >= 0")
    import torch

    torch.set_num_threads(1)
    import jax
    import sbx
    import stable_baselines3

    print(
        f"torch {torch.__version__} (threads {torch.get_num_threads()}), SB3 {stable_baselines3.__version__}, "
        f"jax {jax.__version__} ({jax.default_backend()}), SBX {sbx.__version__}; "
        f"{a.warmup:g} s warm-up, then {a.seconds:g} s measured per learner",
        flush=True,
    )
    rows = [
        ("PPO", "sb3", "ppo", True),
        ("PPO", "sbx", "ppo", True),
        ("SAC (gSDE)", "sb3", "sac", True),
        ("SAC", "sb3", "sac", False),
        ("SAC", "sbx", "sac", False),
        ("TQC", "sbx", "tqc", False),
        ("CrossQ", "sbx", "crossq", False),
    ]
    res = {}
    print("| learner | library | n_envs | env steps/s | steps measured |\n|---|---|---|---|---|", flush=True)
    for name, lib, algo, sde in rows:
        r = measure(lib, algo, a.warmup, a.seconds, sde)
        res[(name, lib)] = r["rate"]
        print(f"| {name} | {lib} | {r['n_envs']} | {r['rate']:.0f} | {r['steps']} |", flush=True)
    print()
    for name in ("PPO", "SAC"):
        print(f"{name}: SBX / SB3 = {res[(name, 'sbx')] / res[(name, 'sb3')]:.2f}x")
    print(f"TQC (SBX) / SAC (SB3) = {res[('TQC', 'sbx')] / res[('SAC', 'sb3')]:.2f}x")
    print(f"CrossQ (SBX) / SAC (SB3) = {res[('CrossQ', 'sbx')] / res[('SAC', 'sb3')]:.2f}x")


if __name__ == "__main__":
    main()
