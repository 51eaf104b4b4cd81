"""Learner throughput in one run: today's recipes against the massively parallel ones, and SB3
(torch) against SBX (JAX), on the batched ``RiserVessel-v0``.

Default: the recipes of ``agents/configs`` side by side, each built as ``riser-gym train`` builds it
(its ``stack``, ``library``, ``n_envs``): ``ppo.yml`` (16 envs, SB3's wrappers) against
``ppo_fast.yml`` (1024 envs, ``stack: array``), ``ppo_teacher_fast.yml``, and ``sac.yml`` (4
envs) against ``sac_fast.yml`` (SBX, 256 envs). ``--libraries``: the SB3 / SBX pairs below.
``--cores 2``: no pinning, two threads per library (the default: one pinned core, one thread).

With ``--libraries``, each learner trains on the training stack of ``riser-gym train`` (batched env, VecMonitor, energy
shaping, 8-frame stack, VecNormalize) with the hyperparameters of ``agents/configs/{ppo,sac}.yml``
for ``--warmup`` seconds (JIT compilation, SAC's ``learning_starts``), then for ``--seconds``
more; it prints the env steps per second of the second part and the SBX / SB3 ratios. SBX's SAC
has no gSDE, so SAC is also measured without it on SB3 (the like-for-like pair). SBX's PPO reads
``target_kl`` as a KL-adaptive learning rate, SB3's as an early stop of the epochs, so PPO is also
measured without ``target_kl`` in both (the same update). TQC and CrossQ are SBX only. The
process is pinned to one CPU core, with one thread for torch, BLAS and OpenMP and XLA's Eigen
kernels (set before the imports; XLA's runtime keeps a few threads of its own).

    python benchmarks/learner_speed.py [--seconds 20] [--warmup 15]
"""

from __future__ import annotations

import argparse
import os
import sys

CORES = 2 if "--cores" in sys.argv and sys.argv[sys.argv.index("--cores") + 1 :][:1] == ["2"] else 1
for _k in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[_k] = str(CORES)
from agents.training.sbx import EIGEN_ONE_THREAD  # noqa: E402  (numpy only: before jax and torch)

if CORES == 1:
    os.environ["XLA_FLAGS"] = EIGEN_ONE_THREAD
    os.sched_setaffinity(0, {min(os.sched_getaffinity(0))})  # one core, whatever threads a library starts

import time  # noqa: E402
from pathlib import Path  # noqa: E402

CONFIGS = Path(__file__).resolve().parent.parent / "agents" / "configs"
#: (label, config) of the default run: today's recipe, then the massively parallel one
RECIPES = (
    ("PPO today", "ppo.yml"),
    ("PPO fast", "ppo_fast.yml"),
    ("PPO teacher fast", "ppo_teacher_fast.yml"),
    ("SAC today (SB3, gSDE)", "sac.yml"),
    ("SAC today (SBX)", "sac_sbx.yml"),
    ("SAC fast (SBX)", "sac_fast.yml"),
)

# hyperparameters of the YAMLs left out to make the pair the same update ("SAC": SBX has no gSDE;
# "PPO": SBX's target_kl adapts the learning rate, SB3's stops the epochs)
SAME_UPDATE = {"ppo": ("target_kl",), "sac": ("use_sde", "sde_sample_freq")}


def build(lib: str, algo: str, drop: tuple[str, ...] = ()):
    """(model, n_envs): the learner ``algo`` of ``lib`` ("sb3" or "sbx") on the training stack,
    without the hyperparameters ``drop``."""
    from agents.policy.config import split_hyperparams
    from agents.policy.stack import make_vec_env
    from agents.training.config import load_env_kwargs, load_hyperparams, load_training_options

    base = "ppo" if algo == "ppo" else "sac"
    hp, n_envs, _, norm, frame_stack = split_hyperparams(load_hyperparams(base))
    if base == "sac":
        hp["learning_starts"] = 1000
    for k in drop:
        hp.pop(k, None)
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


def build_recipe(config: str):
    """(model, n_envs): the learner of ``agents/configs/<config>`` as ``riser-gym train`` builds it."""
    from agents.policy.config import algo_class, library_of, privileged_input, split_hyperparams
    from agents.policy.stack import make_vec_env
    from agents.training import sbx as sbx_sac
    from agents.training.config import algo_of, load_env_kwargs, load_hyperparams, load_training_options

    hp_raw = load_hyperparams("ppo", CONFIGS / config)
    algo = algo_of(None if "sac" not in config else "sac", hp_raw)
    hp, n_envs, _, norm, frame_stack = split_hyperparams(hp_raw)
    if algo == "sac":
        hp["learning_starts"] = min(int(hp.get("learning_starts", 100)), 1000 * max(1, n_envs // 4))
    venv = make_vec_env(
        n_envs, load_env_kwargs(), frame_stack, norm, seed=0,
        energy_shaping=float(load_training_options().get("energy_shaping", 0.0)),
        privileged=privileged_input(hp_raw), stack=hp_raw.get("stack", "sb3"),
    )  # fmt: skip
    if library_of(hp_raw) == "sbx":
        return sbx_sac.make_model(venv, 0, 0, None, **hp), n_envs
    return algo_class(algo)("MlpPolicy", venv, seed=0, device="cpu", **hp), n_envs


def measure(
    lib: str, algo: str, warmup: float, seconds: float, drop: tuple[str, ...] = (), config=None
) -> dict:
    from stable_baselines3.common.callbacks import BaseCallback

    model, n_envs = build_recipe(config) if config else build(lib, algo, drop)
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
    ap.add_argument(
        "--cores", type=int, choices=(1, 2), default=1, help="1: one pinned core and thread; 2: two"
    )
    ap.add_argument("--libraries", action="store_true", help="the SB3 / SBX pairs instead of the recipes")
    a = ap.parse_args(argv)
    if a.seconds <= 0 or a.warmup < 0:
        ap.error(f"--seconds {a.seconds} / --warmup {a.warmup}: allowed: seconds > 0, warmup >= 0")
    import torch

    torch.set_num_threads(CORES)
    import jax
    import sbx
    import stable_baselines3

    print(
        f"torch {torch.__version__} (threads {torch.get_num_threads()}), SB3 {stable_baselines3.__version__}, "
        f"jax {jax.__version__} ({jax.default_backend()}), SBX {sbx.__version__}; "
        f"{a.warmup:g} s warm-up, then {a.seconds:g} s measured per learner; {CORES} core(s)",
        flush=True,
    )
    if not a.libraries:
        res = {}
        print(
            "| recipe | config | n_envs | env steps/s | steps measured |\n|---|---|---|---|---|", flush=True
        )
        for name, config in RECIPES:
            r = measure("", "", a.warmup, a.seconds, config=config)
            res[name] = r["rate"]
            print(f"| {name} | {config} | {r['n_envs']} | {r['rate']:.0f} | {r['steps']} |", flush=True)
        print(f"\nPPO fast / PPO today = {res['PPO fast'] / res['PPO today']:.1f}x")
        print(
            f"SAC fast (SBX) / SAC today (SB3) = {res['SAC fast (SBX)'] / res['SAC today (SB3, gSDE)']:.1f}x"
        )
        return
    from agents.training.config import load_hyperparams

    kl = f"PPO (target_kl {load_hyperparams('ppo')['target_kl']})"
    ppo, sac = SAME_UPDATE["ppo"], SAME_UPDATE["sac"]  # SBX's SAC always without gSDE: it has none
    rows = [
        (kl, "sb3", "ppo", ()),
        (kl, "sbx", "ppo", ()),
        ("PPO", "sb3", "ppo", ppo),
        ("PPO", "sbx", "ppo", ppo),
        ("SAC (gSDE)", "sb3", "sac", ()),
        ("SAC", "sb3", "sac", sac),
        ("SAC", "sbx", "sac", sac),
        ("TQC", "sbx", "tqc", sac),
        ("CrossQ", "sbx", "crossq", sac),
    ]
    res = {}
    print("| learner | library | n_envs | env steps/s | steps measured |\n|---|---|---|---|---|", flush=True)
    for name, lib, algo, drop in rows:
        r = measure(lib, algo, a.warmup, a.seconds, drop)
        res[(name, lib)] = r["rate"]
        print(f"| {name} | {lib} | {r['n_envs']} | {r['rate']:.0f} | {r['steps']} |", flush=True)
    print()
    for name in (kl, "PPO", "SAC"):
        print(f"{name}: SBX / SB3 = {res[(name, 'sbx')] / res[(name, 'sb3')]:.2f}x")
    print(f"TQC (SBX) / SAC (SB3) = {res[('TQC', 'sbx')] / res[('SAC', 'sb3')]:.2f}x")
    print(f"CrossQ (SBX) / SAC (SB3) = {res[('CrossQ', 'sbx')] / res[('SAC', 'sb3')]:.2f}x")


if __name__ == "__main__":
    main()
