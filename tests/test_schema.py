"""The layout, observation and info schemas: generated from the records, one source each."""

import dataclasses

import gymnasium as gym
import numpy as np
import pytest

from riser_gym import layout, observation
from riser_gym import testing as rt
from riser_gym.info import FULL_ONLY, KEYS, info_arrays, single_builder
from riser_gym.params import (
    ActuatorParams,
    FaultSchedule,
    LoadParams,
    NumericsParams,
    RiserParams,
    TaskSettings,
)


def test_every_scalar_record_field_has_its_own_column():
    cols = set(layout.P._fields)
    for rec in (RiserParams, LoadParams, NumericsParams, TaskSettings):
        for f in dataclasses.fields(rec):
            assert f.name == "n_cells" or f.name in cols, f"{rec.__name__}.{f.name} has no column"
    idx = (
        list(layout.P)
        + [layout.A.base + k for k in range(3 * layout.A.stride)]
        + [layout.W.base + k for k in range(6 * layout.W.size)]
    )
    assert sorted(idx) == list(range(layout.N_PARAM))  # every column once, nothing else


def test_pack_unpack_round_trip():
    riser = RiserParams(T=8.11e7, c=0.3)
    loads = LoadParams(alpha0=0.4, U_bar=1.5, vessel=False)
    numerics = NumericsParams(n_cells=30, max_substeps=123)
    task = TaskSettings(include_action=True, w_top=2.0)
    act = ActuatorParams(
        u_M=(1e6, 2e6, 3e6),
        rho=0.4,
        u_h=(0.5, 0.6, 0.7),
        u_h_schedule=(
            FaultSchedule.onset(5.0),
            FaultSchedule.intermittent(20.0, 10.0, 3.0),
            FaultSchedule(windows=((1.0, 2.0), (4.0, 6.0))),
        ),
        omega_flip_time=(100.0, float("inf"), 50.0),
    )
    row = np.zeros(layout.N_PARAM)
    layout.pack_params(row, riser, loads, numerics, task, act, (-1.0, 1.0, -1.0), (1e6, 2e6, 3e6), 777)
    back = layout.unpack_params(row, n_cells=30)
    assert back["riser"] == riser and back["loads"] == loads and back["numerics"] == numerics
    assert back["task"] == task and back["episode_steps"] == 777 and back["omega"] == (-1.0, 1.0, -1.0)
    assert back["actuators"] == dataclasses.replace(act, omega=(-1.0, 1.0, -1.0))
    again = np.zeros(layout.N_PARAM)
    layout.pack_params(again, **back)
    assert np.array_equal(row, again)


def test_info_entries_tile_the_block():
    offsets = [getattr(layout.I, n) for n, _ in layout.INFO_FIELDS]
    sizes = [n for _, n in layout.INFO_FIELDS]
    assert offsets == list(np.cumsum([0] + sizes[:-1])) and layout.N_INFO == sum(sizes)
    assert all(n == 1 for _, n in layout.INFO_FIELDS[: layout.N_SCALARS])


def test_observation_schema_matches_the_kernel():
    env = gym.make("RiserVessel-v0", scenario="free", include_action=True, initial_amplitude=(1.0, 2.0, 3.0))
    obs, _ = env.reset(seed=0)
    obs, *_ = env.step(np.array([0.1, -0.2, 0.3], np.float32))
    sim = env.unwrapped.sim
    m = observation.decode(obs, 5.0, 1.0, 1000.0)
    np.testing.assert_allclose(m["displacement"], sim.x[0, :, -1], rtol=1e-6)
    np.testing.assert_allclose(m["velocity"], sim.v[0, :, -1], rtol=1e-5, atol=1e-7)
    np.testing.assert_allclose(m["action"], [0.1, -0.2, 0.3], rtol=1e-6)
    names = observation.names(20, include_action=True)
    assert len(names) == obs.shape[0] and names[observation.boundary_index("slope", "g")] == "slope_g"
    perm = observation.swap_fg(20, full=True, include_action=True)
    assert sorted(perm) == list(range(observation.size(20, True, True)))
    full = observation.names(20, full=True, include_action=True)
    swapped = [full[i] for i in perm]
    assert swapped[observation.boundary_index("velocity", "f")] == "velocity_g"
    assert swapped[full.index("x_f[3]")] == "x_g[3]" and swapped[full.index("action_g")] == "action_f"


@pytest.mark.parametrize("level", ["standard", "full"])
def test_single_and_batched_info_come_from_one_table(level):
    venv = gym.make_vec("RiserVessel-v0", num_envs=2, info=level)
    venv.reset(seed=0)
    venv.step(np.ones((2, 3)))
    block = venv.unwrapped.sim.info
    batched = info_arrays(block, level)
    single, reward, steps = single_builder(level)(block[1])
    assert list(single) == list(batched) == [k.name for k in KEYS if k.level == "standard" or level == "full"]
    for name, v in single.items():
        assert np.array_equal(np.asarray(v), np.asarray(batched[name][1])), name
    assert reward == venv.unwrapped.sim.reward[1] and steps == 1
    assert (level == "full") == set(FULL_ONLY).issubset(single)


@pytest.mark.parametrize(
    "kw",
    [
        dict(),
        dict(scenario="sign_flip", observation="full", n_cells=12),
        dict(scenario="intermittent_fault", randomize=True, include_action=True),
    ],
)
def test_reusable_checks(kw):
    rt.check_all(episode_seconds=3.0, **kw)


def test_reusable_checks_can_fail(monkeypatch):
    """The vector check against single envs with another tension must report the difference."""
    orig = gym.make

    def make(env_id, **kw):
        return orig(env_id, **{**kw, "T": 2.0e8})

    monkeypatch.setattr(rt.gym, "make", make)
    with pytest.raises(AssertionError, match="differ"):
        rt.check_vector_matches_single(episode_seconds=3.0)
