"""Smoke runs of the learned-baseline recipes of issue 17 (wall budget, RecurrentPPO, teacher-student).

Each trains for a few seconds on 2 s episodes; what is checked is the machinery (budget stop
and resume, saving and loading, the same evaluation episodes, the privileged observation), not
learning.
"""

from __future__ import annotations

import importlib.util
import json

import numpy as np
import pytest
import yaml

pytest.importorskip("stable_baselines3")

from agents.training.config import CONFIG_DIR  # noqa: E402
from agents.training.train import train  # noqa: E402
from riser_gym.registration import ENV_ID  # noqa: E402

SHORT = {"scenario": "paper", "include_action": True, "episode_seconds": 2.0}  # 33 steps


def _yaml(name):
    return yaml.safe_load((CONFIG_DIR / name).read_text())[ENV_ID]


def test_recipe_configs_differ_from_the_recipe_they_vary_only_where_stated():
    for algo in ("sac", "ppo"):
        a, b = _yaml(f"{algo}.yml"), _yaml(f"{algo}_300s.yml")
        assert b.pop("wall_budget_s") == 300 and b.pop("n_timesteps") > a.pop("n_timesteps")
        assert a == b
    t = _yaml("ppo_teacher.yml")
    assert t.pop("privileged") is True
    t.pop("n_timesteps")
    assert t == {**a, "wall_budget_s": 300}
    lin, ppo = _yaml("ppo_lin.yml"), _yaml("ppo.yml")
    rate = lin.pop("learning_rate")
    assert rate.startswith("lin_") and float(rate[4:]) == ppo.pop("learning_rate") and lin == ppo
    ppo, eq = _yaml("ppo_300s.yml"), _yaml("ppo_equivariant.yml")
    assert eq.pop("policy") == "SignEquivariantPolicy" and ppo.pop("policy") == "MlpPolicy" and ppo == eq
    lin, long = _yaml("ppo_lin.yml"), _yaml("ppo_lin_1e7.yml")
    assert long.pop("n_timesteps") == 1e7 and lin.pop("n_timesteps") == 4e6 and lin == long
    lin, teacher = _yaml("ppo_lin.yml"), _yaml("ppo_teacher_lin.yml")
    assert teacher.pop("privileged") is True and lin == teacher
    lin, cur = _yaml("ppo_lin.yml"), _yaml("ppo_curriculum_lin.yml")
    assert cur.pop("omega_curriculum") == [0.0, 0.5, 0.5] and lin == cur
    lin, asym = _yaml("ppo_lin.yml"), _yaml("ppo_asymmetric_lin.yml")
    assert asym.pop("policy") == "AsymmetricActorCriticPolicy" and lin.pop("policy") == "MlpPolicy"
    assert lin == asym
    student = yaml.safe_load((CONFIG_DIR / "student.yml").read_text())["student"]
    long = yaml.safe_load((CONFIG_DIR / "student_long.yml").read_text())["student"]
    folder = yaml.safe_load((CONFIG_DIR / "student_long_folder.yml").read_text())["student"]
    assert folder.pop("teacher_checkpoint") == "final" and long["teacher_checkpoint"] == "best"
    assert folder == {k: v for k, v in long.items() if k != "teacher_checkpoint"}
    assert (long.pop("history"), long.pop("budget_s")) == (32, 480)
    assert (student.pop("history"), student.pop("budget_s")) == (16, 120) and student == long
    lin, known = _yaml("ppo_lin.yml"), _yaml("ppo_known_lin.yml")
    assert known.pop("n_timesteps") == 8e6 and lin.pop("n_timesteps") == 4e6 and lin == known
    lin, lstm = _yaml("ppo_lstm_lin.yml"), _yaml("ppo_lstm.yml")
    assert lin.pop("learning_rate") == "lin_3e-4" and lstm.pop("learning_rate") == 3e-4
    assert lin.pop("n_timesteps") == 2e6 and lstm.pop("wall_budget_s") == 300
    lstm.pop("n_timesteps")
    assert lin == lstm
    lin, slow = _yaml("ppo_lstm_lin.yml"), _yaml("ppo_lstm_slow.yml")
    assert slow.pop("learning_rate") == "lin_1e-4" and lin.pop("learning_rate") == "lin_3e-4"
    assert slow.pop("target_kl") == 0.01 and lin.pop("target_kl") == 0.03
    assert slow.pop("n_timesteps") == 4e6 and lin.pop("n_timesteps") == 2e6 and lin == slow
    slow, long = _yaml("ppo_lstm_slow.yml"), _yaml("ppo_lstm_long.yml")
    assert long.pop("n_timesteps") == 8e6 and slow.pop("n_timesteps") == 4e6 and slow == long
    t, tl = _yaml("ppo_teacher_lin.yml"), _yaml("ppo_teacher_long.yml")
    assert tl.pop("n_timesteps") == 8e6 and t.pop("n_timesteps") == 4e6 and t == tl
    lin, ft = _yaml("ppo_lin.yml"), _yaml("ppo_finetune_slow.yml")
    assert ft.pop("learning_rate") == "lin_1e-4" and lin.pop("learning_rate") == "lin_3e-4" and lin == ft
    ex = _yaml("ppo_finetune_explore.yml")
    assert ex.pop("target_kl") is None and ft.pop("target_kl") == 0.03 and ex.pop("init_log_std") == -1.0
    assert ex.pop("learning_rate") == "lin_1e-4" and ex == ft
    t, slow = _yaml("ppo_teacher.yml"), _yaml("ppo_teacher_slow.yml")
    assert slow.pop("learning_rate") == "lin_1e-4" and t.pop("learning_rate") == 3e-4
    assert slow.pop("target_kl") == 0.01 and t.pop("target_kl") == 0.03
    assert slow.pop("n_timesteps") == 3e6 and t.pop("wall_budget_s") == 300
    t.pop("n_timesteps")
    assert t == slow


def test_wall_budget_stops_saves_and_resumes(tmp_path):
    from agents.policy.vec_env import RiserSB3VecEnv

    warm = RiserSB3VecEnv(1, **SHORT)  # the kernel's compilation is not what the budget measures
    warm.reset()
    warm.step(np.zeros((1, 3), np.float32))
    warm.close()
    run = tmp_path / "ppo"
    train(
        "ppo", out=run, timesteps=6.4e5, env_kwargs=SHORT, n_envs=2, eval_freq=64, eval_episodes=1,
        checkpoint_freq=0, progress=False, budget_s=2.0,
    )  # fmt: skip
    cfg = json.loads((run / "config.json").read_text())
    assert cfg["stopped_by"] == "wall_budget_s" and cfg["wall_budget_s"] == 2.0
    assert 2.0 <= cfg["train_time_s"] < 4.0 and cfg["train_time_s"] <= cfg["wall_time_s"]
    d = np.load(run / "evaluations.npz")
    assert len(d["train_time_s"]) == len(d["timesteps"]) >= 2 and np.all(np.diff(d["train_time_s"]) > 0)
    # every evaluation ran the same episodes: the reference of multiseed is computed on them
    from agents.policy.agent import TrainedAgent
    from agents.studies.multiseed import ftc_reference

    best = TrainedAgent(run / "best")
    i = list(d["timesteps"]).index(best.config["best_step"])
    assert best.config["train_time_s"] == d["train_time_s"][i]  # its evaluation's time not counted
    assert ftc_reference(run, best) == pytest.approx(d["results"].mean(axis=1).max(), rel=1e-5)
    with pytest.raises(ValueError, match="budget_s=1: the run .* already trained"):
        train(out=run, resume=True, budget_s=1.0, progress=False)
    train(out=run, resume=True, budget_s=3.0, progress=False)
    cfg2 = json.loads((run / "config.json").read_text())
    assert cfg2["timesteps"] > cfg["timesteps"] and 3.0 <= cfg2["train_time_s"] < 5.0
    with pytest.raises(ValueError, match=r"budget_s=-1\.0; allowed: a number of seconds > 0"):
        train("ppo", out=tmp_path / "bad", env_kwargs=SHORT, budget_s=-1.0, progress=False)


def test_recurrent_ppo_recipe_trains_saves_and_loads(tmp_path):
    pytest.importorskip("sb3_contrib")
    import agents

    run = tmp_path / "lstm"
    train(
        out=run, config=str(CONFIG_DIR / "ppo_lstm.yml"), timesteps=256, env_kwargs=SHORT, n_envs=2,
        eval_freq=0, checkpoint_freq=0, progress=False,
    )  # fmt: skip
    cfg = json.loads((run / "config.json").read_text())
    assert cfg["algo"] == "ppo_lstm" and cfg["policy"]["policy_class"] == "MlpLstmPolicy"
    agent = agents.load(str(run))
    env = agent.make_env()
    obs, _ = env.reset(seed=0)
    a0 = agent.predict(obs)[0]
    a1 = agent.predict(obs)[0]  # same observation, later in the episode: the LSTM state moved
    agent.reset()
    assert np.array_equal(agent.predict(obs)[0], a0) and not np.array_equal(a0, a1)


def test_teacher_student_recipe(tmp_path):
    import agents
    from agents.policy.stack import make_vec_env
    from agents.training.distill import distill

    venv = make_vec_env(2, SHORT, 1, None, seed=0, privileged=True)
    obs = venv.reset()
    assert obs.shape == (2, 15 + 15 + 45)
    sim = venv.venv.venv.venv.sim  # VecMonitor -> PrivilegedObs -> RiserSB3VecEnv -> vector env
    assert np.array_equal(obs[:, 15:18], sim.omega.astype(np.float32))
    assert np.array_equal(obs[:, 18:21], np.full((2, 3), 0.7, np.float32))  # u_h itself (layout 2)
    from agents.policy.vec_env import privileged_features, privileged_layout

    old = privileged_features(sim, layout=1)  # the layout of runs without the record
    assert np.allclose(old[:, 3:6], 0.7 / 2e6) and np.array_equal(old[:, 6:], obs[:, 21:30])
    assert privileged_layout({}) == 1 and privileged_layout({"privileged_features": 2}) == 2
    with pytest.raises(ValueError, match=r"privileged_features=3 in a run's config.json; allowed: \(1, 2\)"):
        privileged_layout({"privileged_features": 3})
    from agents.policy.vec_env import PrivilegedObs, RiserSB3VecEnv

    with pytest.raises(ValueError, match=r"layout=3; allowed: \(1, 2\)"):
        PrivilegedObs(RiserSB3VecEnv(1, **SHORT), layout=3)
    done = np.zeros(2, bool)
    while not done.all():
        o, _, done, infos = venv.step(np.zeros((2, 3), np.float32))
    assert infos[0]["terminal_observation"].shape == (75,)
    venv.close()
    teacher = tmp_path / "teacher"
    train(
        out=teacher, config=str(CONFIG_DIR / "ppo_teacher.yml"), timesteps=128, env_kwargs=SHORT,
        n_envs=2, eval_freq=0, checkpoint_freq=0, progress=False,
    )  # fmt: skip
    assert json.loads((teacher / "config.json").read_text())["privileged_features"] == 2
    with pytest.raises(ValueError, match="has no best/ .* allowed: .* teacher_checkpoint='final'"):
        distill(teacher, tmp_path / "s0", budget_s=0.01)
    student = distill(
        teacher, tmp_path / "student", budget_s=0.01, n_envs=2, grad_steps=5, batch_size=16,
        teacher_checkpoint="final",
    )  # fmt: skip
    s = agents.load(str(student))
    assert s.n_stack == 16 and s.obs_dim == 15 and s.config["recipe"] == "teacher_student"
    assert s.predict(s.make_env().reset(seed=0)[0])[0].shape == (3,)
    with pytest.raises(ValueError, match="teacher=.* was not trained with privileged: true"):
        distill(student, tmp_path / "s2", budget_s=0.01)
    with pytest.raises(ValueError, match="student setting history=0; allowed: a number > 0"):
        distill(teacher, tmp_path / "s3", history=0)


def test_a_privileged_teacher_driven_by_the_sign_estimate_acts_as_the_teacher_given_omega(tmp_path):
    """RMA's second phase (``riser-gym train-sign --base TEACHER``): the estimate takes omega's
    place in the teacher's input. Given the true omega instead of the estimate, the agent on the
    plain env acts exactly as the teacher on the privileged observation of the same episode."""
    from agents.policy.agent import TrainedAgent
    from agents.policy.sign_lift import SignAdaptiveAgent
    from agents.policy.vec_env import PrivilegedObs, RiserSB3VecEnv
    from agents.training.sign_estimator import train as train_sign

    teacher = tmp_path / "teacher"
    train(
        out=teacher, config=str(CONFIG_DIR / "ppo_teacher.yml"), timesteps=128, env_kwargs=SHORT,
        n_envs=2, eval_freq=0, checkpoint_freq=0, progress=False,
    )  # fmt: skip
    run = train_sign(tmp_path / "rma", base=str(teacher), iterations=1, n_envs=2, steps=40, epochs=1)
    agent = SignAdaptiveAgent(run)
    assert (
        agent.privileged
        and not agent.mirror
        and json.loads((run / "config.json").read_text())["mirror_fg"] is False
    )
    plain, priv = RiserSB3VecEnv(2, **SHORT), PrivilegedObs(RiserSB3VecEnv(2, **SHORT))
    plain.seed(3)
    priv.seed(3)
    obs, aug = plain.reset(), priv.reset()
    sim = plain.venv.sim
    t_agent = TrainedAgent(teacher)
    wrong = SignAdaptiveAgent(run)  # given the opposite direction: other actions
    wrong.sign_override = lambda est: -sim.omega.astype(np.float32)
    assert not np.array_equal(wrong.predict(obs)[0], t_agent.predict(aug)[0])
    t_agent.reset()
    start = np.ones(2, bool)
    agent.sign_override = lambda est: sim.omega.astype(np.float32)  # read at each step
    for _ in range(20):
        a = agent.predict(obs, episode_start=start)[0]
        b = t_agent.predict(aug, episode_start=start)[0]
        assert np.array_equal(a, b)
        assert np.array_equal(aug[:, :15], obs)
        obs, _, start, _ = plain.step(a)
        aug, _, _, _ = priv.step(b)
    plain.close()
    priv.close()
    from agents.policy.sign_lift import teacher_features

    bad = json.loads((teacher / "config.json").read_text())
    bad["env_kwargs"]["scenario"] = "sign_flip"
    with pytest.raises(ValueError, match=r"base: a privileged teacher trained with env_kwargs=.*'sign_flip'"):
        teacher_features(bad)


def test_asymmetric_actor_critic_acts_on_the_plain_observation(tmp_path):
    """The critic gets the privileged observation, the actor only the plain one of each frame:
    the actions do not change with the privileged entries, the value does; the saved agent acts
    on the plain env, as the SB3 model on its training VecEnv."""
    import torch

    import agents
    from agents.policy.asymmetric import actor_index

    run = tmp_path / "asym"
    train(
        out=run, config=str(CONFIG_DIR / "ppo_asymmetric_lin.yml"), timesteps=256, env_kwargs=SHORT,
        n_envs=2, eval_freq=0, checkpoint_freq=0, progress=False,
    )  # fmt: skip
    cfg = json.loads((run / "config.json").read_text())
    assert (cfg["privileged"], cfg["privileged_features"]) == (False, 2)
    assert cfg["policy"]["policy_class"] == "AsymmetricActorCriticPolicy"
    assert cfg["policy"]["observation_space"]["shape"] == [8 * 75]
    assert cfg["policy"]["kwargs"]["actor_index"] == actor_index(75, 8)
    assert actor_index(75, 2) == list(range(15)) + list(range(75, 90))
    agent = agents.load(str(run))
    assert (agent.obs_dim, agent.frame_dim, agent.n_stack) == (15, 75, 8)
    pol = agent.policy
    x = torch.randn(4, 8 * 75)
    y = x.clone()
    hidden = torch.ones(8 * 75, dtype=torch.bool)
    hidden[actor_index(75, 8)] = False
    y[:, hidden] = 10 * torch.randn(4, int(hidden.sum()))
    with torch.no_grad():
        assert torch.equal(
            pol.get_distribution(x).distribution.mean, pol.get_distribution(y).distribution.mean
        )
        assert not torch.equal(pol.predict_values(x), pol.predict_values(y))
    assert agent.make_env().observation_space.shape == (15,)
    model, venv = agents.load_sb3(str(run), n_envs=2)  # its PrivilegedObs: the critic's input
    assert venv.observation_space.shape == (8 * 75,)
    obs, start = venv.reset(), np.ones(2, bool)
    actions = []
    for _ in range(70):  # over two episode ends (33 steps each)
        a_sb3, _ = model.predict(obs, deterministic=True)
        plain = venv.get_original_obs()[:, -75:-60]  # the plain part of the newest raw frame
        a_load, _ = agent.predict(plain, episode_start=start)
        assert np.array_equal(a_sb3, a_load)
        actions.append(a_load)
        obs, _, start, _ = venv.step(a_sb3)
    assert np.ptp(np.concatenate(actions)) > 0
    venv.close()
    bad = dict(
        cfg, policy={**cfg["policy"], "kwargs": {**cfg["policy"]["kwargs"], "actor_index": list(range(120))}}
    )
    (run / "config.json").write_text(json.dumps(bad))
    with pytest.raises(
        ValueError, match="actor_index of the saved AsymmetricActorCriticPolicy does not match"
    ):
        agents.load(str(run))


def test_asymmetric_actor_critic_is_refused_with_a_privileged_actor_or_another_algorithm(tmp_path):
    import shutil

    src = CONFIG_DIR / "ppo_asymmetric_lin.yml"
    bad = tmp_path / "bad.yml"
    text = src.read_text().replace("  n_envs: 16\n", "  n_envs: 16\n  privileged: true\n")
    bad.write_text(text)
    with pytest.raises(
        ValueError, match="policy 'AsymmetricActorCriticPolicy' with privileged=True; allowed"
    ):
        train(out=tmp_path / "r", config=str(bad), timesteps=64, env_kwargs=SHORT, progress=False)
    shutil.copy(src, tmp_path / "ok.yml")
    with pytest.raises(
        ValueError, match="algo='sac' with policy 'AsymmetricActorCriticPolicy'; allowed: 'ppo'"
    ):
        train(out=tmp_path / "r", algo="sac", config=str(tmp_path / "ok.yml"), timesteps=64, env_kwargs=SHORT)
    assert not (tmp_path / "r").exists()
    from gymnasium import spaces
    from stable_baselines3.common.torch_layers import NatureCNN

    from agents.policy.asymmetric import AsymmetricActorCriticPolicy, actor_index

    box = spaces.Box(-1, 1, (150,))
    with pytest.raises(ValueError, match="features_extractor_class='NatureCNN'; allowed: FlattenExtractor"):
        AsymmetricActorCriticPolicy(
            box, spaces.Box(-1, 1, (3,)), lambda _: 0.0, actor_index=actor_index(75, 2),
            features_extractor_class=NatureCNN,
        )  # fmt: skip
    with pytest.raises(ValueError, match=r"actor_index=\[150\]; allowed: .* in \[0, 150\)"):
        AsymmetricActorCriticPolicy(box, spaces.Box(-1, 1, (3,)), lambda _: 0.0, actor_index=[150])


def test_omega_curriculum_sets_the_training_draw_and_leaves_the_evaluations_alone(tmp_path, monkeypatch):
    """P(omega_d = -1) of the training episodes follows omega_curriculum from the first reset
    on (monitor.csv episodes are the training ones); the env keyword draws as asked."""
    import gymnasium as gym

    import riser_gym  # noqa: F401
    from agents.policy.vec_env import RiserSB3VecEnv
    from agents.training.config import curriculum_prob, set_omega_negative_prob

    assert curriculum_prob((0.0, 0.5, 0.5), 0, 100) == 0.0
    assert curriculum_prob((0.0, 0.5, 0.5), 25, 100) == 0.25
    assert curriculum_prob((0.0, 0.5, 0.5), 90, 100) == 0.5
    signs = []
    for p in (0.0, 1.0, 0.2):
        env = gym.make("RiserVessel-v0", omega_negative_prob=p)
        signs.append([env.reset(seed=k)[1] and env.unwrapped.episode_params["omega"] for k in range(200)])
    assert np.all(np.array(signs[0]) == 1.0) and np.all(np.array(signs[1]) == -1.0)
    assert 0.15 < np.mean(np.array(signs[2]) == -1.0) < 0.25
    with pytest.raises(ValueError, match=r"omega_negative_prob=0.2 with omega=\(1.0, 1.0, 1.0\); allowed"):
        gym.make("RiserVessel-v0", scenario="nominal", omega_negative_prob=0.2)
    venv = RiserSB3VecEnv(4, **SHORT)
    set_omega_negative_prob(venv, 1.0)
    venv.seed(0)
    venv.reset()
    assert np.all(venv.venv.sim.omega == -1.0)
    venv.close()

    import agents.training.train as train_module

    calls = []

    def recording(venv, p):
        set_omega_negative_prob(venv, p)
        calls.append((venv, venv.unwrapped.venv.config.actuators.omega_negative_prob))

    from agents.training import callbacks

    monkeypatch.setattr(train_module, "set_omega_negative_prob", recording)  # the first draw
    monkeypatch.setattr(callbacks, "set_omega_negative_prob", recording)  # before each rollout
    run = tmp_path / "cur"
    train(
        out=run, config=str(CONFIG_DIR / "ppo_curriculum_lin.yml"), timesteps=4096, env_kwargs=SHORT,
        n_envs=2, eval_freq=1024, checkpoint_freq=0, progress=False,
    )  # fmt: skip
    # before the first reset, then at each rollout of 2 x 512 steps: linear to 0.5 over 2048 steps
    assert [p for _, p in calls] == [0.0, 0.0, 0.25, 0.5, 0.5]
    assert len({id(v) for v, _ in calls}) == 1  # one venv, the training one (evaluations: 0.5)
    assert json.loads((run / "config.json").read_text())["hyperparams"]["omega_curriculum"] == [0.0, 0.5, 0.5]
    calls.clear()
    train(out=run, resume=True, timesteps=5120, progress=False)  # the schedule read back from the run
    assert [p for _, p in calls] == [0.5, 0.5]
    bad = tmp_path / "bad.yml"
    for value, match in (
        ("[0.0, 1.5, 0.5]", "omega_curriculum=\\[0.0, 1.5, 0.5\\]; allowed"),
        ("[0.0, 0.5]", "omega_curriculum=\\[0.0, 0.5\\]; allowed"),
    ):
        bad.write_text((CONFIG_DIR / "ppo_curriculum_lin.yml").read_text().replace("[0.0, 0.5, 0.5]", value))
        with pytest.raises(ValueError, match=match):
            train(out=tmp_path / "r", config=str(bad), timesteps=64, env_kwargs=SHORT, progress=False)
    with pytest.raises(ValueError, match="with a fixed omega in env_kwargs"):
        train(
            out=tmp_path / "r",
            config=str(CONFIG_DIR / "ppo_curriculum_lin.yml"),
            timesteps=64,
            env_kwargs={**SHORT, "omega": [1.0, 1.0, 1.0]},
            progress=False,
        )
    assert not (tmp_path / "r").exists()


def test_every_shipped_yaml_fits_its_algorithm_and_a_mismatch_is_refused_first(tmp_path):
    from agents.training.config import algo_of, check_hyperparams, load_hyperparams

    for name, algo in [("ppo", "ppo"), ("ppo_300s", "ppo"), ("sac", "sac"), ("sac_300s", "sac"),
                       ("ppo_teacher", "ppo"), ("ppo_lstm", None)]:  # fmt: skip
        if algo is None and importlib.util.find_spec("sb3_contrib") is None:
            continue
        path = CONFIG_DIR / f"{name}.yml"
        hp = load_hyperparams(algo or "ppo", path)
        check_hyperparams(algo_of(algo, hp), hp, path)
    out = tmp_path / "run"
    with pytest.raises(ValueError, match=r"\['buffer_size'.* are not ppo hyperparameters.*pass --algo sac"):
        train(config=str(CONFIG_DIR / "sac_300s.yml"), out=out, progress=False)
    assert not out.exists()


def test_a_budget_that_is_not_whole_rollouts_is_announced_and_met_at_the_next_rollout_end(tmp_path, capsys):
    run = tmp_path / "ppo"
    train(
        "ppo",
        out=run,
        timesteps=100,
        env_kwargs=SHORT,
        n_envs=2,
        eval_freq=0,
        checkpoint_freq=0,
        progress=False,
    )
    rollout = 2 * _yaml("ppo.yml")["n_steps"]
    assert json.loads((run / "config.json").read_text())["timesteps"] == rollout
    assert (
        f"rollouts of n_envs x n_steps = {rollout} steps, so this run ends at {rollout} steps"
        in capsys.readouterr().err
    )
