"""The sign-equivariant lift and the learned sign estimator (agents/policy/sign_lift.py)."""

import json

import gymnasium as gym
import numpy as np
import pytest

import riser_gym  # noqa: F401

pytest.importorskip("torch")


@pytest.mark.parametrize("scenario", ["paper", "stuck_actuator", "coarse_quantizer"])
def test_plant_symmetry_in_the_control_direction(scenario):
    """Gain s and command s a give the same riser as gain +1 and command a (bias u_f = 0)."""
    s = np.array([1.0, -1.0, -1.0], np.float32)
    ea = gym.make("RiserVessel-v0", scenario=scenario, omega=(1, 1, 1), u_f=0.0).unwrapped
    eb = gym.make("RiserVessel-v0", scenario=scenario, omega=tuple(s), u_f=0.0).unwrapped
    ea.reset(seed=0)
    eb.reset(seed=0)
    rng = np.random.default_rng(1)
    for _ in range(300):
        a = rng.uniform(-1, 1, 3).astype(np.float32)
        _, ra, *_ = ea.step(a)
        _, rb, *_ = eb.step(s * a)
        assert ra == rb
    assert np.array_equal(ea.sim.x, eb.sim.x) and np.array_equal(ea.sim.v, eb.sim.v)
    # with the paper's bias (100 N, flipped by the gain) the two differ, but only slightly
    ec = gym.make("RiserVessel-v0", scenario=scenario, omega=tuple(s)).unwrapped
    ec.reset(seed=0)
    rng = np.random.default_rng(1)
    for _ in range(300):
        ec.step(s * rng.uniform(-1, 1, 3).astype(np.float32))
    gap = np.abs(ec.sim.x - eb.sim.x).max()
    assert 0 < gap < 0.05


def test_shipped_sign_agent_identifies_the_direction_and_controls():
    from agents.policy.loading import load_agent
    from agents.policy.sign_lift import SignAdaptiveAgent

    agent = load_agent("ppo_sign")
    assert isinstance(agent, SignAdaptiveAgent)
    omega = np.array([-1.0, 1.0, -1.0])
    env = gym.make(
        "RiserVessel-v0", scenario="paper", include_action=True, omega=tuple(omega), episode_seconds=60.0
    )
    obs, _ = env.reset(seed=0)
    agent.reset()
    hits, peak = [], 0.0
    start = True
    for k in range(1000):
        a, _ = agent.predict(obs, episode_start=np.array([start]))
        start = False
        obs, _, term, trunc, info = env.step(a)
        assert not term
        if k >= 50:  # after 3 s of history
            hits.append(agent.last_sign[0] == omega)
        peak = max(peak, abs(info["top"][0]))
    assert np.mean(hits, axis=0).min() > 0.95
    # ZeroControl leaves the top at about 6 m; the lifted policy keeps it well below
    assert peak < 5.0


def test_sign_estimator_training_smoke(tmp_path):
    from agents.policy.loading import load_agent
    from agents.training.sign_estimator import train

    out = train(tmp_path / "sign", iterations=2, n_envs=4, steps=120, epochs=1)
    cfg = json.loads((out / "config.json").read_text())
    assert (out / "estimator.pt").exists() and len(cfg["history"]) == 2 and cfg["base"] == "ppo_known"
    agent = load_agent(out)
    a, _ = agent.predict(np.zeros((2, 15), np.float32))
    assert a.shape == (2, 3) and np.all(np.abs(a) <= 1)


def test_fg_swap_index_maps_the_observation_of_the_swapped_plant():
    from agents.policy.sign_lift import _SWAP_FG

    ea = gym.make("RiserVessel-v0", scenario="paper", include_action=True, omega=(1, 1, 1)).unwrapped
    eb = gym.make("RiserVessel-v0", scenario="paper", include_action=True, omega=(1, 1, 1)).unwrapped
    oa, _ = ea.reset(seed=0)
    ob, _ = eb.reset(seed=0)
    rng = np.random.default_rng(2)
    for _ in range(50):
        a = rng.uniform(-1, 1, 3).astype(np.float32)
        oa, *_ = ea.step(a)
        ob, *_ = eb.step(a[[1, 0, 2]])
    assert sorted(_SWAP_FG) == list(range(15)) and np.array_equal(oa[_SWAP_FG][_SWAP_FG], oa)
    assert np.array_equal(ob, oa[_SWAP_FG])


def test_a_seed_folder_names_its_base_and_estimator_beside_it(tmp_path):
    """``base``/``estimator`` given as ``../<folder>`` resolve beside the agent's own folder, so a
    copied tree of seed folders loads from any working directory."""
    import shutil

    from agents.policy.agent import MODELS_DIR, model_dir
    from agents.policy.sign_lift import SignAdaptiveAgent, resolve_ref

    cfg = json.loads((MODELS_DIR / "sac_sign" / "config.json").read_text())
    for key, copy_name in (("base", "sac_known_seed5"), ("estimator", "ppo_sign_seed5")):
        shutil.copytree(model_dir(resolve_ref(MODELS_DIR / "sac_sign", cfg[key])), tmp_path / copy_name)
    cfg.update(base="../sac_known_seed5", estimator="../ppo_sign_seed5")
    (tmp_path / "sac_sign_seed5").mkdir()
    (tmp_path / "sac_sign_seed5" / "config.json").write_text(json.dumps(cfg))
    copy, shipped = SignAdaptiveAgent(tmp_path / "sac_sign_seed5"), SignAdaptiveAgent("sac_sign")
    assert copy.base.run.resolve() == (tmp_path / "sac_known_seed5").resolve()
    obs = np.random.default_rng(0).normal(size=(4, 15)).astype(np.float32)
    for agent in (copy, shipped):
        agent.reset()
    for _ in range(3):
        assert np.array_equal(copy.predict(obs)[0], shipped.predict(obs)[0])


@pytest.mark.parametrize(
    "name, label", [("sac_sign", "sac_sign"), ("sac_sign_sbx", "sac_sign_sbx"), ("ppo_sign", "ppo_sign")]
)
def test_a_lifted_agent_is_named_by_its_base_algorithm_and_library(name, label):
    """The name evaluate() labels a live agent with: the base's algorithm, "_sign", and the
    learning library where it is not SB3 (the SBX base of sac_sign_sbx)."""
    from agents.policy.sign_lift import SignAdaptiveAgent

    assert SignAdaptiveAgent(name).name == label
