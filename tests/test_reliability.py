"""Hostile inputs: every rejected value is an InvalidArgument naming the parameter and changes
nothing; every accepted value gives finite results in bounded time; the numba cache is used only
from a private folder; the parallel kernel survives fork; the kernel's arrays are bounds-checked."""

import math
import os
import pickle
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import riser_gym
from riser_gym.errors import InvalidArgument
from riser_gym.scenarios import accepted_keywords
from riser_gym.testing import BAD_ACTIONS, HOSTILE_VALUES

ROOT = Path(__file__).resolve().parents[1]

_FAST = settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])


def run_bang_bang(env, steps=20, seed=0):
    rng = np.random.default_rng(seed)
    obs, _ = env.reset(seed=seed)
    assert np.all(np.isfinite(obs))
    for _ in range(steps):
        obs, r, te, tr, info = env.step(rng.choice([-1.0, 1.0], 3).astype(np.float32))
        assert np.all(np.isfinite(obs)) and math.isfinite(r)
        assert all(np.all(np.isfinite(v)) for v in info.values() if isinstance(v, (float, np.ndarray)))
        if te or tr:
            env.reset()


@_FAST
@given(
    st.dictionaries(
        st.sampled_from(accepted_keywords()), st.sampled_from(HOSTILE_VALUES), min_size=1, max_size=2
    )
)
def test_hostile_keywords_rejected_by_name_or_finite(kw):
    kw.setdefault("episode_seconds", 2.0)
    try:
        env = gym.make("RiserVessel-v0", **kw)
    except InvalidArgument as e:  # a ValueError and a TypeError
        assert isinstance(e, ValueError) and isinstance(e, TypeError)
        assert any(k in str(e) for k in kw), str(e)
        return
    run_bang_bang(env)


@pytest.mark.parametrize(
    "kw",
    [
        dict(T=True),
        dict(T="3e8"),
        dict(include_action=-1),
        dict(include_action=1000),
        dict(T=1e308),
        dict(EA=1e308),
        dict(l=1e-308),
        dict(m=1e308),
        dict(rho=1e-308),
        dict(x_scale=1e-300),
        dict(control_period=1e-308),
        dict(episode_seconds=1e308),
        dict(w_top=1e308),
        dict(max_displacement=1e300),
        dict(n_cells=100_000),
        dict(action_scale=[1, 2]),
        dict(info=np.array([1, 2])),
        dict(observation=np.array(["full"])),
        dict(render_mode=np.array([1])),
        dict(initial_amplitude=1e12),
        dict(initial_amplitude=1e8),
        dict(T=1e20),
    ],
)
def test_reported_inputs_are_clear_errors(kw):
    name = next(iter(kw))
    with pytest.raises(InvalidArgument, match=name):
        gym.make("RiserVessel-v0", **kw)


def test_misspelled_keyword_suggests_the_name():
    with pytest.raises(InvalidArgument, match=r"did you mean 'scenario'.*") as e:
        gym.make("RiserVessel-v0", scenaro="paper")
    assert "render_mode" in str(e.value) and "observation" in str(e.value)


@_FAST
@given(
    st.lists(st.tuples(st.floats(-2, 2), st.sampled_from(range(len(BAD_ACTIONS)))), min_size=1, max_size=8)
)
def test_rejected_actions_leave_the_env_like_its_twin(plan):
    env, twin = gym.make("RiserVessel-v0"), gym.make("RiserVessel-v0")
    env.reset(seed=3)
    twin.reset(seed=3)
    for a, k in plan:
        good = np.full(3, a, np.float32)
        o1, r1, *_ = env.step(good)
        o2, r2, *_ = twin.step(good)
        assert np.array_equal(o1, o2) and r1 == r2
        with pytest.raises(InvalidArgument, match="action"):
            env.step(BAD_ACTIONS[k])
        assert np.array_equal(env.unwrapped.sim.snapshot(0), twin.unwrapped.sim.snapshot(0))


def test_bad_seeds_rejected_before_anything_changes():
    env = gym.make("RiserVessel-v0")
    env.reset(seed=0)
    env.step(np.ones(3, np.float32))
    before = env.unwrapped.sim.snapshot(0)
    state = env.unwrapped.np_random.bit_generator.state
    for seed in (1.5, -1, True, "1", [1]):
        with pytest.raises(InvalidArgument, match="seed"):
            env.reset(seed=seed)
    assert np.array_equal(env.unwrapped.sim.snapshot(0), before)
    assert env.unwrapped.np_random.bit_generator.state == state
    venv = gym.make_vec("RiserVessel-v0", num_envs=3)
    venv.reset(seed=0)
    snap = venv.unwrapped.sim.S.copy() if hasattr(venv, "unwrapped") else venv.sim.S.copy()
    for seed in (1.5, [0, 1], [0, 1, 2.5], [0, -1, 2], True):
        with pytest.raises(InvalidArgument, match="seed"):
            venv.reset(seed=seed)
    assert np.array_equal(venv.sim.S, snap)


def test_stiff_plant_refused_at_make_and_randomised_too_stiff_draw_at_reset_changes_nothing():
    with pytest.raises(InvalidArgument, match="max_substeps=2000"):
        gym.make("RiserVessel-v0", EA=1e13, n_cells=1000)
    # accepted at make (nominal), too stiff for some randomised draws at reset
    env = gym.make("RiserVessel-v0", EA=5e12, n_cells=100, max_substeps=1600, randomize={"EA": 0.5})
    failures = 0
    for seed in range(30):
        before = env.unwrapped.sim.snapshot(0)
        try:
            env.reset(seed=seed)
        except InvalidArgument as e:
            failures += 1
            assert "max_substeps" in str(e)
            assert np.array_equal(env.unwrapped.sim.snapshot(0), before)
    assert 0 < failures < 30


def test_runaway_state_is_a_divergence_in_bounded_time():
    """The reported hang: huge forces and a huge divergence bound; every step stays cheap and the
    run ends as a flagged divergence with finite outputs."""
    venv = gym.make_vec(
        "RiserVessel-v0",
        num_envs=4,
        scenario="free",
        action_scale=1e12,
        divergence_bound=1e6,
        max_displacement=1e6,
    )
    venv.reset(seed=0)
    venv.step(np.zeros((4, 3)))  # the first step compiles the kernel: not what is bounded here
    worst, flagged = 0.0, False
    for _ in range(3000):
        t0 = time.perf_counter()
        obs, r, te, tr, info = venv.step(np.ones((4, 3)))
        worst = max(worst, time.perf_counter() - t0)
        assert np.all(np.isfinite(obs)) and np.all(np.isfinite(r))
        if te.any():
            flagged = bool(info["diverged"][te].all())  # NEXT_STEP: the last step's own info
            break
    assert flagged
    assert worst < 2.0  # 4 envs x at most max_substeps substeps of 21 nodes


def test_substep_cap_makes_a_divergence_with_state_rolled_back():
    kw = dict(scenario="free", EA=1e10, initial_shape="rest", action_scale=1e8)
    probe = gym.make("RiserVessel-v0", **kw)
    probe.reset(seed=0)
    env = gym.make("RiserVessel-v0", max_substeps=probe.unwrapped.sim.substeps(), **kw)  # the need at rest
    env.reset(seed=0)
    sim = env.unwrapped.sim
    for _ in range(2000):  # drive until the stretched, stiffer state needs one substep more
        x_before = sim.x[0].copy()
        obs, r, te, tr, info = env.step(np.ones(3, np.float32))
        if te:
            break
    assert te and info["diverged"] and np.all(np.isfinite(obs)) and math.isfinite(r)
    assert np.array_equal(sim.x[0], x_before)


def _step_parallel(q):
    v = gym.make_vec("RiserVessel-v0", num_envs=4, parallel=True)
    v.reset(seed=0)
    obs, *_ = v.step(np.zeros((4, 3)))
    q.put(float(obs.sum()))


def test_parallel_kernel_survives_fork():
    """GNU OpenMP kills a child forked after it ran; the env prefers the fork-safe layer."""
    code = textwrap.dedent(f"""
        import multiprocessing as mp, numpy as np, gymnasium as gym, sys
        sys.path.insert(0, {str(ROOT / "tests")!r})
        import riser_gym, test_reliability as T
        v = gym.make_vec("RiserVessel-v0", num_envs=4, parallel=True)
        v.reset(seed=0)
        ref, *_ = v.step(np.zeros((4, 3)))
        ctx = mp.get_context("fork")
        q = ctx.Queue()
        p = ctx.Process(target=T._step_parallel, args=(q,))
        p.start()
        p.join(120)
        assert p.exitcode == 0, p.exitcode
        assert q.get(timeout=5) == float(ref.sum())
        import numba
        print("layer", numba.threading_layer())
    """)
    env = {k: v for k, v in os.environ.items() if not k.startswith("NUMBA_THREADING")}
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300, env=env)
    assert out.returncode == 0, out.stderr[-2000:]


class _Payload:
    def __init__(self, marker):
        self.marker = marker

    def __reduce__(self):
        return (os.system, (f"touch {self.marker}",))


_ENV_RUN = (
    "import gymnasium as gym, numpy as np, riser_gym; e = gym.make('RiserVessel-v0'); e.reset(seed=0); "
    "e.step(np.zeros(3, np.float32))"
)
_ONE_CALL = (
    "import riser_gym._jit as j; j.ensure_cache(); from riser_gym.actuators import saturate; "
    "saturate(1.0, 2.0)"
)  # loads one cached function


def _run(env, cwd, code=_ENV_RUN):
    return subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, timeout=300, env=env, cwd=cwd
    )


def test_planted_cache_folder_is_not_trusted(tmp_path):
    """A folder at the fallback cache path that another user could write holds index files
    that would run a payload when numba unpickles them; riser_gym must not read them."""
    from riser_gym import _jit

    if _jit.ensure_cache() is None:
        pytest.skip("caching is off in this process: no index file names to plant")
    base = {k: v for k, v in os.environ.items() if k not in ("NUMBA_CACHE_DIR", "RISER_GYM_NO_CACHE")}
    base["PYTHONPATH"] = str(ROOT)  # the subprocesses import this checkout (its cache tag and paths)
    # 1. the file names numba reads, from this process's own (private) cache
    gym.make("RiserVessel-v0").reset(seed=0)
    tagdir = Path(_jit.ensure_cache())
    index = [p.relative_to(tagdir) for p in tagdir.rglob("*.nbi")]
    assert any("saturate" in p.name for p in index)
    # 2. the attacker's folder at the temp-dir fallback, world-writable, payload in every index file
    tmp = tmp_path / "tmp"
    evil = tmp / f"riser_gym_numba_{os.getuid()}" / tagdir.name  # the same tag: same sources and flags
    marker = tmp_path / "PWNED"
    for rel in index:
        (evil / rel).parent.mkdir(parents=True, exist_ok=True)
        (evil / rel).write_bytes(pickle.dumps(_Payload(marker)))
    for p in [evil.parent, *evil.parent.rglob("*")]:
        if p.is_dir():
            p.chmod(0o777)
    blocked = tmp_path / "not_a_dir"
    blocked.write_text("")  # ~/.cache unusable: XDG_CACHE_HOME under a file
    env = {**base, "XDG_CACHE_HOME": str(blocked / "cache"), "TMPDIR": str(tmp)}
    out = _run(env, tmp_path)
    assert out.returncode == 0, out.stderr[-2000:]
    assert not marker.exists()
    assert out.stderr.count("numba caching is off") == 1 and "writable by other users" in out.stderr
    if os.getuid() == 0:  # owned by another user, not group/other-writable: refused as well
        for p in [evil.parent, *evil.parent.rglob("*")]:
            os.chown(p, 65534, 65534)
            if p.is_dir():
                p.chmod(0o755)
        out = _run(env, tmp_path, _ONE_CALL)
        assert out.returncode == 0 and not marker.exists()
        assert "owned by uid 65534" in out.stderr
    # the payload is real: a folder the user explicitly trusts (NUMBA_CACHE_DIR, owned, 0700) runs it
    for p in [evil.parent, evil, *evil.rglob("*")]:  # the whole path: issue #36 checks every component
        os.chown(p, os.getuid(), os.getgid())
        if p.is_dir():
            p.chmod(0o700)
    out = _run({**base, "NUMBA_CACHE_DIR": str(evil)}, tmp_path, _ONE_CALL)
    assert marker.exists(), out.stderr[-2000:]


def test_empty_xdg_cache_home_never_caches_in_the_working_directory(tmp_path):
    base = {k: v for k, v in os.environ.items() if k not in ("NUMBA_CACHE_DIR", "RISER_GYM_NO_CACHE")}
    base["PYTHONPATH"] = str(ROOT)  # the subprocesses import this checkout (its cache tag and paths)
    out = subprocess.run(
        [sys.executable, "-c", "import riser_gym._jit as j; print(j.ensure_cache())"],
        capture_output=True,
        text=True,
        env={**base, "XDG_CACHE_HOME": ""},
        cwd=tmp_path,
        timeout=120,
    )
    assert out.returncode == 0, out.stderr
    d = out.stdout.strip()
    assert d == "None" or (Path(d).is_absolute() and not Path(d).is_relative_to(tmp_path))
    assert not (tmp_path / "riser_gym").exists()


@pytest.mark.slow
def test_env_and_vector_tests_pass_with_numba_bounds_checking():
    """numba does not check bounds by default; rerun the env suites with NUMBA_BOUNDSCHECK=1 (the
    cache tag includes the flag, so this compiles its own checked kernel)."""
    env = {**os.environ, "NUMBA_BOUNDSCHECK": "1"}
    out = subprocess.run(
        [
            sys.executable,
            "-m",
            "pytest",
            "-q",
            "-x",
            "-p",
            "no:cacheprovider",
            str(ROOT / "tests" / "test_env.py"),
            str(ROOT / "tests" / "test_vector.py"),
        ],
        capture_output=True,
        text=True,
        env=env,
        timeout=1200,
        cwd=ROOT,
    )
    assert out.returncode == 0, out.stdout[-3000:] + out.stderr[-2000:]
    assert " passed" in out.stdout


def test_kernel_arrays_sized_by_the_layout():
    sim = riser_gym.Simulator(2, task=riser_gym.TaskSettings(include_action=True, full=True))
    assert sim.obs.shape == (2, 12 + 6 * 20 + 3)
    sim.obs = np.zeros((2, 9), np.float32)
    with pytest.raises(AssertionError, match="obs"):
        sim._check_layout()
