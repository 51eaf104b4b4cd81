"""Reusable checks of a RiserVessel-v0 configuration, for this package's tests and for users who
add scenarios, parameters or wrappers (as Jumanji ships its env checks).

Each check raises ``AssertionError`` with what differed and returns nothing on success::

    from riser_gym import testing
    testing.check_all(scenario="sign_flip", n_cells=30)
"""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np

from riser_gym.errors import InvalidArgument

#: hostile keyword values: extremes, bool, str, complex, arrays, huge ints, NaN/inf
HOSTILE_VALUES = [
    0,
    1,
    -1,
    0.5,
    2,
    1e-308,
    -1e-308,
    1e308,
    -1e308,
    1e12,
    1e20,
    math.inf,
    -math.inf,
    math.nan,
    True,
    False,
    "3e8",
    "",
    None,
    1j,
    10**400,
    -(10**400),
    [1, 2],
    [1, 2, 3],
    [[1, 2, 3]],
    np.array([1.0, 2.0]),
    np.float32(7.0),
    np.int64(50),
    np.datetime64(1, "s"),
    (),
    {},
    1000,
    5000,
]
#: actions every env must refuse (InvalidArgument) without changing anything
BAD_ACTIONS = [
    [np.nan, 0, 0],
    [0, np.inf, 0],
    [0, 0],
    [[0, 0, 0]],
    "abc",
    None,
    [1j, 0, 0],
    np.array([1, 0, 0], dtype="datetime64[s]"),
    [10**400, 0, 0],
    [True, False, True],
    {},
    object(),
]


def check_gymnasium_api(**kwargs) -> None:
    """Gymnasium's own ``check_env`` on the unwrapped env."""
    from gymnasium.utils.env_checker import check_env

    check_env(gym.make("RiserVessel-v0", **kwargs).unwrapped, skip_render_check=True)


def check_finite(steps: int = 200, seed: int = 0, **kwargs) -> None:
    """Random and bang-bang actions: every observation, reward and info value is finite."""
    rng = np.random.default_rng(seed)
    env = gym.make("RiserVessel-v0", **kwargs)
    for mode in ("random", "bang"):
        obs, info = env.reset(seed=seed)
        for k in range(steps):
            a = rng.uniform(-1, 1, 3) if mode == "random" else rng.choice([-1.0, 1.0], 3)
            obs, r, te, tr, info = env.step(a.astype(np.float32))
            assert np.all(np.isfinite(obs)) and math.isfinite(r), f"{mode} step {k}: obs or reward not finite"
            for key, v in info.items():
                assert np.all(np.isfinite(np.asarray(v, dtype=float))), (
                    f"{mode} step {k}: info[{key!r}] = {v}"
                )
            if te or tr:
                env.reset()


def check_rejected_actions_change_nothing(seed: int = 0, **kwargs) -> None:
    """Each bad action raises InvalidArgument and leaves the env bitwise as a twin that never saw it."""
    env, twin = gym.make("RiserVessel-v0", **kwargs), gym.make("RiserVessel-v0", **kwargs)
    env.reset(seed=seed)
    twin.reset(seed=seed)
    rng = np.random.default_rng(seed)
    for bad in BAD_ACTIONS:
        a = rng.uniform(-1, 1, 3).astype(np.float32)
        env.step(a)
        twin.step(a)
        try:
            env.step(bad)
        except InvalidArgument:
            pass
        else:
            raise AssertionError(f"action {bad!r} was accepted")
        assert np.array_equal(env.unwrapped.sim.snapshot(0), twin.unwrapped.sim.snapshot(0)), (
            f"the rejected action {bad!r} changed the env"
        )


def check_vector_matches_single(n_envs: int = 3, steps: int = 120, seed: int = 0, **kwargs) -> None:
    """Env i of the batched env reset with ``seed`` behaves bitwise like a single env reset with
    ``seed + i``, across autoresets (``SAME_STEP``, the final observation in the infos)."""
    venv = gym.make_vec("RiserVessel-v0", num_envs=n_envs, autoreset_mode="SAME_STEP", **kwargs)
    singles = [gym.make("RiserVessel-v0", **kwargs) for _ in range(n_envs)]
    vobs, _ = venv.reset(seed=seed)
    sobs = [e.reset(seed=seed + i)[0] for i, e in enumerate(singles)]
    assert np.array_equal(vobs, np.stack(sobs)), "reset observations differ"
    rng = np.random.default_rng(seed)
    for k in range(steps):
        a = rng.uniform(-1.2, 1.2, (n_envs, 3)).astype(np.float32)
        vobs, vr, vte, vtr, vinfo = venv.step(a)
        for i, e in enumerate(singles):
            o, r, te, tr, _ = e.step(a[i])
            assert (vr[i], vte[i], vtr[i]) == (r, te, tr), f"step {k}, env {i}: reward/termination differ"
            if te or tr:
                assert np.array_equal(vinfo["final_obs"][i], o), (
                    f"step {k}, env {i}: final observation differs"
                )
                o, _ = e.reset()
            assert np.array_equal(vobs[i], o), f"step {k}, env {i}: observation differs"


def check_all(**kwargs) -> None:
    """Every check above for the env made with ``kwargs``."""
    check_gymnasium_api(**kwargs)
    check_finite(**kwargs)
    check_rejected_actions_change_nothing(**kwargs)
    check_vector_matches_single(**kwargs)
