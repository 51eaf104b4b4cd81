"""Train PPO or SAC (Stable-Baselines3) on the batched ``RiserVessel-v0``.

Hyperparameters come from an rl-zoo3-format YAML (``agents/configs/{ppo,sac}.yml``; its
``policy_kwargs`` string is parsed, not evaluated); the env keyword arguments from
``agents/configs/env.yml`` (or ``--set``). The run folder gets the final agent in the safe format
of :mod:`agents.policy.serialization` (``policy.safetensors``, ``normalization.json``, ``config.json``:
everything needed to rebuild the run, with the wall time and the machine) with its resume state
(``training_state.pt``, for SAC ``replay_buffer.npz``), ``best/`` (the agent at the best periodic
evaluation, on eval seeds disjoint from the benchmark's), ``checkpoints/step_<N>/`` (resumable
states), ``evaluations.npz``, ``monitor.csv`` and ``curve.png``. Ctrl-C saves a complete run.

    riser-gym train --algo ppo --scenario paper --timesteps 2e6 --out runs/ppo
    riser-gym train --algo sac --resume runs/sac   # continue a run (interrupted, killed or finished)
    riser-gym train --config agents/configs/ppo_lstm.yml --out runs/ppo_lstm   # sb3-contrib RecurrentPPO

Algorithms (:data:`ALGOS`): ``ppo`` and ``sac`` (SB3), ``ppo_lstm`` (sb3-contrib RecurrentPPO,
selected by ``policy: 'MlpLstmPolicy'`` in the YAML). Besides the rl-zoo3 keys, a YAML may set
``wall_budget_s`` (stop after that many seconds of training, periodic evaluations not counted;
the run is saved and resumable with a larger budget), ``init_log_std`` (with ``--init-from``:
the loaded agent's log std set to this value, an exploration reset) and ``privileged: true``
(the observation gets omega and the fault state, :class:`agents.policy.vec_env.PrivilegedObs`, in the layout recorded
as ``config.json["privileged_features"]``: a teacher for :mod:`agents.training.distill` or
``riser-gym train-sign``, not an agent for the plain env) and ``omega_curriculum: [p_start,
p_end, fraction]`` (the training episodes draw each sign -1 with a probability going linearly
from p_start to p_end over the first fraction of the run's steps, the evaluations with the
env's own; env keyword ``omega_negative_prob``). ``learning_rate`` and ``clip_range`` may
be rl-zoo3's ``lin_<start>``: linear from start to 0 over the run's total steps (``--timesteps``).
``policy: 'SignEquivariantPolicy'`` (PPO, ``include_action``, not privileged) trains
:class:`agents.policy.equivariant.SignEquivariantPolicy`, equivariant to the sign of each control
direction by construction; ``policy: 'AsymmetricActorCriticPolicy'`` (PPO, not privileged) trains
:class:`agents.policy.asymmetric.AsymmetricActorCriticPolicy`, whose critic alone sees the privileged
observation (an agent for the plain env). ``library: 'sbx'`` (SAC, no gSDE; optional extra
``sbx``) trains with SBX's JAX SAC and saves the SB3 torch policy (:mod:`agents.training.sbx`).
``stack: 'array'`` runs the training envs on :class:`agents.policy.array_stack.ArrayStack` (the
same observations and rewards as SB3's wrappers, on whole arrays): the massively parallel recipes
(``agents/configs/*_fast.yml``: about a thousand envs, short rollouts, large minibatches, few
epochs) use it.
"""

from __future__ import annotations

import json
import os
import platform
import shlex
import signal
import sys
import threading
import time
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from agents.policy import serialization as ser
from agents.policy.config import (
    ALGOS,
    ASYMMETRIC,
    EQUIVARIANT,
    algo_class,
    library_of,
    privileged_input,
    split_hyperparams,
)
from agents.policy.stack import make_vec_env
from agents.policy.vec_env import PRIVILEGED_LAYOUT, privileged_layout
from agents.training import sbx as sbx_sac
from agents.training.config import (
    CONFIG_DIR,
    DEFAULTS,
    EVAL_RESEED,
    RUN_OUTPUTS,
    algo_of,
    check_hyperparams,
    check_init_from,
    check_init_log_std,
    check_omega_curriculum,
    check_own_policy,
    check_stack,
    checked_budget,
    checked_shaping,
    curriculum_prob,
    load_env_kwargs,
    load_hyperparams,
    load_training_options,
    set_omega_negative_prob,
)
from agents.training.curve import plot_curve
from agents.training.run_state import latest_state, load_run_state, prune_replay_buffers, save_run_state
from riser_gym.files import atomic_write, prepare_out_dir
from riser_gym.registration import ENV_ID


class TrainingInterrupted(KeyboardInterrupt):
    """Training was interrupted (Ctrl-C); the run was saved and can be resumed."""

    def __init__(self, run: Path, timesteps: int, total: int):
        super().__init__(f"interrupted at step {timesteps} of {total}; saved {run}")
        self.run, self.timesteps, self.total = run, timesteps, total

    def resume_command(self) -> str:
        """The command that continues the run (past its total when it has all its steps: a
        Ctrl-C in the last update)."""
        more = f" --timesteps {2 * self.total}" if self.timesteps >= self.total else ""
        return f"riser-gym train --resume {shlex.quote(str(self.run))}{more}"


def load_init_weights(model, folder, log_std: float | None = None) -> None:
    """Set ``model``'s policy parameters from the saved agent ``folder`` (its observation and action
    spaces must be the model's); ``log_std`` (the config's ``init_log_std``), if given, then sets
    every entry of the policy's state-independent log std."""
    import torch

    folder = Path(folder)
    src = ser.read_config(folder)["policy"]
    mine = ser.policy_spec(model)
    for key in ("observation_space", "action_space", "policy_class"):
        if mine[key] != src[key]:
            raise ValueError(
                f"init_from={str(folder)!r}: its {key} {src[key]!r} differs from this run's {mine[key]!r}"
            )
    ser.load_tensors(folder / ser.POLICY_FILE, model.policy, f"init_from={str(folder)!r}")
    if log_std is not None:
        if not isinstance(getattr(model.policy, "log_std", None), torch.nn.Parameter):
            raise ValueError(
                f"init_log_std={log_std!r}: the policy of {str(folder)!r} has no state-independent "
                "log std; allowed: a Gaussian policy without gSDE"
            )
        with torch.no_grad():
            model.policy.log_std.fill_(float(log_std))


def machine_info() -> dict:
    """The machine a run was trained on, as measured (not claimed)."""
    import stable_baselines3
    import torch

    return {
        "cpu_count": os.cpu_count(),
        "platform": platform.platform(),
        "python": platform.python_version(),
        "torch": torch.__version__,
        "stable_baselines3": stable_baselines3.__version__,
        "torch_threads": torch.get_num_threads(),
    }


# the options of ``riser-gym train`` that set train()'s arguments of these names
CLI_OPTIONS = {"algo": "--algo", "n_envs": "--n-envs", "env_kwargs": "--scenario and --set", "seed": "--seed"}


def _same(name: str, given, saved, run: Path) -> None:
    if given is not None and given != saved:
        cli = f" (riser-gym train: {CLI_OPTIONS[name]})" if name in CLI_OPTIONS else ""
        raise ValueError(
            f"{name}={given!r} differs from the run's {saved!r} ({run}/config.json); a resumed "
            f"run keeps its settings: leave {name} out{cli}"
        )


def _evaluation_history(out: Path, upto: int) -> dict | None:
    """The run's evaluations.npz as lists, without evaluations after step ``upto`` (those of a
    state that was lost, e.g. after SIGKILL), and the best mean return of all of them."""
    ev = out / "evaluations.npz"
    if not ev.exists():
        return None
    with np.load(ev, allow_pickle=False) as d:
        ts, res, lens = d["timesteps"], d["results"], d["ep_lengths"]
        times = d["train_time_s"] if "train_time_s" in d else None
    keep = ts <= upto
    times = times[keep].tolist() if times is not None and len(times) == len(ts) else []
    return {
        "timesteps": ts[keep].tolist(),
        "results": res[keep].tolist(),
        "ep_lengths": lens[keep].tolist(),
        "train_time_s": times,
        "best": float(res.mean(axis=1).max()) if len(ts) else -np.inf,
    }


@dataclass
class Run:
    """One training run: what was decided before the model (:func:`_resumed` or :func:`_fresh`),
    then the envs and the model (:meth:`build`), the clocks and what every save writes."""

    out: Path
    algo: str
    hp_raw: dict
    env_kwargs: dict
    n_envs: int | None
    seed: int
    energy_shaping: float
    budget_s: float | None
    settings: dict
    curriculum: tuple | None
    init: dict | None = None  # config.json["init_from"]
    init_from: Path | None = None  # a new run's starting agent
    prev: dict = field(default_factory=dict)  # the resumed state's config.json
    state_dir: Path | None = None
    done: int = 0  # steps of the resumed state
    total: int | None = None  # None: the config's n_timesteps
    clock: dict = field(default_factory=lambda: {"eval": 0.0, "stopped_by": "timesteps"})

    @property
    def resume(self) -> bool:
        return self.state_dir is not None

    def build(self, device: str, verbose: int, tensorboard: str | None) -> None:
        """The training and evaluation envs, then the model (with the resumed or initial weights)."""
        import torch

        hp_raw = self.hp_raw
        self.privileged = bool(hp_raw.get("privileged", False))
        self.wrapped = privileged_input(hp_raw)
        self.layout = (
            (privileged_layout(self.prev) if self.resume else PRIVILEGED_LAYOUT) if self.wrapped else None
        )
        hp, cfg_envs, cfg_steps, self.norm, self.frame_stack = split_hyperparams(hp_raw)
        self.n_envs = self.n_envs or cfg_envs
        if self.total is None:
            self.total = cfg_steps
        torch.set_num_threads(1)
        torch.manual_seed(self.seed)
        run_seed = self.seed + self.done  # a resumed run does not replay the episodes of its start
        self._make_envs(run_seed, float(hp.get("gamma", 0.99)))
        self.model = self._make_model(hp, run_seed, device, verbose, tensorboard)
        self.vn = ser.find_vecnormalize(self.venv)

    def _make_envs(self, run_seed: int, gamma: float) -> None:
        norm_state = None
        if self.state_dir is not None and (self.state_dir / ser.NORM_FILE).exists():
            norm_state = ser.read_json(self.state_dir / ser.NORM_FILE)
        elif self.init_from is not None and self.norm is not None:
            norm_state = ser.read_json(Path(self.init_from) / ser.NORM_FILE)
        common = dict(
            energy_shaping=self.energy_shaping, privileged=self.wrapped, privileged_layout=self.layout,
            stack=self.hp_raw.get("stack", "sb3"),
        )  # fmt: skip
        self.venv = make_vec_env(
            self.n_envs, self.env_kwargs, self.frame_stack, self.norm, run_seed,
            monitor_file=self.out / "monitor.csv", norm_state=norm_state, gamma=gamma, **common,
        )  # fmt: skip
        self.eval_env = make_vec_env(
            1, self.env_kwargs, self.frame_stack, self.norm, self.seed + 10_000, training=False, **common
        )
        if self.curriculum is not None:  # the training episodes only; the evaluations keep the env's
            set_omega_negative_prob(self.venv, curriculum_prob(self.curriculum, self.done, self.total))

    def _make_model(self, hp: dict, run_seed: int, device: str, verbose: int, tensorboard: str | None):
        venv, policy = self.venv, self.hp_raw.get("policy", "MlpPolicy")
        width = venv.observation_space.shape[0] // self.frame_stack
        if policy == EQUIVARIANT:
            from agents.policy.equivariant import SignEquivariantPolicy as policy
            from agents.policy.equivariant import flip_index, pin_action_means

            flips = flip_index(width, self.frame_stack)
            hp["policy_kwargs"] = {**hp.get("policy_kwargs", {}), "flip_index": flips}
            if ser.find_vecnormalize(venv) is not None:  # the normalisation commutes with the flips
                pin_action_means(ser.find_vecnormalize(venv), flips)  # (evaluations sync from it)
        elif policy == ASYMMETRIC:
            from agents.policy.asymmetric import AsymmetricActorCriticPolicy as policy
            from agents.policy.asymmetric import actor_index

            index = actor_index(width, self.frame_stack)
            hp["policy_kwargs"] = {**hp.get("policy_kwargs", {}), "actor_index": index}
        if library_of(self.hp_raw) == "sbx":
            model = sbx_sac.make_model(venv, run_seed, verbose, tensorboard, **hp)
        else:
            model = algo_class(self.algo)(
                policy, venv, seed=run_seed, verbose=verbose, device=device, tensorboard_log=tensorboard, **hp
            )
        if self.state_dir is not None:
            load_run_state(model, self.state_dir, self.prev)
        elif self.init_from is not None:
            load_init_weights(model, self.init_from, self.hp_raw.get("init_log_std"))
        return model

    def start_clock(self) -> None:
        self.t_prev = float(self.prev.get("wall_time_s", 0.0))
        self.t_prev_train = float(self.prev.get("train_time_s", self.prev.get("wall_time_s", 0.0)))
        self.t0 = time.time()
        self.c_prev, self.c0 = float(self.prev.get("cpu_time_s", 0.0)), time.process_time()

    def train_time(self) -> float:
        """Training seconds of the run so far (resumes summed; periodic evaluations not counted)."""
        return self.t_prev_train + time.time() - self.t0 - self.clock["eval"]

    def meta(self, interrupted: bool = False, **extra) -> dict:
        """The run's ``config.json``."""
        return {
            "algo": self.algo,
            "env_id": ENV_ID,
            "env_kwargs": self.env_kwargs,
            "hyperparams": self.hp_raw,
            "n_envs": self.n_envs,
            "frame_stack": self.frame_stack,
            "normalize": self.norm,
            "seed": self.seed,
            "energy_shaping": self.energy_shaping,
            "target_timesteps": self.total,
            **self.settings,
            "timesteps": int(self.model.num_timesteps),
            "interrupted": interrupted,
            "wall_budget_s": self.budget_s,
            "privileged": self.privileged,
            **({"privileged_features": self.layout} if self.wrapped else {}),
            **({"init_from": self.init} if self.init else {}),
            "stopped_by": self.clock["stopped_by"],
            "wall_time_s": round(self.t_prev + time.time() - self.t0, 1),
            "train_time_s": round(self.train_time(), 1),
            "cpu_time_s": round(self.c_prev + time.process_time() - self.c0, 1),  # evaluations too
            "machine": machine_info(),
            **extra,
        }

    @property
    def off_policy(self) -> bool:
        return self.algo == "sac"  # a replay buffer to save

    def checkpoint(self) -> None:
        """A resumable state in ``checkpoints/step_<N>/``; older replay buffers pruned."""
        dest = self.out / "checkpoints" / f"step_{self.model.num_timesteps}"

        def fill(tmp: Path) -> None:
            save_run_state(tmp, self.model, self.vn, self.meta(), replay_buffer=self.off_policy)

        ser.write_folder(dest, fill)
        prune_replay_buffers(self.out, keep=dest)

    def callbacks(self) -> list:
        """The run's callbacks, from its settings."""
        from agents.training import callbacks as cb

        s, n = self.settings, self.n_envs
        history = _evaluation_history(self.out, self.done) if self.resume else None
        evaluation = cb.Evaluation(
            self, self.eval_env, history, n_eval_episodes=s["eval_episodes"],
            eval_freq=max(1, s["eval_freq"] // n), deterministic=True, verbose=0,
        )  # fmt: skip
        out = [evaluation] if s["eval_freq"] else []
        if self.budget_s is not None:
            out.append(cb.WallBudget(self))
        if self.curriculum is not None:
            out.append(cb.OmegaCurriculum(self))
        if s["checkpoint_freq"]:
            out.append(cb.Checkpoints(self, max(1, s["checkpoint_freq"] // n)))
        return out

    def note_whole_rollouts(self) -> None:
        """Say where an on-policy run ends when its budget is not a whole number of rollouts."""
        from stable_baselines3.common.on_policy_algorithm import OnPolicyAlgorithm

        model, total, done = self.model, self.total, self.done
        rollout = model.n_steps * self.n_envs if isinstance(model, OnPolicyAlgorithm) else 0
        if rollout and (total - done) % rollout:
            end = done + -(-(total - done) // rollout) * rollout
            print(
                f"timesteps={total}: {self.algo} trains in whole rollouts of n_envs x n_steps = {rollout} "
                f"steps, so this run ends at {end} steps (unless a wall budget stops it first)",
                file=sys.stderr,
            )

    def save(self, interrupted: bool) -> None:
        """The run state at the top level, the curve; the envs closed (a second Ctrl-C: saved anyway)."""
        main = threading.current_thread() is threading.main_thread()
        handler = signal.signal(signal.SIGINT, signal.SIG_IGN) if main else None
        try:
            save_run_state(
                self.out, self.model, self.vn, self.meta(interrupted), replay_buffer=self.off_policy
            )
            prune_replay_buffers(self.out, keep=self.out)
            plot_curve(self.out)
        finally:
            if main:
                signal.signal(signal.SIGINT, handler)
            self.venv.close()
            self.eval_env.close()


#: the most steps a run may be asked for (1e12: centuries at this env's ~1e5 steps/s)
MAX_TIMESTEPS = 10**12
#: the most evaluations or checkpoints one run may make (each writes or runs episodes)
MAX_EVENTS = 10_000


def check_counts(
    timesteps=None, n_envs=None, eval_freq=None, checkpoint_freq=None, eval_episodes=None
) -> None:
    """ValueError, before anything is written, for a count out of its bounds: ``timesteps`` in
    [1, :data:`MAX_TIMESTEPS`]; ``n_envs`` in [1, :func:`agents.policy.config.max_envs`] (from the
    machine's CPUs and memory); ``eval_freq`` and ``checkpoint_freq`` 0 (off) or at least
    timesteps / :data:`MAX_EVENTS`; ``eval_episodes`` in [1, 10000]."""
    from agents.policy.config import ENVS_RULE, max_envs
    from agents.policy.limits import check_count

    total = None
    if timesteps is not None:
        try:
            ok = float(timesteps) == int(float(timesteps))
        except (TypeError, ValueError, OverflowError):
            ok = False
        if not ok:
            raise ValueError(f"timesteps={timesteps!r}; allowed: a whole number in [1, {MAX_TIMESTEPS:.0e}]")
        total = check_count(
            "timesteps", int(float(timesteps)), 1, MAX_TIMESTEPS, "more would take centuries at ~1e5 steps/s"
        )
    if n_envs is not None:
        check_count("n_envs", n_envs, 1, max_envs(), ENVS_RULE)
    for name, v in (("eval_freq", eval_freq), ("checkpoint_freq", checkpoint_freq)):
        if v is None:
            continue
        lo = 1 if total is None else max(1, -(-total // MAX_EVENTS))
        v = check_count(name, v, 0, MAX_TIMESTEPS, "0 turns it off")
        if 0 < v < lo:
            raise ValueError(
                f"{name}={v} with timesteps={total}; allowed: 0 (off) or at least {lo} (at most "
                f"{MAX_EVENTS} per run)"
            )
    if eval_episodes is not None:
        check_count("eval_episodes", eval_episodes, 1, 10_000, "each evaluation runs them all")


def _resumed(out: Path, algo, timesteps, seed, config, env_kwargs, n_envs, eval_freq, eval_episodes,
             checkpoint_freq, energy_shaping, budget_s, init_from) -> Run:  # fmt: skip
    """The run to continue in ``out``, its given settings checked against the saved ones."""
    if not out.exists():
        raise ValueError(f"resume: {out} does not exist; allowed: the folder of a run to continue")
    if out.is_dir() and ser.is_legacy(out):
        raise ser.legacy_error(out)
    found = latest_state(out) if out.is_dir() else None
    if found is None:
        raise ValueError(
            f"resume: {out} holds no saved run state (policy.safetensors, training_state.pt, "
            "config.json at the top level or in checkpoints/); start it again with --force"
        )
    done, state_dir = found
    if state_dir != out:
        print(
            f"resuming from {state_dir} ({done} steps): {out} itself holds no complete run state",
            file=sys.stderr,
        )
    prev = ser.read_config(state_dir)
    for name, given in (("algo", algo), ("n_envs", n_envs), ("env_kwargs", env_kwargs), ("seed", seed),
                        ("energy_shaping", energy_shaping)):  # fmt: skip
        _same(name, given, prev[name], out)
    if config is not None:
        raise ValueError(
            f"config={config!r}: a resumed run keeps the hyperparameters of {out}/config.json; "
            "leave config out (riser-gym train: --config)"
        )
    hp_raw, ekw = prev["hyperparams"], dict(prev["env_kwargs"])
    budget_s = checked_budget(prev.get("wall_budget_s") if budget_s is None else budget_s)
    total = int(float(timesteps)) if timesteps is not None else int(prev.get("target_timesteps", done))
    if total <= done:
        raise ValueError(
            f"timesteps={total}: the run in {out} already has {done} steps; pass a larger "
            "--timesteps (the run's total) to train on"
        )
    settings = {k: prev.get(k, v) for k, v in DEFAULTS.items()}
    settings["eval_reseed"] = bool(prev.get("eval_reseed", False))
    for k, v in (("eval_freq", eval_freq), ("checkpoint_freq", checkpoint_freq)):
        settings[k] = v if v is not None else settings[k]
    _same("eval_episodes", eval_episodes, settings["eval_episodes"], out)
    if init_from is not None:
        raise ValueError(
            f"init_from={str(init_from)!r}: a resumed run continues its own parameters; leave "
            "init_from out (riser-gym train: --init-from)"
        )
    curriculum = check_omega_curriculum(hp_raw, ekw)
    prepare_out_dir(out, resume=True)
    return Run(
        out, prev["algo"], hp_raw, ekw, int(prev["n_envs"]), int(prev["seed"]), float(prev["energy_shaping"]),
        budget_s, settings, curriculum, init=prev.get("init_from"), prev=prev, state_dir=state_dir,
        done=done, total=total,
    )  # fmt: skip


def _fresh(out: Path, algo, timesteps, seed, config, env_kwargs, n_envs, eval_freq, eval_episodes,
           checkpoint_freq, energy_shaping, budget_s, init_from, force) -> Run:  # fmt: skip
    """A new run in ``out``: every setting checked before ``force`` deletes anything."""
    if algo is not None and algo not in ALGOS:
        raise ValueError(f"algo={algo!r} is unknown; allowed: {sorted(ALGOS)}")
    hp_raw = load_hyperparams(algo or "ppo", config)
    algo = algo_of(algo, hp_raw)
    sbx_sac.check(algo, hp_raw)  # SBX's keys and values; SB3's:
    if library_of(hp_raw) == "sb3":
        check_hyperparams(algo, hp_raw, config or CONFIG_DIR / f"{algo}.yml")
    elif init_from is not None:
        raise ValueError(
            f"init_from={str(init_from)!r} with library='sbx' in the config; allowed: leave init_from "
            "out, or train with library 'sb3' (an SBX run may be the agent started from)"
        )
    ekw = load_env_kwargs() if env_kwargs is None else dict(env_kwargs)
    check_own_policy(hp_raw, ekw)
    check_stack(hp_raw)
    curriculum = check_omega_curriculum(hp_raw, ekw)
    budget_s = checked_budget(hp_raw.get("wall_budget_s") if budget_s is None else budget_s)
    check_init_log_std(algo, hp_raw, init_from)
    init = check_init_from(init_from, algo, hp_raw, ekw) if init_from is not None else None
    if energy_shaping is None:
        energy_shaping = hp_raw.get("energy_shaping", load_training_options().get("energy_shaping", 0.0))
    energy_shaping = checked_shaping(energy_shaping)
    prepare_out_dir(out, force=force, outputs=RUN_OUTPUTS)
    given = {"eval_freq": eval_freq, "eval_episodes": eval_episodes, "checkpoint_freq": checkpoint_freq}
    settings = {k: DEFAULTS[k] if v is None else int(v) for k, v in given.items()}
    settings["eval_reseed"] = EVAL_RESEED
    return Run(
        out, algo, hp_raw, ekw, n_envs, 0 if seed is None else int(seed), energy_shaping, budget_s,
        settings, curriculum, init=init, init_from=None if init_from is None else Path(init_from),
        total=None if timesteps is None else int(float(timesteps)),
    )  # fmt: skip


def train(
    algo: str | None = None,
    out: str | Path = "runs/ppo",
    timesteps: float | None = None,
    seed: int | None = None,
    config: str | None = None,
    env_kwargs: dict | None = None,
    n_envs: int | None = None,
    eval_freq: int | None = None,
    eval_episodes: int | None = None,
    checkpoint_freq: int | None = None,
    tensorboard: str | None = None,
    resume: bool = False,
    force: bool = False,
    progress: bool = True,
    verbose: int = 0,
    device: str = "cpu",
    energy_shaping: float | None = None,
    budget_s: float | None = None,
    init_from: str | Path | None = None,
) -> Path:
    """Train and save a model; returns the run folder.

    ``timesteps`` is the run's total budget (default: the YAML's ``n_timesteps``). ``budget_s``
    (default: the YAML's ``wall_budget_s``, else none) stops training once the run's training time
    (wall time without the periodic evaluations, summed over resumes) reaches it; whichever of
    the two budgets is reached first ends the run (``config.json["stopped_by"]``). A folder that
    holds files is refused unless ``resume`` or ``force`` (deletes the run's outputs first).
    ``resume`` continues the latest state of the run in ``out`` (top level or checkpoints/,
    whichever has the most steps) up to ``timesteps`` (default: the run's budget), with the run's
    own settings (algo, hyperparameters, env, n_envs, seed, evaluation); the episode log and
    the evaluations are continued. ``init_from`` (a new run only) starts the policy and the
    normalisation statistics from a saved agent of the same algorithm, policy and observation
    (:func:`agents.training.config.check_init_from`; a fresh optimizer; the config's
    ``init_log_std``, if set, then resets the action noise); ``config.json["init_from"]`` records
    it, and that agent's steps and training time are added to this run's in the reports
    (:func:`agents.studies.multiseed.curve`). Ctrl-C saves the run and raises
    :class:`TrainingInterrupted`. Writes ``policy.safetensors``, ``normalization.json``,
    ``config.json`` and the resume state (:mod:`agents.training.run_state`), ``best/``,
    ``checkpoints/step_<N>/``, ``monitor.csv``, ``evaluations.npz`` and ``curve.png``.
    """
    from stable_baselines3.common.callbacks import CallbackList

    out = Path(out)
    check_counts(timesteps, n_envs, eval_freq, checkpoint_freq, eval_episodes)
    given = (out, algo, timesteps, seed, config, env_kwargs, n_envs, eval_freq, eval_episodes,
             checkpoint_freq, energy_shaping, budget_s, init_from)  # fmt: skip
    run = _resumed(*given) if resume else _fresh(*given, force)
    t_prev_train = float(run.prev.get("train_time_s", run.prev.get("wall_time_s", 0.0)))
    if run.budget_s is not None and t_prev_train >= run.budget_s:
        raise ValueError(
            f"budget_s={run.budget_s:g}: the run in {out} already trained {t_prev_train:.1f} s; pass a "
            "larger budget to train on"
        )
    run.build(device, verbose, tensorboard)
    run.start_clock()
    callbacks = run.callbacks()
    run.note_whole_rollouts()
    interrupted = False
    with sigterm_interrupts() as stop:
        try:
            run.model.learn(
                run.total - run.done,
                callback=CallbackList(callbacks),
                progress_bar=progress,
                reset_num_timesteps=not resume,
                tb_log_name=run.algo,
            )
        except KeyboardInterrupt:
            interrupted = True
        stop()  # a SIGTERM from here on waits until the run is saved
        run.save(interrupted)
    if interrupted:
        raise TrainingInterrupted(out, int(run.model.num_timesteps), run.total)
    return out


@contextmanager
def sigterm_interrupts():
    """While the block runs, SIGTERM (``kill``, a batch scheduler's stop) interrupts training like
    Ctrl-C: a ``KeyboardInterrupt``, so the run is saved and resumable with no step lost. The
    block calls the yielded ``stop()`` before it saves: a SIGTERM after that is held until the
    block ends, then delivered with the handler it had before. Only in the main thread."""
    import signal
    import threading

    if threading.current_thread() is not threading.main_thread():
        yield lambda: None
        return
    held = []

    def interrupt(signum, frame):
        raise KeyboardInterrupt

    def hold(signum, frame):
        held.append(signum)

    before = signal.signal(signal.SIGTERM, interrupt)
    try:
        yield lambda: signal.signal(signal.SIGTERM, hold)
    finally:
        signal.signal(signal.SIGTERM, before)
        if held:
            signal.raise_signal(signal.SIGTERM)


def export_model(run: str | Path, dest: str | Path, which: str = "best") -> Path:
    """Copy a run's agent (``which``: "best" evaluation or "final") into a new folder ``dest``.

    ``dest`` gets policy.safetensors, normalization.json, config.json (plus ``selected``),
    curve.png, evaluations.npz and monitor.csv: what the shipped models in agents/models hold.
    """
    run, dest = Path(run), Path(dest)
    if which not in ("best", "final"):
        raise ValueError(f"which={which!r} is unknown; allowed: 'best', 'final'")
    src = run / "best" if which == "best" else run
    meta = ser.read_config(src)
    for k in ("training_state", "interrupted"):
        meta.pop(k, None)
    if which == "best":
        meta["selected"] = (
            f"best of the periodic deterministic evaluations (eval env seed {meta['seed'] + 10_000}, "
            f"disjoint from the benchmark's seeds), at step {meta['best_step']} of "
            f"{ser.read_config(run)['timesteps']}"
        )
    else:
        meta["selected"] = "final model"

    def fill(tmp: Path) -> None:
        for f in (ser.POLICY_FILE, ser.NORM_FILE):
            if (src / f).exists():
                atomic_write(tmp / f, (src / f).read_bytes())
        atomic_write(tmp / ser.CONFIG_FILE, json.dumps(meta, indent=1) + "\n")
        for f in ("curve.png", "evaluations.npz", "monitor.csv"):
            if (run / f).exists():
                atomic_write(tmp / f, (run / f).read_bytes())

    if dest.exists():
        raise ValueError(f"dest={str(dest)!r} already exists; allowed: a new folder")
    return ser.write_folder(dest, fill)
