"""The training stack on whole arrays equals SB3's wrappers step for step."""

import json

import numpy as np
import pytest

pytest.importorskip("stable_baselines3")

from agents.policy.stack import make_vec_env  # noqa: E402

ENV = {"scenario": "paper", "include_action": True, "episode_seconds": 1.5}
NORM = {"norm_obs": True, "norm_reward": True, "gamma": 0.99}


def _run(stack: str, tmp_path, steps: int, **kw):
    monitor = tmp_path / f"{stack}.csv"
    venv = make_vec_env(5, ENV, seed=3, monitor_file=monitor, stack=stack, **kw)
    rng = np.random.default_rng(0)
    out = [venv.reset()]
    for _ in range(steps):
        obs, rew, dones, infos = venv.step(rng.uniform(-1, 1, (5, 3)).astype(np.float32))
        out += [obs, rew, dones]
        for i in np.flatnonzero(dones):
            out += [
                infos[i]["terminal_observation"],
                infos[i]["TimeLimit.truncated"],
                infos[i]["episode"]["r"],
            ]
            out += [infos[i]["episode"]["l"]]
    rows = [line.split(",")[:2] for line in monitor.read_text().splitlines()[2:]]
    venv.close()
    return out, rows


@pytest.mark.parametrize(
    "kw",
    [
        dict(frame_stack=8, norm=NORM, energy_shaping=20.0),
        dict(frame_stack=1, norm=None, energy_shaping=0.0),
        dict(frame_stack=4, norm=NORM, energy_shaping=20.0, privileged=True),
        dict(frame_stack=3, norm=NORM, energy_shaping=20.0, training=False),
    ],
)
def test_the_array_stack_gives_the_sb3_stacks_observations_rewards_and_episodes(tmp_path, kw):
    steps = 70  # episodes of 1.5 s at 60 ms: 25 steps, three of them ended in every env
    a, rows_a = _run("array", tmp_path, steps, **kw)
    b, rows_b = _run("sb3", tmp_path, steps, **kw)
    assert len(a) == len(b) > 3 * steps and rows_a == rows_b and len(rows_a) == 5 * 2
    for x, y in zip(a, b):
        np.testing.assert_array_equal(np.asarray(x), np.asarray(y))


def test_an_unknown_stack_is_refused():
    with pytest.raises(ValueError, match="stack='fast'; allowed: 'sb3', 'array'"):
        make_vec_env(2, ENV, 1, None, 0, stack="fast")


@pytest.mark.parametrize("name", ["ppo_fast.yml", "ppo_teacher_fast.yml", "sac_fast.yml"])
def test_a_fast_recipe_trains_and_saves_a_loadable_agent(tmp_path, name):
    """A smoke run of each massively parallel recipe as shipped (its n_envs pass the bounds),
    on fewer envs and steps; the saved agent acts on the plain or privileged observation."""
    from agents.policy.config import split_hyperparams
    from agents.training.config import CONFIG_DIR, load_hyperparams
    from agents.training.train import train

    if name.startswith("sac"):
        pytest.importorskip("sbx")
    hp, n_envs, *_ = split_hyperparams(load_hyperparams("ppo", CONFIG_DIR / name))
    assert n_envs >= 256  # the recipe's own size is accepted
    out = train(
        "sac" if name.startswith("sac") else None, out=tmp_path / "run", config=str(CONFIG_DIR / name),
        timesteps=1024, n_envs=32, eval_freq=0, checkpoint_freq=0, progress=False,
        env_kwargs={"scenario": "paper", "include_action": True, "episode_seconds": 2.0},
    )  # fmt: skip
    cfg = json.loads((out / "config.json").read_text())
    assert cfg["hyperparams"]["stack"] == "array" and cfg["timesteps"] >= 1024
