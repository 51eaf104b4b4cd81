import math

import pytest

from riser_gym.params import ActuatorParams, FaultSchedule, LoadParams, NumericsParams, RiserParams


@pytest.mark.parametrize("name", ["l", "m", "M", "T", "EI", "EA"])
@pytest.mark.parametrize("bad", [0.0, -1.0, math.nan, math.inf])
def test_nonpositive_physical_parameters_rejected(name, bad):
    with pytest.raises(ValueError, match=rf"{name}=.*allowed"):
        RiserParams(**{name: bad})


def test_damping_may_be_zero_but_not_negative():
    assert RiserParams(c=0.0).c == 0.0
    with pytest.raises(ValueError, match="c=-1"):
        RiserParams(c=-1)


def test_unknown_field_lists_allowed_names():
    with pytest.raises(ValueError, match=r"unknown RiserParams field\(s\) \['Tension'\].*allowed.*'T'"):
        RiserParams.make(Tension=1.0)


def test_replace_validates():
    r = RiserParams().replace(T=8.11e7)
    assert r.T == 8.11e7 and r.l == 1000.0
    with pytest.raises(ValueError, match="M="):
        r.replace(M=-5)


@pytest.mark.parametrize("n", [3, 0, -2, 4.5, True])
def test_too_few_cells(n):
    with pytest.raises(ValueError, match="n_cells"):
        NumericsParams(n_cells=n)


@pytest.mark.parametrize("dt", [0.0, -0.06, math.nan])
def test_control_period_positive(dt):
    with pytest.raises(ValueError, match="control_period"):
        NumericsParams(control_period=dt)


def test_defaults_are_the_papers():
    r, ld, a = RiserParams(), LoadParams(), ActuatorParams()
    assert (r.l, r.m, r.M, r.T, r.EI, r.EA, r.c) == (1000.0, 108.0, 9.6e6, 2.75e8, 1.22e5, 3.92e7, 1.0)
    assert NumericsParams().n_cells == 20 and NumericsParams().control_period == 0.06
    assert ld.rho_s == 1024 and ld.U_bar == 2.0 and ld.Theta_fg_amp == 5e5
    assert a.u_M == (2e6,) * 3 and a.rho == 0.6 and a.u_min == 2e3 and a.u_h == (0.7,) * 3
    assert a.delta == pytest.approx(0.25)


@pytest.mark.parametrize(
    "kw,match",
    [
        (dict(rho=1.0), "rho"),
        (dict(rho=0.0), "rho"),
        (dict(u_min=0.0), "u_min"),
        (dict(u_M=0.0), "u_M"),
        (dict(u_h=1.5), r"u_h\[0\]"),
        (dict(u_h=(1, 1, -0.1)), r"u_h\[2\]"),
        (dict(omega=0.0), "omega"),
        (dict(omega=(1, 0, 1)), r"omega\[1\]"),
        (dict(u_f=math.nan), "u_f"),
    ],
)
def test_actuator_validation(kw, match):
    with pytest.raises(ValueError, match=match):
        ActuatorParams(**kw)


def test_fault_windows_validated():
    with pytest.raises(ValueError, match="overlap"):
        FaultSchedule(windows=((0, 10), (5, 20)))
    with pytest.raises(ValueError, match="invalid"):
        FaultSchedule(windows=((-1, 10),))
    with pytest.raises(ValueError, match="invalid"):
        FaultSchedule(windows=((10, 5),))
    with pytest.raises(ValueError, match="on_time"):
        FaultSchedule.intermittent(period=10.0, on_time=12.0)
    s = FaultSchedule(windows=((20, 30), (0, 10)))
    assert s.windows == ((0.0, 10.0), (20.0, 30.0))
