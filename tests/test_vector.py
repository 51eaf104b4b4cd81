"""The batched env: same kernel, equivalence with the single env, autoreset, infos."""

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.vector import AutoresetMode

import riser_gym  # noqa: F401
from riser_gym.vector import RiserVesselVectorEnv

KW = dict(scenario="paper", randomize=True, episode_seconds=3.0)


def test_make_vec_uses_vector_entry_point():
    venv = gym.make_vec("RiserVessel-v0", num_envs=4)
    assert isinstance(venv.unwrapped, RiserVesselVectorEnv)
    assert venv.metadata["autoreset_mode"] == AutoresetMode.NEXT_STEP  # Gymnasium's default
    obs, infos = venv.reset(seed=0)
    assert obs.shape == (4, 12) and obs.dtype == np.float32
    assert infos["t"].shape == (4,) and infos["_t"].all()
    assert venv.observation_space.contains(obs)


def test_env_i_equals_single_env_seeded_i_across_autoreset():
    B, seed = 5, 11
    venv = RiserVesselVectorEnv(num_envs=B, autoreset_mode="SAME_STEP", **KW)
    singles = [gym.make("RiserVessel-v0", **KW) for _ in range(B)]
    vobs, _ = venv.reset(seed=seed)
    sobs = [e.reset(seed=seed + i)[0] for i, e in enumerate(singles)]
    np.testing.assert_array_equal(vobs, np.stack(sobs))
    rng = np.random.default_rng(0)
    n_done = 0
    for _step in range(120):  # 50 steps per episode: crosses two autoresets
        a = rng.uniform(-1.2, 1.2, (B, 3)).astype(np.float32)
        vobs, vr, vte, vtr, vinfo = venv.step(a)
        for i, e in enumerate(singles):
            o, r, te, tr, info = e.step(a[i])
            assert vr[i] == r and vte[i] == te and vtr[i] == tr
            assert vinfo["energy"][i] == info["energy"] or te or tr
            if te or tr:
                n_done += 1
                np.testing.assert_array_equal(vinfo["final_obs"][i], o)
                assert vinfo["final_info"]["energy"][i] == info["energy"]
                assert vinfo["_final_obs"][i]
                o, info = e.reset()
                assert vinfo["t"][i] == 0.0
            np.testing.assert_array_equal(vobs[i], o)
    assert n_done == 2 * B


def test_bad_actions_rejected_without_side_effects():
    venv = RiserVesselVectorEnv(num_envs=3)
    venv.reset(seed=0)
    S = venv.sim.S.copy()
    for bad in (np.zeros((2, 3)), np.full((3, 3), np.nan)):
        with pytest.raises(ValueError, match="action"):
            venv.step(bad)
    assert np.array_equal(venv.sim.S, S)


def test_reset_mask_and_seed_list():
    venv = RiserVesselVectorEnv(num_envs=3)
    venv.reset(seed=[1, 2, 3])
    for _ in range(5):
        venv.step(np.zeros((3, 3), np.float32))
    t_before = venv.sim.t.copy()
    venv.reset(options={"reset_mask": np.array([True, False, False])})
    assert venv.sim.t[0] == 0.0 and venv.sim.t[1] == t_before[1]


def test_vector_kwargs_match_single():
    venv = gym.make_vec(
        "RiserVessel-v0", num_envs=2, scenario="free", n_cells=30, observation="full", T=8.11e7
    )
    assert venv.single_observation_space.shape == (12 + 180,)
    assert venv.unwrapped.config.riser.T == 8.11e7
    with pytest.raises(ValueError, match="scenario"):
        RiserVesselVectorEnv(num_envs=2, scenario="bogus")


def test_parallel_kernel_matches_serial_bitwise():
    a = RiserVesselVectorEnv(num_envs=6, **KW)
    b = RiserVesselVectorEnv(num_envs=6, parallel=True, **KW)
    oa, _ = a.reset(seed=3)
    ob, _ = b.reset(seed=3)
    rng = np.random.default_rng(1)
    for _ in range(80):
        act = rng.uniform(-1, 1, (6, 3)).astype(np.float32)
        ra, rb = a.step(act), b.step(act)
        np.testing.assert_array_equal(ra[0], rb[0])
        np.testing.assert_array_equal(ra[1], rb[1])
    assert np.array_equal(a.sim.S, b.sim.S)


@pytest.mark.parametrize("level", ["standard", "full"])
def test_vector_info_keys_and_values_match_single(level):
    venv = RiserVesselVectorEnv(num_envs=2, info=level)
    single = gym.make("RiserVessel-v0", info=level)
    venv.reset(seed=3)
    single.reset(seed=3)
    a = np.array([[0.7, -0.3, 1.0], [0.0, 0.0, 0.0]], np.float32)
    _, _, _, _, vinfo = venv.step(a)
    _, _, _, _, info = single.step(a[0])
    assert {k for k in vinfo if not k.startswith("_")} == set(info)
    for k, val in info.items():
        np.testing.assert_array_equal(vinfo[k][0], val, err_msg=k)


def _episodes(mode, B=3, steps=130, seed=4):
    """Per env, the list of episodes (observations, rewards) under ``mode`` with the same actions
    fed to each env's running episode."""
    venv = RiserVesselVectorEnv(num_envs=B, autoreset_mode=mode, **KW)
    obs, _ = venv.reset(seed=seed)
    eps = [[[obs[i].copy()], []] for i in range(B)]
    out = [[] for _ in range(B)]
    pending = np.zeros(B, bool)
    for _ in range(steps):
        # the action depends on the env, its episode and the step within it, not on the global step
        k = np.array([[len(out[i]), len(eps[i][1])] for i in range(B)], float)
        a = np.sin(0.37 * k[:, 1:] + 1.3 * k[:, :1] + np.arange(3)[None, :] + np.arange(B)[:, None])
        obs, r, te, tr, info = venv.step(a)
        for i in range(B):
            if mode == "NEXT_STEP" and pending[i]:  # this step was the reset
                assert r[i] == 0 and not te[i] and not tr[i]
                eps[i] = [[obs[i].copy()], []]
                continue
            last = info["final_obs"][i] if mode == "SAME_STEP" and (te[i] or tr[i]) else obs[i]
            eps[i][0].append(np.array(last))
            eps[i][1].append(r[i])
            if te[i] or tr[i]:
                out[i].append(eps[i])
                if mode == "SAME_STEP":
                    eps[i] = [[obs[i].copy()], []]
                elif mode == "DISABLED":
                    o, _ = venv.reset(options={"reset_mask": np.arange(B) == i})
                    eps[i] = [[o[i].copy()], []]
        pending = te | tr
    return out


def test_autoreset_modes_give_the_same_episodes():
    ref = _episodes("SAME_STEP")
    assert all(len(e) >= 2 for e in ref)
    for mode in ("NEXT_STEP", "DISABLED"):
        got = _episodes(mode)
        for i in range(len(ref)):
            n = min(len(ref[i]), len(got[i]))
            assert n >= 2
            for (o1, r1), (o2, r2) in zip(ref[i][:n], got[i][:n]):
                np.testing.assert_array_equal(np.stack(o1), np.stack(o2))
                assert r1 == r2


def test_gymnasium_vector_wrappers_run_on_the_batched_env():
    from gymnasium.wrappers.vector import NormalizeObservation, RecordEpisodeStatistics, TransformObservation

    venv = gym.make_vec("RiserVessel-v0", num_envs=4, episode_seconds=0.6)
    venv = TransformObservation(NormalizeObservation(venv), lambda o: np.clip(o, -5, 5))
    venv = RecordEpisodeStatistics(venv)
    obs, _ = venv.reset(seed=0)
    for _ in range(25):
        obs, r, te, tr, info = venv.step(np.zeros((4, 3)))
        assert np.all(np.abs(obs) <= 5)
    assert "episode" in info or venv.episode_count >= 4


def test_bad_autoreset_mode_names_the_allowed_ones():
    with pytest.raises(ValueError, match="autoreset_mode='sometimes' is unknown; allowed: .*NEXT_STEP"):
        RiserVesselVectorEnv(num_envs=2, autoreset_mode="sometimes")
