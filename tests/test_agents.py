"""SB3 adapter, training smoke runs, shipped models and the benchmark's quick mode."""

import json
import re

import numpy as np
import pytest

pytest.importorskip("stable_baselines3")

from agents.policy.agent import SHIPPED  # noqa: E402
from agents.policy.vec_env import RiserSB3VecEnv  # noqa: E402


def test_sb3_adapter_terminal_observation_and_time_limit():
    venv = RiserSB3VecEnv(3, scenario="paper", episode_seconds=0.6)  # 10 steps
    obs = venv.reset()
    assert obs.shape == (3, 12)
    for _k in range(10):
        obs, rew, dones, infos = venv.step(np.zeros((3, 3), np.float32))
    assert dones.all() and rew.dtype == np.float32
    for info in infos:
        assert info["TimeLimit.truncated"] is True
        assert info["terminal_observation"].shape == (12,)
        assert not np.array_equal(info["terminal_observation"], obs[0])  # obs is the reset one
    venv2 = RiserSB3VecEnv(1, scenario="free", max_displacement=1.0)
    venv2.reset()
    for _ in range(500):
        _, _, d, infos = venv2.step(np.ones((1, 3), np.float32))
        if d[0]:
            break
    assert d[0] and infos[0]["TimeLimit.truncated"] is False


def test_sb3_vec_env_checker_style_seeding():
    a, b = RiserSB3VecEnv(2, scenario="paper"), RiserSB3VecEnv(2, scenario="paper")
    a.seed(5)
    b.seed(5)
    assert np.array_equal(a.reset(), b.reset())
    assert a.get_attr("num_envs") == [2, 2]


@pytest.mark.parametrize("algo", ["ppo", "sac"])
def test_training_smoke_and_reload(algo, tmp_path):
    from agents.policy.loading import load_agent
    from agents.training.train import train

    out = train(
        algo,
        out=tmp_path / algo,
        timesteps=600,
        n_envs=2,
        eval_freq=300,
        eval_episodes=1,
        checkpoint_freq=0,
        progress=False,
        env_kwargs={"scenario": "paper", "include_action": True, "episode_seconds": 3.0},
    )
    for f in (
        "policy.safetensors",
        "normalization.json",
        "config.json",
        "training_state.pt",
        "curve.png",
        "evaluations.npz",
    ):
        assert (out / f).exists(), f
    meta = json.loads((out / "config.json").read_text())
    assert meta["algo"] == algo and meta["timesteps"] >= 600 and meta["wall_time_s"] > 0
    agent = load_agent(out)
    a, _ = agent.predict(np.zeros(15, np.float32))
    assert a.shape == (3,) and np.all(np.abs(a) <= 1)
    # resume continues the step count (timesteps: the run's total), the evaluations and the episode log
    before = np.load(out / "evaluations.npz")["timesteps"]
    episodes = len((out / "monitor.csv").read_text().splitlines())
    done = meta["timesteps"]
    train(
        algo,
        out=out,
        timesteps=done + 400,
        n_envs=2,
        eval_freq=200,
        checkpoint_freq=0,
        progress=False,
        resume=True,
        env_kwargs={"scenario": "paper", "include_action": True, "episode_seconds": 3.0},
    )
    assert json.loads((out / "config.json").read_text())["timesteps"] >= done + 400
    after = np.load(out / "evaluations.npz")["timesteps"]
    assert (
        len(after) > len(before)
        and np.array_equal(after[: len(before)], before)
        and np.all(np.diff(after) > 0)
    )
    assert len((out / "monitor.csv").read_text().splitlines()) > episodes


def test_rl_zoo_format_hyperparams_parse():
    from agents.policy.config import split_hyperparams
    from agents.training.config import load_hyperparams

    for algo in ("ppo", "sac"):
        hp, n_envs, n_steps, norm, stack = split_hyperparams(load_hyperparams(algo))
        assert n_envs >= 1 and n_steps > 0 and isinstance(norm, dict) and stack >= 1
        assert "policy_kwargs" in hp and "net_arch" in hp["policy_kwargs"]


@pytest.mark.parametrize("name", SHIPPED)
def test_shipped_models_load_and_run_in_the_env(name):
    import gymnasium as gym

    import riser_gym  # noqa: F401
    from agents.policy.loading import MODELS_DIR, load_agent
    from riser_gym.metrics import episode_metrics, rollout

    if not (MODELS_DIR / name / "config.json").exists():
        pytest.fail(f"shipped model {name} is missing")
    agent = load_agent(name)
    env = gym.make("RiserVessel-v0", **{**agent.env_kwargs, "episode_seconds": 20.0})
    m = episode_metrics(rollout(agent, env, seed=0), t0=10.0)
    assert np.isfinite(m["return"]) and m["duration"] > 0


def test_benchmark_quick_writes_its_files(tmp_path):
    from agents.bench.benchmark import benchmark

    summary = benchmark(
        tmp_path,
        controllers=("zero", "pd", "ftc", "ppo", "sac", "ppo_sign"),
        quick=True,
        workers=1,
        progress=False,
    )
    for f in ("episodes.csv", "results.json", "summary.md", "bars.png", "timeseries_paper.png"):
        assert (tmp_path / f).exists(), f
    assert "paper|ftc" in summary and summary["paper|zero"]["n"] == 1
    md = (tmp_path / "summary.md").read_text()
    assert "AdaptiveFTC" in md and "PPO" in md and "heldout_T+20%" in md
    # every markdown table renders: each row has its header's cells (unescaped "|" separate them)
    tables = re.findall(r"(?m)(?:^\|.*\n)+", md)
    assert len(tables) >= 3
    for table in tables:
        widths = {len(re.split(r"(?<!\\)\|", row)) for row in table.splitlines()}
        assert len(widths) == 1, table[:300]
    res = json.loads((tmp_path / "results.json").read_text())
    assert len(res["episodes"]) == 2 * 6 and "paper|ppo_sign" in summary


def test_package_data_ships_every_model_file():
    """A non-editable install must carry the shipped models (pyproject package-data globs)."""
    import fnmatch
    from pathlib import Path

    tomllib = pytest.importorskip("tomllib")  # Python >= 3.11

    root = Path(__file__).resolve().parents[1]
    globs = tomllib.loads((root / "pyproject.toml").read_text())["tool"]["setuptools"]["package-data"][
        "agents"
    ]
    files = [
        p.relative_to(root / "agents").as_posix()
        for p in (root / "agents" / "models").rglob("*")
        if p.is_file()
    ]
    assert files
    missing = [
        f for f in files if not any(fnmatch.fnmatch(f, g) and f.count("/") == g.count("/") for g in globs)
    ]
    assert not missing, missing


@pytest.mark.parametrize("name", ["ppo", "sac"])
def test_fast_action_path_equals_sb3_predict(name):
    from agents.policy.loading import TrainedAgent

    a = TrainedAgent(name)
    rng = np.random.default_rng(0)
    for n in (1, 5):
        x = a.norm.normalize_obs((3 * rng.normal(size=(n, a.obs_dim * a.n_stack))).astype(np.float32))
        ref = a.policy.predict(x, deterministic=True)[0]
        got = a._policy_actions(x, True)
        assert got.dtype == ref.dtype and np.array_equal(got, ref)


def test_the_benchmark_runs_the_baselines_and_every_shipped_agent_each_with_a_label():
    from agents.bench.registry import DEFAULT_CONTROLLERS as CONTROLLERS
    from agents.bench.registry import LABELS
    from agents.policy.agent import SHIPPED

    assert sorted(c for c in CONTROLLERS if c not in ("zero", "pd", "ftc", "ftc-realistic")) == sorted(
        SHIPPED
    )
    assert set(LABELS) == set(CONTROLLERS) and len(set(LABELS.values())) == len(LABELS)
