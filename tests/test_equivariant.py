"""agents.policy.equivariant: the policy is sign-equivariant by construction, trains, saves and loads."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

torch = pytest.importorskip("torch")
pytest.importorskip("stable_baselines3")

from gymnasium import spaces  # noqa: E402
from stable_baselines3.common.policies import ActorCriticPolicy  # noqa: E402

from agents.policy.equivariant import SIGNS, SignEquivariantPolicy, flip_index  # noqa: E402
from agents.training.config import CONFIG_DIR  # noqa: E402
from agents.training.train import train  # noqa: E402

FRAME, STACK = 15, 4  # 12 boundary values + the last action, 4 frames
OBS = spaces.Box(-10, 10, (FRAME * STACK,), np.float32)
ACT = spaces.Box(-1, 1, (3,), np.float32)


def _policy(cls, **kw):
    torch.manual_seed(0)
    p = cls(OBS, ACT, lambda _: 1e-3, net_arch=[32, 32], **kw)
    with torch.no_grad():  # a bias-free, zero-output last layer would hide a broken symmetry
        for w in p.parameters():
            w.add_(0.3 * torch.randn_like(w))
    return p


def _flipped(obs, s):
    out = obs.clone()
    for d, ix in enumerate(flip_index(FRAME, STACK)):
        out[:, ix] *= float(s[d])
    return out


def _mean_value(p, obs):
    with torch.no_grad():
        return p.get_distribution(obs).distribution.mean, p.predict_values(obs)


def test_flip_index_is_each_frames_last_action():
    assert flip_index(FRAME, STACK)[1] == [13, 28, 43, 58]
    with pytest.raises(ValueError, match="frame_size=3; allowed: more than the 3 action values"):
        flip_index(3, 2)


def test_the_policy_is_equivariant_and_its_value_invariant_for_every_sign_pattern():
    p = _policy(SignEquivariantPolicy, flip_index=flip_index(FRAME, STACK))
    obs = torch.randn(64, FRAME * STACK)
    mean, value = _mean_value(p, obs)
    assert mean.abs().mean() > 1e-2  # not trivially zero
    for s in SIGNS:
        m, v = _mean_value(p, _flipped(obs, s))
        np.testing.assert_allclose(m.numpy(), (mean * torch.as_tensor(s)).numpy(), atol=1e-6)
        np.testing.assert_allclose(v.numpy(), value.numpy(), atol=1e-6)
    plain = _policy(ActorCriticPolicy)  # the check can fail: the plain MLP has no such symmetry
    m0, _ = _mean_value(plain, obs)
    m1, _ = _mean_value(plain, _flipped(obs, SIGNS[1]))
    assert not np.allclose(m1.numpy(), (m0 * torch.as_tensor(SIGNS[1])).numpy(), atol=1e-3)


def test_with_no_past_action_to_read_the_deterministic_action_is_zero():
    # s.o = o for every s when the action entries are 0, so pi(o) = s pi(o): the symmetry itself
    # forces the mean to 0 there (only the Gaussian's noise leaves that state)
    p = _policy(SignEquivariantPolicy, flip_index=flip_index(FRAME, STACK))
    obs = torch.randn(64, FRAME * STACK)
    for ix in flip_index(FRAME, STACK):
        obs[:, ix] = 0.0
    mean, _ = _mean_value(p, obs)
    assert mean.abs().max() < 1e-6 and _mean_value(_policy(ActorCriticPolicy), obs)[0].abs().mean() > 1e-2


def test_bad_flip_indices_and_gsde_are_refused():
    with pytest.raises(
        ValueError,
        match=r"flip_index=\[\[0\]\] for 3 actions; allowed: 3 actions and 3 non-empty lists of distinct integer",
    ):
        SignEquivariantPolicy(OBS, ACT, lambda _: 1e-3, flip_index=[[0]])
    with pytest.raises(
        ValueError,
        match="flip_index=.*allowed: 3 actions and 3 non-empty lists of distinct integer observation indices in \\[0, 60\\)",
    ):
        SignEquivariantPolicy(OBS, ACT, lambda _: 1e-3, flip_index=[[0], [1], [60]])
    for bad in (
        [[], [], []],
        [[0], [0], [1]],
        [[True], [1], [2]],
        [["13"], [1], [2]],
        [[1.0], [1], [2]],
        "abc",
        None,
    ):
        with pytest.raises(ValueError, match="allowed: 3 actions and 3 non-empty lists of distinct integer"):
            SignEquivariantPolicy(OBS, ACT, lambda _: 1e-3, flip_index=bad)
    with pytest.raises(ValueError, match="use_sde=True; allowed: False"):
        SignEquivariantPolicy(OBS, ACT, lambda _: 1e-3, flip_index=flip_index(FRAME, STACK), use_sde=True)
    two = spaces.Box(-1.0, 1.0, (2,), np.float32)
    with pytest.raises(ValueError, match="for 2 actions; allowed: 3 actions"):
        SignEquivariantPolicy(OBS, two, lambda _: 1e-3, flip_index=[[117], [118]])


SHORT = {"scenario": "paper", "include_action": True, "episode_seconds": 2.0}  # 33 steps


@pytest.fixture(scope="module")
def trained_run(tmp_path_factory):
    """A run of the recipe, 1024 steps of 33-step episodes (read only: copy it to change it)."""
    run = tmp_path_factory.mktemp("equivariant") / "eq"
    train(
        out=run, config=str(CONFIG_DIR / "ppo_equivariant.yml"), timesteps=1024, env_kwargs=SHORT,
        n_envs=2, eval_freq=0, checkpoint_freq=0, progress=False,
    )  # fmt: skip
    return run


def test_the_recipe_trains_keeps_the_action_means_at_zero_and_loads_as_trained(trained_run):
    import agents
    from agents.policy import serialization as ser

    run = trained_run
    cfg = json.loads((run / "config.json").read_text())
    assert cfg["policy"]["policy_class"] == "SignEquivariantPolicy"
    flips = np.array(cfg["policy"]["kwargs"]["flip_index"])
    assert flips.shape == (3, 8) and np.array_equal(flips[:, -1], [117, 118, 119])
    norm = json.loads((run / ser.NORM_FILE).read_text())
    mean = np.array(norm["obs_rms"]["mean"])
    assert np.all(mean[flips.ravel()] == 0.0) and np.count_nonzero(mean) > 0.5 * mean.size
    policy, normalizer = ser.load_policy(run)
    assert isinstance(policy, SignEquivariantPolicy)
    raw = np.random.default_rng(0).normal(size=(16, 120)).astype(np.float32)
    act = policy.predict(normalizer.normalize_obs(raw), deterministic=True)[0]
    for s in SIGNS:  # the saved agent, normalisation included, is equivariant too
        flipped = raw.copy()
        for d, ix in enumerate(flips):
            flipped[:, ix] *= s[d]
        got = policy.predict(normalizer.normalize_obs(flipped), deterministic=True)[0]
        np.testing.assert_allclose(got, act * s, atol=1e-6)
    agent = agents.load(str(run))
    obs, _ = agent.make_env().reset(seed=0)
    assert agent.predict(obs)[0].shape == (3,)
    from agents.policy.loading import load_sb3

    model, venv = load_sb3(str(run))  # the real SB3 model has the same policy class and actions
    assert isinstance(model.policy, SignEquivariantPolicy)
    o = venv.reset()
    np.testing.assert_allclose(
        model.predict(o, deterministic=True)[0], policy.predict(o, deterministic=True)[0]
    )
    venv.close()


def test_the_pinned_mean_survives_copies_and_combined_statistics():
    from stable_baselines3.common.running_mean_std import RunningMeanStd

    from agents.policy.equivariant import ZeroMeanAt

    rms = ZeroMeanAt(RunningMeanStd(shape=(4,)), [1, 3])
    rms.update(np.arange(8.0).reshape(2, 4) + 5.0)
    other = RunningMeanStd(shape=(4,))
    other.update(np.ones((3, 4)))
    rms.combine(other)
    copy = rms.copy()
    copy.update(np.full((2, 4), 9.0))
    for r in (rms, copy):
        assert r.mean[1] == r.mean[3] == 0.0 and r.mean[0] > 0 and r.var[1] > 0


def test_the_recipe_is_refused_without_past_actions_before_the_folder_is_touched(tmp_path):
    run = tmp_path / "eq"
    run.mkdir()
    (run / "keep.txt").write_text("x")
    yml = CONFIG_DIR / "ppo_equivariant.yml"
    sde = tmp_path / "sde.yml"
    sde.write_text(yml.read_text() + "  use_sde: True\n")
    for env_kwargs, config, message in (
        ({**SHORT, "include_action": False}, yml,
         "include_action=False, privileged=False; allowed: include_action=True"),
        ({**SHORT, "omega": (1.0, 1.0, 1.0)}, yml, r"omega=\(1.0, 1.0, 1.0\); allowed: omega unset"),
        (SHORT, sde, "use_sde=True; allowed: False"),
    ):  # fmt: skip
        with pytest.raises(ValueError, match=message):
            train(
                out=run, config=str(config), timesteps=64, env_kwargs=env_kwargs, force=True,
                progress=False,
            )  # fmt: skip
        assert (run / "keep.txt").exists()


def test_a_saved_flip_index_that_does_not_match_the_observation_is_refused_on_load(trained_run, tmp_path):
    import shutil

    from agents.policy import serialization as ser
    from agents.policy.loading import load_sb3

    run = Path(shutil.copytree(trained_run, tmp_path / "eq"))
    path = run / "config.json"
    good = json.loads(path.read_text())
    shifted = json.loads(path.read_text())
    flips = good["policy"]["kwargs"]["flip_index"]
    shifted["policy"]["kwargs"]["flip_index"] = [[i - 1 for i in ix] for ix in flips]
    path.write_text(json.dumps(shifted))
    for load in (ser.load_policy, load_sb3):
        with pytest.raises(
            ValueError,
            match=r"flip_index=\[\[11, .* does not match its observation \(120 values, "
            r"frame_stack=8\); allowed: \[\[12, 27, ",
        ):
            load(run)
    no_actions = json.loads(json.dumps(good))
    no_actions["env_kwargs"]["include_action"] = False
    path.write_text(json.dumps(no_actions))
    with pytest.raises(ValueError, match="include_action=False in its env_kwargs; allowed: include_ac"):
        ser.load_policy(run)
    path.write_text(json.dumps(good))
    policy, _ = ser.load_policy(run)
    assert policy.flip_index == good["policy"]["kwargs"]["flip_index"]
