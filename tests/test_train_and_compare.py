"""Your own agent in the table: the README's train-and-compare example (docs/snippets/
train_and_compare.py) runs as written, and agents.evaluate fits or refuses a policy's observation
before the first episode, with distinct labels beside the shipped controllers."""

import runpy
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
pytest.importorskip("stable_baselines3")


def test_train_and_compare_example_runs_and_labels_your_ppo_apart(capsys):
    runpy.run_path(str(ROOT / "docs" / "snippets" / "train_and_compare.py"), run_name="__main__")
    out = capsys.readouterr().out
    assert "| scenario | PPO (yours) | ZeroControl | AdaptiveFTC (tuned) | PPO |" in out
    row = next(ln for ln in out.splitlines() if ln.startswith("| paper |"))
    assert len(row.split("|")) == 7 and "failed" not in row.split("|")[3]  # AdaptiveFTC holds


class Damper:
    """A controller of the 12 boundary values (include_action=False): rejects 15."""

    def __init__(self, plant=None, n=12):
        self.n, self.seen = n, []

    def reset(self):
        pass

    def predict(self, obs, state=None, episode_start=None, deterministic=True):
        obs = np.asarray(obs)
        if obs.shape[-1] != self.n:
            raise ValueError(f"Unexpected observation shape {obs.shape}, please use ({self.n},)")
        self.seen.append(obs.shape)
        return -0.1 * np.tanh(obs[..., 8:11]).astype(np.float32), state


def test_a_twelve_value_policy_is_refused_with_the_fix_then_fitted():
    import agents

    kw = dict(scenarios=["paper"], seeds=1, episode_seconds=3, compare=())
    with pytest.raises(ValueError, match=r"env_kwargs=\{'include_action': False\}") as e:
        agents.evaluate(Damper(), **kw)
    assert "shape" in str(e.value) and "predict failed" in str(e.value)
    d = Damper()
    res = agents.evaluate(d, env_kwargs={"include_action": False}, **kw)
    assert res.episodes[0]["duration"] > 2.9 and {s[-1] for s in d.seen} == {12}  # one or a batch
    d.env_kwargs = {"include_action": False, "scenario": "paper"}  # read from the policy
    res = agents.evaluate(d, **kw)
    assert res.episodes[0]["rms_f"] > 0
    res = agents.evaluate(Damper, env_kwargs={"include_action": False}, **kw)  # a factory
    assert res.episodes[0]["duration"] > 2.9


def test_observation_space_is_read_and_checked_before_any_episode():
    import gymnasium as gym

    import agents

    class Model(Damper):
        def __init__(self, n):
            super().__init__(n=n)
            self.observation_space = gym.spaces.Box(-1, 1, (n,))

    kw = dict(scenarios=["paper"], seeds=1, episode_seconds=3, compare=())
    m = Model(12)  # read: trained without the last action
    agents.evaluate(m, **kw)
    assert {s[-1] for s in m.seen} == {12}
    with pytest.raises(ValueError, match=r"\(120,\).*8 frames of 15: a frame stack") as e:
        agents.evaluate(Model(120), **kw)
    assert "include_action=True" in str(e.value) and "RiserSB3VecEnv" in str(e.value)
    with pytest.raises(ValueError, match="allowed keys"):
        agents.evaluate(Model(12), env_kwargs={"u_M": 1e6}, **kw)
    with pytest.raises(ValueError, match="'boundary'"):
        agents.evaluate(Model(12), env_kwargs={"observation": "full"}, **kw)


def test_a_name_shared_with_a_shipped_controller_is_labelled_yours():
    import agents
    from agents.bench.evaluation import yours

    class Ftc(Damper):
        name = "AdaptiveFTC (tuned)"

    res = agents.evaluate(Ftc(n=15), scenarios=["paper"], seeds=1, episode_seconds=3, compare=("ftc",))
    assert res.controllers == ["AdaptiveFTC (tuned) (yours)", "ftc"]
    assert "| AdaptiveFTC (tuned) (yours) | AdaptiveFTC (tuned) |" in res.markdown
    assert yours("PPO", ["zero"]) == "PPO (yours)" and yours("ppo", []) == "ppo (yours)"
    assert yours("my damper", ["ftc"]) == "my damper"


def test_sb3_given_make_vec_names_the_adapter():
    import gymnasium as gym
    from stable_baselines3 import PPO

    import riser_gym  # noqa: F401

    venv = gym.make_vec("RiserVessel-v0", num_envs=2)
    with pytest.raises(ValueError, match=r"agents\.policy\.vec_env\.RiserSB3VecEnv\(num_envs"):
        PPO("MlpPolicy", venv)
    assert repr(type(venv)) == "<class 'riser_gym.vector.RiserVesselVectorEnv'>"


def test_an_import_path_named_like_a_shipped_controller_gets_its_path(tmp_path, monkeypatch):
    from agents.bench.registry import label

    (tmp_path / "mine35.py").write_text(
        "class P:\n    name = 'PPO'\n    def __init__(self, plant): ...\n    def predict(self, o, **k): ...\n"
    )
    monkeypatch.syspath_prepend(str(tmp_path))
    assert label("mine35:P") == "PPO (mine35:P)" and label("ppo") == "PPO"
