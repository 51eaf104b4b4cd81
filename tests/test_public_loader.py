"""The public loader: agents.load (predict/reset + make_env), agents.load_sb3 (a real SB3 model and
its VecEnv, actions equal to agents.load's), the README snippet, the model cards."""

import json
import os
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("stable_baselines3")

from agents.policy.agent import SHIPPED  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]


def test_readme_snippet_use_shipped_agent_runs():
    snippet = ROOT / "docs" / "snippets" / "use_shipped_agent.py"
    assert len(snippet.read_text().splitlines()) <= 25
    env = {**os.environ, "PYTHONPATH": str(ROOT), "MPLBACKEND": "Agg"}
    r = subprocess.run(
        [sys.executable, str(snippet)], cwd=ROOT, env=env, capture_output=True, text=True, timeout=300
    )
    assert r.returncode == 0, r.stderr
    assert "ppo_sign: 30.0 s" in r.stdout and "PPO: episode done True" in r.stdout


@pytest.mark.parametrize("name", SHIPPED)
def test_load_gives_predict_reset_and_the_training_env(name):
    import agents
    from agents.policy.loading import MODELS_DIR

    policy = agents.load(name)
    assert callable(policy.predict) and callable(policy.reset)
    env = policy.make_env(episode_seconds=1.2, scenario="sign_flip")
    cfg = json.loads((MODELS_DIR / name / "config.json").read_text())
    base = cfg if "env_kwargs" in cfg else policy.base.config  # a sign agent: its base's
    assert env.unwrapped.config.task.include_action is bool(base["env_kwargs"]["include_action"])
    assert env.unwrapped.config.max_episode_steps == 20  # the override: 1.2 s
    obs, _ = env.reset(seed=0)
    assert obs.shape == (15,)
    policy.reset()
    for _ in range(20):
        a, _ = policy.predict(obs)
        obs, _, term, trunc, _ = env.step(a)
        if term or trunc:
            break
    assert trunc and not term
    e = policy.make_env()
    e.reset(seed=1)  # seed 1 draws omega = (-1, +1, +1) in the paper scenario
    omega = np.asarray(e.unwrapped.episode_params["omega"])
    if "omega" in base["env_kwargs"] and "base" not in cfg:  # known direction: its env keeps omega = +1
        assert np.all(omega == 1.0)
    else:
        assert omega[0] == -1.0


@pytest.mark.parametrize(
    "name", ["ppo", "sac", "ppo_known", "sac_known", "agents/models/ppo_teacher_long_seed2"]
)
def test_load_sb3_is_a_real_sb3_model_with_the_same_actions(name):
    """The SB3 route on its VecEnv (VecFrameStack + frozen VecNormalize; a privileged teacher's
    with its PrivilegedObs) gives exactly the actions of agents.load(name).predict on the raw
    observations, over two episode boundaries, 2 envs."""
    from stable_baselines3 import PPO, SAC
    from stable_baselines3.common.vec_env import VecFrameStack, VecNormalize

    import agents
    from agents.policy.vec_env import N_PRIV

    model, venv = agents.load_sb3(name, n_envs=2, episode_seconds=3.0)  # 50 steps per episode
    assert isinstance(model, SAC if name.startswith("sac") else PPO)
    assert isinstance(venv, VecNormalize) and not venv.training and not venv.norm_reward
    frame = 15 + N_PRIV + 3 * 15 if "teacher" in name else 15  # + faults, omega_d * obs
    assert isinstance(venv.venv, VecFrameStack) and venv.observation_space.shape == (8 * frame,)
    assert model.get_env() is venv
    policy = agents.load(name)
    obs, start = venv.reset(), np.ones(2, bool)
    for _ in range(130):
        a_sb3, _ = model.predict(obs, deterministic=True)
        raw = venv.get_original_obs()[:, -frame:]  # the newest frame of the unnormalised stack
        a_load, _ = policy.predict(raw, episode_start=start)
        assert np.array_equal(a_sb3, a_load)
        obs, _, start, _ = venv.step(a_sb3)


def test_load_sb3_refuses_a_sign_adaptive_agent_with_a_hint():
    import agents

    with pytest.raises(ValueError, match="load_sb3\\('[^']*ppo_known_seed0'\\)") as e:
        agents.load_sb3("ppo_sign")
    hint = re.search(r"load_sb3\('([^']*)'\)", str(e.value))[1]
    model, venv = agents.load_sb3(hint)  # the hint names the lift's base as a loadable path
    assert type(model).__name__ == "PPO"
    venv.close()


def test_import_agents_loads_no_torch():
    r = subprocess.run(
        [
            sys.executable,
            "-c",
            "import sys, agents; assert 'torch' not in sys.modules; "
            "assert callable(agents.load) and callable(agents.load_sb3)",
        ],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert r.returncode == 0, r.stderr


@pytest.mark.parametrize("name", SHIPPED)
def test_model_cards_quote_the_config_and_the_benchmark(name):
    from agents.policy.loading import MODELS_DIR

    card = (MODELS_DIR / name / "MODEL_CARD.md").read_text()
    cfg = json.loads((MODELS_DIR / name / "config.json").read_text())
    for section in ("## Training", "## Benchmark", "## Reproduce", "## Limitations"):
        assert section in card, section
    assert str(cfg["wall_time_s"]) in card
    if "timesteps" in cfg:
        assert str(cfg["timesteps"]) in card and "riser-gym train --algo" in card
    summary = (ROOT / "docs" / "benchmark" / "summary.md").read_text()
    rows = [ln for ln in card.splitlines() if ln.startswith("| paper |")]
    for row in rows:  # every copied row is in summary.md's compact table, cell for cell
        cells = [c.strip() for c in row.strip("|").split("|")]
        assert all(c in summary for c in cells)
