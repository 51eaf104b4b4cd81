"""The callbacks of a training run (:class:`agents.training.train.Run`): the best agent, resumable
checkpoints, the wall budget, the sign curriculum and the continued evaluations."""

from __future__ import annotations

import io
import time
import warnings

import numpy as np
from stable_baselines3.common.callbacks import BaseCallback, EvalCallback

from agents.policy import serialization as ser
from agents.training.config import curriculum_prob, set_omega_negative_prob
from riser_gym.files import atomic_write


class SaveBest(BaseCallback):
    """On a new best evaluation: the model and its normalisation to ``out/best`` (one folder
    swap), with the training time at that evaluation's start (as in evaluations.npz)."""

    def __init__(self, run):
        super().__init__()
        self.run = run

    def _on_step(self) -> bool:
        run, step = self.run, int(self.model.num_timesteps)
        meta = run.meta(best_step=step, train_time_s=run.clock["at_eval"])
        ser.write_folder(run.out / "best", lambda tmp: ser.save_agent(tmp, self.model, run.vn, meta))
        return True


class Checkpoints(BaseCallback):
    """A resumable run state every ``every`` calls (``checkpoints/step_<N>/``)."""

    def __init__(self, run, every: int):
        super().__init__()
        self.run, self.every = run, every

    def _on_step(self) -> bool:
        if self.n_calls % self.every == 0:
            self.run.checkpoint()
        return True


class WallBudget(BaseCallback):
    """Stops training once the run's training time reaches its ``budget_s``."""

    def __init__(self, run):
        super().__init__()
        self.run = run

    def _on_step(self) -> bool:
        if self.run.train_time() >= self.run.budget_s:
            self.run.clock["stopped_by"] = "wall_budget_s"
            return False
        return True


class OmegaCurriculum(BaseCallback):
    """Sets P(omega_d = -1) of the training episodes before each rollout (``omega_curriculum``)."""

    def __init__(self, run):
        super().__init__()
        self.run = run

    def _on_rollout_start(self) -> None:
        run = self.run
        set_omega_negative_prob(
            run.venv, curriculum_prob(run.curriculum, self.model.num_timesteps, run.total)
        )

    def _on_step(self) -> bool:
        return True


class Evaluation(EvalCallback):
    """EvalCallback continuing the run's evaluations; evaluations.npz (with the training time of
    each evaluation, ``train_time_s``) is replaced atomically. With ``eval_reseed`` every
    evaluation runs the same episodes (eval env reseeded with seed + 10000)."""

    def __init__(self, run, eval_env, history: dict | None, **kwargs):
        super().__init__(eval_env, log_path=str(run.out), callback_on_new_best=SaveBest(run), **kwargs)
        self.run = run
        self.train_times = []
        if history and history["timesteps"]:  # a resumed run keeps its evaluations and its best
            self.evaluations_timesteps = history["timesteps"]
            self.evaluations_results = history["results"]
            self.evaluations_length = history["ep_lengths"]
            self.best_mean_reward = history["best"]
            self.train_times = list(history.get("train_time_s", []))

    def _on_step(self) -> bool:
        run, n = self.run, len(self.evaluations_timesteps)
        if run.settings["eval_reseed"] and self.eval_freq > 0 and self.n_calls % self.eval_freq == 0:
            self.eval_env.seed(run.seed + 10_000)
        t_train, t_eval = run.train_time(), time.time()
        run.clock["at_eval"] = round(t_train, 2)  # SaveBest's, called in super()._on_step()
        path, self.log_path = self.log_path, io.BytesIO()  # EvalCallback's np.savez: discarded
        try:
            with warnings.catch_warnings():  # ArrayStack keeps the episode log itself, without VecMonitor
                warnings.filterwarnings("ignore", "Evaluation environment is not wrapped with a ``Monitor``")
                cont = super()._on_step()
        finally:
            self.log_path = path
        if len(self.evaluations_timesteps) > n:
            self.train_times.append(run.clock["at_eval"])
            buf = io.BytesIO()
            np.savez(
                buf,
                timesteps=self.evaluations_timesteps,
                results=self.evaluations_results,
                ep_lengths=self.evaluations_length,
                train_time_s=np.array(self.train_times[-len(self.evaluations_timesteps) :]),
            )
            atomic_write(run.out / "evaluations.npz", buf.getvalue())
        run.clock["eval"] += time.time() - t_eval
        return cont
