"""Teacher-student distillation: a history-based student learns to act like a privileged teacher.

The teacher is a PPO run of ``agents/configs/ppo_teacher.yml``: its observation also holds the
control direction omega, the fault state and omega_d * obs (:class:`agents.policy.vec_env.PrivilegedObs`),
available in simulation only. The student sees what a deployed controller sees, the last
``history`` observations (boundary values and last action, frame-stacked), and is trained by
supervised regression on the teacher's deterministic actions with DAgger (Ross et al. 2011):
round 0 is driven by the teacher, in round k a fraction 0.5**k of the episodes still is, the
others by the current student; all labelled transitions are kept. This is the two-phase scheme
of rapid motor adaptation (Kumar et al. 2021) with the student imitating the teacher's actions
rather than its latent code. No label reaches the student at test time, and no sign lift is
coded anywhere: the teacher learns the role of omega from reward.

The student is saved as a plain PPO agent folder (``MlpPolicy`` actor, ``frame_stack`` =
``history``, frozen normalisation; :mod:`agents.policy.serialization`), so :func:`agents.load` and the
benchmark load it like any run. After each round it is evaluated on the teacher run's
evaluation episodes (eval env seed = training seed + 10000, the same episodes every round);
``evaluations.npz`` holds those scores against the training time (teacher's plus student's).

    riser-gym distill --teacher runs/teacher_s0 --out runs/student_s0 --seed 0
"""

from __future__ import annotations

import io
import time
from pathlib import Path

import numpy as np
import yaml

from agents.policy import serialization as ser
from riser_gym.files import atomic_write, prepare_out_dir

CONFIG = Path(__file__).resolve().parent.parent / "configs" / "student.yml"
OUTPUTS = (ser.POLICY_FILE, ser.NORM_FILE, ser.CONFIG_FILE, "best", "evaluations.npz", "curve.png")


def load_settings(path: str | Path | None = None) -> dict:
    """The distillation settings of ``agents/configs/student.yml`` (or ``path``)."""
    with open(path or CONFIG) as f:
        return dict(yaml.safe_load(f)["student"])


def _check(settings: dict) -> dict:
    allowed = {
        "history": int,
        "budget_s": float,
        "n_envs": int,
        "net_arch": list,
        "learning_rate": float,
        "grad_steps": int,
        "batch_size": int,
        "eval_episodes": int,
        "teacher_checkpoint": str,
    }
    out = {}
    for k, v in settings.items():
        if k not in allowed:
            raise ValueError(f"student setting {k!r} is unknown; allowed: {sorted(allowed)}")
        out[k] = [int(x) for x in v] if allowed[k] is list else allowed[k](v)
        if k == "teacher_checkpoint":
            if v not in ("best", "final"):
                raise ValueError(f"student setting teacher_checkpoint={v!r}; allowed: 'best', 'final'")
        elif allowed[k] is not list and not out[k] > 0:
            raise ValueError(f"student setting {k}={v!r}; allowed: a number > 0")
    missing = set(allowed) - set(out)
    if missing:
        raise ValueError(f"student settings miss {sorted(missing)}")
    return out


def distill(
    teacher: str | Path,
    out: str | Path,
    seed: int = 0,
    config: str | Path | None = None,
    force: bool = False,
    **overrides,
) -> Path:
    """Distil the teacher run ``teacher`` into a student saved in ``out``; returns ``out``.

    Settings: ``agents/configs/student.yml`` (or ``config``), updated by ``overrides``
    (``history``, ``budget_s``: seconds of rollouts and regression, evaluations not counted;
    ``n_envs``, ``net_arch``, ``learning_rate``, ``grad_steps`` per round, ``batch_size``,
    ``eval_episodes``, ``teacher_checkpoint``: ``best``, the teacher run's best periodic
    evaluation, or ``final``). The teacher's training time counted is its whole run's. A folder
    that holds files is refused unless ``force``.
    """
    import torch
    from stable_baselines3 import PPO
    from stable_baselines3.common.evaluation import evaluate_policy
    from stable_baselines3.common.vec_env import VecFrameStack, VecNormalize

    from agents.policy.agent import TrainedAgent
    from agents.policy.stack import make_vec_env
    from agents.policy.vec_env import PrivilegedObs, RiserSB3VecEnv, privileged_layout
    from agents.training.curve import plot_curve
    from agents.training.train import machine_info

    s = _check({**load_settings(config), **overrides})
    run = Path(teacher)
    tcfg = ser.read_config(run)  # the teacher run's: its whole training time counts
    teacher_dir = run / "best" if s["teacher_checkpoint"] == "best" else run
    if not (teacher_dir / ser.CONFIG_FILE).is_file():
        raise ValueError(
            f"teacher={str(teacher)!r} has no best/ (it ran no periodic evaluation); allowed: a run "
            "with evaluations, or the setting teacher_checkpoint='final'"
        )
    if not tcfg.get("privileged"):
        raise ValueError(
            f"teacher={str(teacher)!r} was not trained with privileged: true; allowed: a run of "
            "agents/configs/ppo_teacher.yml"
        )
    out = Path(out)
    prepare_out_dir(out, force=force, outputs=OUTPUTS)
    torch.set_num_threads(1)
    torch.manual_seed(seed)
    rng = np.random.default_rng(seed)
    t_agent = TrainedAgent(teacher_dir)
    ekw = dict(tcfg["env_kwargs"])
    H, n = s["history"], s["n_envs"]

    venv = PrivilegedObs(RiserSB3VecEnv(n, **ekw), layout=privileged_layout(tcfg))
    venv.seed(seed)
    d = venv.venv.observation_space.shape[0]  # the plain observation: the student's input per frame
    # the student's SB3 stack, for its spaces, the normalisation it is saved with and evaluation
    shell = VecNormalize(VecFrameStack(RiserSB3VecEnv(1, **ekw), H), training=False, norm_reward=False)
    kw = {"net_arch": {"pi": s["net_arch"], "vf": [64]}, "log_std_init": -3.0}
    model = PPO("MlpPolicy", shell, seed=seed, device="cpu", policy_kwargs=kw)
    pol = model.policy
    params = (
        list(pol.features_extractor.parameters())
        + list(pol.mlp_extractor.policy_net.parameters())
        + list(pol.action_net.parameters())
    )
    opt = torch.optim.Adam(params, lr=s["learning_rate"])

    def student_mean(x):
        lat = pol.mlp_extractor.forward_actor(pol.extract_features(x, pol.pi_features_extractor))
        return pol.action_net(lat)

    X, Y, steps, t_student = [], [], 0, 0.0
    hist = {"timesteps": [], "results": [], "ep_lengths": [], "train_time_s": []}
    t_teacher = float(tcfg.get("train_time_s", tcfg["wall_time_s"]))
    best, t_wall0, rnd = -np.inf, time.time(), 0

    def meta(**extra) -> dict:
        return {
            "algo": "ppo",
            "recipe": "teacher_student",
            "env_id": "RiserVessel-v0",
            "env_kwargs": ekw,
            "frame_stack": H,
            "normalize": {"norm_obs": True, "norm_reward": False},
            "seed": seed,
            "teacher": str(run),
            "teacher_checkpoint": str(teacher_dir),
            "teacher_timesteps": int(tcfg["timesteps"]),
            "teacher_train_time_s": t_teacher,
            "student": s,
            "rounds": rnd,
            "timesteps": steps,
            "eval_reseed": True,
            "eval_episodes": s["eval_episodes"],
            "wall_time_s": round(time.time() - t_wall0, 1),
            "student_train_time_s": round(t_student, 1),
            "train_time_s": round(t_teacher + t_student, 1),
            "machine": machine_info(),
            **extra,
        }

    while t_student < s["budget_s"]:
        t0 = time.time()
        by_teacher = np.arange(n) < int(round(n * 0.5**rnd))
        obs = venv.reset()
        t_agent.reset()
        stack = np.zeros((n, H * d), np.float32)
        start = np.ones(n, bool)
        xs, ys = [], []
        for _ in range(venv.venv.venv.max_episode_steps):  # one episode per env (a failed one: restarted)
            stack[start] = 0.0
            stack[:, :-d] = stack[:, d:]
            stack[:, -d:] = obs[:, :d]
            a_t = t_agent.predict(obs, episode_start=start)[0]
            xs.append(stack.copy())
            ys.append(a_t)
            act = a_t
            if rnd > 0 and not by_teacher.all():
                with torch.no_grad():
                    a_s = student_mean(torch.as_tensor(shell.normalize_obs(stack.copy()))).numpy()
                act = np.where(by_teacher[:, None], a_t, np.clip(a_s, -1, 1))
            obs, _, start, _ = venv.step(act)
            steps += n
        x, y = np.concatenate(xs), np.concatenate(ys).astype(np.float32)
        if rnd == 0:  # the student's normalisation: round 0's statistics, then frozen
            shell.obs_rms.mean = x.mean(0).astype(np.float64)
            shell.obs_rms.var = x.var(0).astype(np.float64)
            shell.obs_rms.count = float(len(x))
        X.append(shell.normalize_obs(x).astype(np.float32))
        Y.append(y)
        xa, ya = torch.as_tensor(np.concatenate(X)), torch.as_tensor(np.concatenate(Y))
        pol.set_training_mode(True)
        for _ in range(s["grad_steps"]):
            idx = torch.as_tensor(rng.integers(0, len(xa), s["batch_size"]))
            loss = torch.nn.functional.mse_loss(student_mean(xa[idx]), ya[idx])
            opt.zero_grad()
            loss.backward()
            opt.step()
        pol.set_training_mode(False)
        t_student += time.time() - t0
        rnd += 1
        norm_state = ser.normalization_to_json(shell)
        ev = make_vec_env(1, ekw, H, None, seed + 10_000, training=False, norm_state=norm_state)
        ev.seed(seed + 10_000)
        rets, lens = evaluate_policy(
            model, ev, n_eval_episodes=s["eval_episodes"], deterministic=True, return_episode_rewards=True
        )
        ev.close()
        hist["timesteps"].append(steps)
        hist["results"].append([float(r) for r in rets])
        hist["ep_lengths"].append([int(v) for v in lens])
        hist["train_time_s"].append(round(t_teacher + t_student, 2))
        buf = io.BytesIO()
        np.savez(buf, **{k: np.array(v) for k, v in hist.items()})
        atomic_write(out / "evaluations.npz", buf.getvalue())
        print(
            f"distill: round {rnd}, {len(xa)} samples, loss {loss.item():.4f}, teacher share "
            f"{by_teacher.mean():.2f}, eval return {np.mean(rets):.0f}",
            flush=True,
        )
        if np.mean(rets) > best:
            best = float(np.mean(rets))
            ser.write_folder(
                out / "best", lambda tmp, at=steps: ser.save_agent(tmp, model, shell, meta(best_step=at))
            )
    ser.save_agent(out, model, shell, meta())
    plot_curve(out)
    venv.close()
    shell.close()
    return out
