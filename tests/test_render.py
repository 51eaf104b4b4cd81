"""rgb_array frames, figure reuse, videos and the headless warning of render_mode='human'."""

from __future__ import annotations

import sys
import warnings

import gymnasium as gym
import numpy as np
import pytest

import riser_gym  # noqa: F401
import riser_gym.render as R


def _env(**kw):
    return gym.make("RiserVessel-v0", render_mode="rgb_array", **kw)


def _n_artists(fig):
    return sum(1 for _ in fig.findobj())


def test_frame_shape_dtype_and_changes():
    env = _env()
    env.reset(seed=0)
    a = env.render()
    env.step(np.array([1.0, -1.0, 0.5], np.float32))
    b = env.render()
    for _ in range(5):
        env.step(np.array([1.0, -1.0, 0.5], np.float32))
    c = env.render()
    assert a.dtype == np.uint8 and a.shape == (540, 960, 3) and a.flags.c_contiguous
    assert b.shape == c.shape == a.shape
    assert a.std() > 10
    assert not np.array_equal(a, b) and not np.array_equal(b, c)
    b[:] = 0  # frames are copies: the next one is unaffected
    assert env.render().std() > 10
    env.close()


def test_frames_reuse_one_figure():
    import matplotlib.pyplot as plt

    env = _env(scenario="sign_flip")
    env.reset(seed=0)
    env.render()
    renderer = env.unwrapped._renderer
    fig, n0, figs0 = renderer.fig, _n_artists(renderer.fig), plt.get_fignums()
    rng = np.random.default_rng(0)
    for _ in range(50):
        env.step(rng.uniform(-1, 1, 3).astype(np.float32))
        env.render()
    assert env.unwrapped._renderer is renderer and renderer.fig is fig
    assert _n_artists(fig) == n0
    assert plt.get_fignums() == figs0
    env.reset(seed=1)  # a new episode reuses the figure too
    env.render()
    assert renderer.fig is fig and _n_artists(fig) == n0
    env.close()


def test_limits_follow_the_state():
    lim = R._Limit(0.25)
    assert lim.update(4.0, 0.0) and lim.value == 5.0
    assert not lim.update(4.2, 1.0)
    assert lim.update(20.0, 2.0) and lim.value >= 20.0  # grows at once
    assert not lim.update(1.0, 3.0) and not lim.update(1.0, 7.0)  # shrinks only after 5 s
    assert lim.update(1.0, 8.5) and lim.value == 1.5
    assert not lim.update(np.nan, 9.0) or lim.value == 0.25


def test_vector_env_renders_env_0():
    from riser_gym.vector import RiserVesselVectorEnv

    env = RiserVesselVectorEnv(2, render_mode="rgb_array")
    env.reset(seed=0)
    env.step(np.zeros((2, 3), np.float32))
    img = env.render()
    assert img.dtype == np.uint8 and img.ndim == 3 and img.std() > 10
    env.close()
    assert env._renderer is None


def test_write_video_and_record_episode(tmp_path):
    pytest.importorskip("imageio")
    pytest.importorskip("imageio_ffmpeg")
    import imageio.v2 as iio

    from baselines.controllers import AdaptiveFTC, PlantInfo

    frames = (np.full((64, 96, 3), 20 * k, np.uint8) for k in range(7))  # a generator streams
    path = tmp_path / "sub" / "gen.mp4"
    assert R.write_video(frames, path, fps=10) == 7
    with iio.get_reader(path) as r:
        assert r.count_frames() == 7 and r.get_data(0).shape == (64, 96, 3)
    with pytest.raises(ValueError, match="no frames"):
        R.write_video([], tmp_path / "empty.mp4")

    env = _env()
    policy = AdaptiveFTC(PlantInfo.from_env(env), "tuned")
    out = R.record_episode(env, policy, tmp_path / "ep.mp4", seed=0, every=4, max_steps=22)
    assert out["steps"] == 22 and out["frames"] == 1 + 5 + 1  # reset, every 4th step, the last
    assert (tmp_path / "ep.mp4").stat().st_size > 1000
    with iio.get_reader(tmp_path / "ep.mp4") as r:
        assert r.count_frames() == out["frames"]
        assert r.get_data(0).shape == (540, 960, 3)
    # a plain callable works as a policy; the env must render rgb arrays
    out = R.record_episode(
        env, lambda obs: np.zeros(3, np.float32), tmp_path / "zero.mp4", every=10, max_steps=10
    )
    assert out["frames"] == 2
    env.close()
    with pytest.raises(ValueError, match="rgb_array"):
        R.record_episode(gym.make("RiserVessel-v0"), policy, tmp_path / "x.mp4")


def test_missing_video_extra_names_the_install(monkeypatch):
    monkeypatch.setitem(sys.modules, "imageio_ffmpeg", None)  # import fails
    with pytest.raises(ImportError, match=r'pip install -e "\.\[video\]"'):
        R.write_video([np.zeros((4, 4, 3), np.uint8)], "unused.mp4")


def test_human_mode_headless_warns_once(monkeypatch):
    monkeypatch.setattr(R, "_HUMAN_WARNED", False)
    monkeypatch.setattr(sys, "platform", "linux")
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    assert "DISPLAY" in R.headless_reason()
    env = gym.make("RiserVessel-v0", render_mode="human")
    env.reset(seed=0)
    with pytest.warns(UserWarning, match="rgb_array.*write_video"):
        env.step(np.zeros(3, np.float32))  # human mode renders at each step
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        env.step(np.zeros(3, np.float32))
        assert env.render() is None
    env.close()


def test_non_interactive_backend_is_headless(monkeypatch):
    import matplotlib

    monkeypatch.setenv("DISPLAY", ":0")
    monkeypatch.setattr(matplotlib, "get_backend", lambda *a, **k: "agg")
    assert "non-interactive" in R.headless_reason()
