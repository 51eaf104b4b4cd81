"""Named scenarios, keyword overrides and domain randomisation (shared by the single and vector env).

A scenario is a set of parameter overrides on top of the paper's defaults. The env's keyword
arguments are applied on top of the scenario, each routed to the record that owns the name
(``T`` -> :class:`RiserParams`, ``U_bar`` -> :class:`LoadParams`, ``rho`` -> :class:`ActuatorParams`,
``cfl_safety`` -> :class:`NumericsParams`, ``x_scale`` -> :class:`TaskSettings`, ...).
"""

from __future__ import annotations

import difflib
import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from riser_gym.info import INFO_LEVELS
from riser_gym.initial import INITIAL_SHAPES
from riser_gym.params import (
    ActuatorParams,
    FaultSchedule,
    InvalidArgument,
    LoadParams,
    NumericsParams,
    RiserParams,
    bounded,
    check_number,
    choice,
    numeric_fields,
    record_fields,
    triple,
)
from riser_gym.presets import CURRENT_CASES, REALISTIC_EPISODE_SECONDS, realistic
from riser_gym.simulator import TaskSettings

__all__ = ["SCENARIOS", "Scenario", "EnvConfig", "build_config", "sample_episode", "DEFAULT_RANDOMIZATION"]

#: episode length [s] of a scenario that sets none (the paper's 200 s)
DEFAULT_EPISODE_SECONDS = 200.0


@dataclass(frozen=True)
class Scenario:
    """A named preset: a description and overrides by parameter name."""

    name: str
    description: str
    overrides: dict = field(default_factory=dict)
    #: env options the scenario sets unless the caller gives them (``episode_seconds``,
    #: ``initial_shape``, ``initial_amplitude``)
    env_options: dict = field(default_factory=dict)


_NO_FAULT = dict(u_h=1.0, u_f=0.0, u_h_schedule=FaultSchedule.never(), u_f_schedule=FaultSchedule.never())

SCENARIOS: dict[str, Scenario] = {
    s.name: s
    for s in [
        Scenario(
            "paper",
            "The paper's Section IV: current, vortex shedding and vessel disturbances; "
            "u_h = 0.7 and u_f = 100 N from t = 0; quantizer rho = 0.6, u_min = 2e3 N; u_M = 2e6 N; "
            "sign of omega drawn at reset (unknown control direction).",
            dict(omega=None),
        ),
        Scenario(
            "nominal",
            "Paper loads, quantizer and saturation; no faults; omega = +1.",
            dict(_NO_FAULT, omega=(1.0, 1.0, 1.0)),
        ),
        Scenario(
            "free",
            "No loads, no faults, no saturation, no quantizer, omega = +1 (for verification); "
            "action_scale = 2e6 N.",
            dict(
                _NO_FAULT,
                omega=(1.0, 1.0, 1.0),
                u_M=math.inf,
                quantize=False,
                distributed=False,
                vessel=False,
                action_scale=2.0e6,
            ),
        ),
        Scenario(
            "sign_flip",
            "Paper, with omega = +1 reversing to -1 at t = 100 s (an aging amplifier).",
            dict(omega=(1.0, 1.0, 1.0), omega_flip_time=100.0),
        ),
        Scenario(
            "intermittent_fault",
            "Paper, but the loss of effectiveness (u_h = 0.3) switches on and "
            "off: on for 10 s in every 20 s (the paper's open problem, Remark 5).",
            dict(omega=None, u_h=0.3, u_h_schedule=FaultSchedule.intermittent(period=20.0, on_time=10.0)),
        ),
        Scenario(
            "stuck_actuator",
            "Paper, with the f-direction actuator stuck (u_h = 0: only the 100 N bias passes) from t = 50 s.",
            dict(
                omega=None,
                u_h=(0.0, 0.7, 0.7),
                u_h_schedule=(FaultSchedule.onset(50.0), FaultSchedule.always(), FaultSchedule.always()),
            ),
        ),
        Scenario(
            "coarse_quantizer",
            "Paper, with a coarse quantizer: rho = 0.2 (delta = 0.67), u_min = 2e4 N.",
            dict(omega=None, rho=0.2, u_min=2.0e4),
        ),
        Scenario(
            "tight_saturation",
            "Paper, with u_M = 3e5 N per direction (action_scale follows u_M).",
            dict(omega=None, u_M=3.0e5),
        ),
        Scenario(
            "strong_current",
            "Paper, with a 3 m/s mean current (2.25x the drag) and U' = 0.5 m/s.",
            dict(omega=None, U_bar=3.0, U_amp=0.5),
        ),
    ]
}


#: plant modifiers: ``scenario="<name>~<modifier>[~<modifier>...]"`` applies each modifier's
#: overrides, in order, on top of the scenario's (the env's keyword arguments still come last)
MODIFIERS: dict[str, Scenario] = {
    s.name: s
    for s in [
        Scenario("exact", "Geometrically exact stretch energy (strain='exact').", dict(strain="exact")),
        Scenario(
            "morison",
            "Morison drag on the current's velocity relative to the riser, with added mass (hydro='morison').",
            dict(hydro="morison"),
        ),
        Scenario(
            "realistic",
            "A flooded steel pipe of the paper's diameter (25 mm wall): EA, EI, m, submerged weight and "
            "a depth-varying tension from riser_gym.presets.realistic; Morison loads, the exact "
            "stretch energy, the consistent vortex-shedding phase with a cross-flow lift, station "
            "keeping (DP, 100 s), a start from the static equilibrium and 400 s episodes.",
            realistic(),
            dict(initial_shape="static", episode_seconds=REALISTIC_EPISODE_SECONDS),
        ),
        Scenario(
            "operating",
            "Operating current: uniform 0.8 m/s (+-0.1 m/s) over the depth, heading 30 deg "
            "(riser_gym.presets.CURRENT_CASES).",
            CURRENT_CASES["operating"],
        ),
        Scenario(
            "stress",
            "Stress current: surface-intensified (Loop-Current-like) profile, 1.8 m/s (+-0.2 m/s) at "
            "the surface, heading 30 deg (riser_gym.presets.CURRENT_CASES).",
            CURRENT_CASES["stress"],
        ),
    ]
}
MODIFIER_SEP = "~"
#: the modifier ``~rand``: ``randomize=True`` (the benchmark's randomised suite names are scenarios too)
RANDOM_MODIFIER = "rand"


def split_scenario(scenario) -> tuple[str, list[str]]:
    """(base scenario, modifiers) of ``"<name>~<modifier>..."``; InvalidArgument naming what is
    unknown or repeated."""
    if not isinstance(scenario, str):
        choice("scenario", scenario, sorted(SCENARIOS))
    base, *mods = scenario.split(MODIFIER_SEP)
    try:
        choice("scenario", base, sorted(SCENARIOS))
        for m in mods:
            choice("scenario modifier", m, sorted([*MODIFIERS, RANDOM_MODIFIER]))
    except InvalidArgument as e:
        raise InvalidArgument(f"{e} (in scenario={scenario!r})" if mods else str(e)) from None
    if len(set(mods)) < len(mods):
        raise InvalidArgument(f"scenario={scenario!r} repeats a modifier; allowed: each at most once")
    return base, mods


def _heldout() -> dict:
    """The paper scenario with T or M shifted by +-20 % from the defaults (held-out physics)."""
    r = RiserParams()
    return {
        f"heldout_{name}{sign}20%": dict(scenario="paper", **{name: getattr(r, name) * f})
        for name in ("T", "M")
        for sign, f in (("+", 1.2), ("-", 0.8))
    }


#: the benchmark's suite: name -> env kwargs. The named fault scenarios, held-out physics (no
#: model was trained on them; the baselines keep their nominal design), each named scenario
#: randomised (``<name>~rand``: randomize=True, seeds from :data:`RANDOMIZED_SEED0`), and the
#: model-mismatch plants (:data:`MISMATCH`)
BENCHMARK_SUITE: dict[str, dict] = {
    name: dict(scenario=name)
    for name in (
        "paper",
        "sign_flip",
        "intermittent_fault",
        "stuck_actuator",
        "coarse_quantizer",
        "tight_saturation",
        "strong_current",
    )
}
BENCHMARK_SUITE.update(_heldout())
RANDOMIZED = MODIFIER_SEP + RANDOM_MODIFIER
#: first seed of the randomised suite, disjoint from every tuning (100-105), training (seed + step
#: < 5e6), training-eval (10000 + seed) and sign-estimator (10000-13063) seed
RANDOMIZED_SEED0 = 100_000_000
BENCHMARK_SUITE.update(
    {
        f"{k}{RANDOMIZED}": dict(v, randomize=True)
        for k, v in list(BENCHMARK_SUITE.items())
        if not k.startswith("heldout")
    }
)  # held-out physics: randomize already draws T, M
#: model mismatch: the paper scenario on plants beyond the paper's model (no controller was designed
#: or trained on them; the baselines keep their nominal design)
MISMATCH = (
    "paper~exact",
    "paper~morison",
    "paper~exact~morison",
    "paper~realistic",
    "sign_flip~exact~morison",
)
BENCHMARK_SUITE.update({name: dict(scenario=name) for name in MISMATCH})
#: the deepwater task (issue 34): the realistic riser, station kept by its DP loop, under the
#: operating and the stress current, with the paper's actuator chain (``nominal``: no faults,
#: omega = +1) and with the paper's faults and unknown direction (``paper``); each episode runs the
#: scenario's own 400 s from the static start and ends on an engineering limit. The score's
#: reference there, ZeroControl, is station keeping only. (``paper~realistic``, the paper's own
#: 2.83 m/s current on this riser, stays in :data:`MISMATCH`: beyond what this riser bears.)
REALISTIC_TASK = (
    "nominal~realistic~operating",
    "nominal~realistic~stress",
    "paper~realistic~operating",
    "paper~realistic~stress",
)
BENCHMARK_SUITE.update({name: dict(scenario=name) for name in REALISTIC_TASK})


def is_randomized(scenario: str) -> bool:
    return scenario.endswith(RANDOMIZED)


def scenario_options(scenario: str) -> dict:
    """The env options (``episode_seconds``, ``initial_shape``, ...) that a scenario and its
    modifiers set, the later ones overriding."""
    base, modifiers = split_scenario(scenario)
    own = {}
    for m in [base, *[m for m in modifiers if m != RANDOM_MODIFIER]]:
        own.update((SCENARIOS[m] if m == base else MODIFIERS[m]).env_options)
    return own


#: suite scenarios that keep the benchmark's earlier 200 s although their scenario sets a length:
#: ``paper~realistic`` ends at its first step, and with 400 s its early-end cost (its ``return``)
#: would double, so its rows would no longer be those of earlier runs
SUITE_EPISODE_SECONDS = {"paper~realistic": DEFAULT_EPISODE_SECONDS}


def suite_episode_seconds(scenario: str, seconds: float | None = None) -> float:
    """Episode length [s] of a benchmark suite scenario: ``seconds`` when given (it applies to every
    scenario), else :data:`SUITE_EPISODE_SECONDS`, else the scenario's own (400 s with
    ``~realistic``), else :data:`DEFAULT_EPISODE_SECONDS`."""
    if seconds is not None:
        return float(seconds)
    if scenario in SUITE_EPISODE_SECONDS:
        return float(SUITE_EPISODE_SECONDS[scenario])
    kw = BENCHMARK_SUITE[scenario]
    own = kw.get("episode_seconds", scenario_options(kw["scenario"]).get("episode_seconds"))
    return float(DEFAULT_EPISODE_SECONDS if own is None else own)


def suite_seeds(scenario: str, n: int) -> list[int]:
    """The seeds of ``n`` episodes of a suite scenario: 0..n-1, or RANDOMIZED_SEED0 + i if randomised."""
    return [RANDOMIZED_SEED0 * is_randomized(scenario) + i for i in range(int(n))]


#: relative half-widths of the multiplicative uniform draws used by ``randomize=True``,
#: plus ``fault_delay`` [s]: a uniform delay in [0, fault_delay] added to every fault window.
DEFAULT_RANDOMIZATION = {
    "T": 0.2,
    "M": 0.2,
    "m": 0.1,
    "EA": 0.1,
    "c": 0.5,
    "U_bar": 0.25,
    "Theta_fg_mean": 0.5,
    "Theta_h_mean": 0.5,
    "u_h": 0.2,
    "fault_delay": 20.0,
}

#: longest accepted episode [s]
MAX_EPISODE_SECONDS = 1e7

ENV_OPTIONS = (
    "scenario",
    "n_cells",
    "control_period",
    "episode_seconds",
    "observation",
    "info",
    "render_mode",
    "randomize",
    "initial_shape",
    "initial_amplitude",
    "action_scale",
)


@dataclass(frozen=True)
class EnvConfig:
    """Everything an env needs, resolved from a scenario and keyword overrides."""

    scenario: str
    riser: RiserParams
    loads: LoadParams
    actuators: ActuatorParams
    numerics: NumericsParams
    task: TaskSettings
    episode_seconds: float
    initial_shape: str
    initial_amplitude: Any
    action_scale: Any
    randomize: dict
    info: str = "standard"

    @property
    def max_episode_steps(self) -> int:
        return int(round(self.episode_seconds / self.numerics.control_period))


_OWNERS = [
    (RiserParams, "riser"),
    (LoadParams, "loads"),
    (ActuatorParams, "actuators"),
    (NumericsParams, "numerics"),
    (TaskSettings, "task"),
]


def allowed_names() -> list[str]:
    names = [n for n in ENV_OPTIONS if n not in ("scenario", "render_mode", "observation", "info")]
    for cls, _ in _OWNERS:
        names += record_fields(cls)
    return sorted(set(names) - {"full"})  # "full" is set by observation=


def accepted_keywords() -> list[str]:
    """Every keyword ``gym.make("RiserVessel-v0", ...)`` accepts (env options and parameters)."""
    return sorted(set(allowed_names()) | set(ENV_OPTIONS))


def build_config(
    scenario: str = "paper",
    *,
    observation: str = "boundary",
    info: str = "standard",
    episode_seconds: float | None = None,
    initial_shape: str | None = None,
    initial_amplitude=None,
    randomize=False,
    action_scale=None,
    **overrides,
) -> EnvConfig:
    """Resolve a scenario plus keyword overrides into validated records (ValueError on bad input).

    ``episode_seconds``, ``initial_shape`` and ``initial_amplitude`` left None take the scenario's
    (its modifiers') value, else 200 s, ``"paper"`` and 4 m."""
    base, modifiers = split_scenario(scenario)
    own = scenario_options(scenario)
    episode_seconds = (
        own.get("episode_seconds", DEFAULT_EPISODE_SECONDS) if episode_seconds is None else episode_seconds
    )
    initial_shape = own.get("initial_shape", "paper") if initial_shape is None else initial_shape
    initial_amplitude = own.get("initial_amplitude", 4.0) if initial_amplitude is None else initial_amplitude
    choice("observation", observation, ["boundary", "full"])
    choice("info", info, list(INFO_LEVELS))
    choice("initial_shape", initial_shape, list(INITIAL_SHAPES))
    amp = triple("initial_amplitude", initial_amplitude, lambda n, v: bounded(n, v, -1e6, 1e6, unit="m"))
    episode_seconds = bounded(
        "episode_seconds", episode_seconds, 0.0, MAX_EPISODE_SECONDS, lo_open=True, unit="s"
    )
    if RANDOM_MODIFIER in modifiers:
        modifiers.remove(RANDOM_MODIFIER)
        randomize = randomize or True  # a dict of ranges given as well stays
    merged = dict(SCENARIOS[base].overrides)
    for m in modifiers:
        merged.update(MODIFIERS[m].overrides)
    merged.update(overrides)
    if action_scale is None:
        action_scale = merged.pop("action_scale", None)
    else:
        merged.pop("action_scale", None)
    unknown = sorted(set(merged) - set(allowed_names()))
    if unknown:
        names = accepted_keywords()
        hints = {u: difflib.get_close_matches(u, names, n=1) for u in unknown}
        hint = "; ".join(f"did you mean {h[0]!r} for {u!r}?" for u, h in hints.items() if h)
        raise InvalidArgument(
            f"unknown parameter(s) {unknown}" + (f" ({hint})" if hint else "") + f"; allowed: {names}"
        )
    parts = {}
    for cls, key in _OWNERS:
        names = set(record_fields(cls))
        kw = {k: v for k, v in merged.items() if k in names}
        if cls is TaskSettings:
            kw["full"] = observation == "full"
        parts[key] = cls.make(**kw)
    if action_scale is None:
        action_scale = parts["actuators"].u_M
    scale = triple(
        "action_scale",
        action_scale,
        lambda n, v: check_number(
            n, v, "a real number in (0, 1e12] N (give it explicitly when u_M is inf)", lambda x: 0 < x <= 1e12
        ),
    )
    bound = parts["numerics"].divergence_bound
    if (
        initial_shape != "rest" and max(abs(a) for a in amp) >= bound
    ):  # beyond max_displacement: unsafe at step 1
        raise InvalidArgument(
            f"initial_amplitude={initial_amplitude!r} is invalid; allowed: |value| < "
            f"divergence_bound={bound:g} m"
        )
    rand = _randomization(randomize)
    _check_bottom_tension(parts["riser"], rand)
    cfg = EnvConfig(
        scenario=scenario,
        episode_seconds=episode_seconds,
        initial_shape=initial_shape,
        initial_amplitude=amp,
        action_scale=scale,
        randomize=rand,
        info=info,
        **parts,
    )
    if cfg.max_episode_steps < 1:
        raise InvalidArgument(
            f"episode_seconds={episode_seconds} is invalid; allowed: at least one control "
            f"period ({parts['numerics'].control_period} s)"
        )
    return cfg


def _randomization(randomize) -> dict:
    if randomize is False or randomize is None:
        return {}
    if randomize is True:
        return dict(DEFAULT_RANDOMIZATION)
    if isinstance(randomize, (bool, np.bool_)):
        return dict(DEFAULT_RANDOMIZATION) if randomize else {}
    if not isinstance(randomize, dict):
        raise InvalidArgument(
            f"randomize={randomize!r} is invalid; allowed: False, True or a dict name -> relative range"
        )
    allowed = (
        set(numeric_fields(RiserParams)) | set(numeric_fields(LoadParams)) | {"u_h", "u_f", "fault_delay"}
    )
    for k, v in randomize.items():
        if k not in allowed:
            raise InvalidArgument(f"randomize key {k!r} is unknown; allowed: {sorted(allowed)}")
        if k == "fault_delay":
            bounded(f"randomize[{k!r}]", v, 0.0, 1e6, unit="s")
        else:
            bounded(f"randomize[{k!r}]", v, 0.0, 1.0, hi_open=True)
    return {k: float(v) for k, v in randomize.items()}


def _check_bottom_tension(riser: RiserParams, rand: dict) -> None:
    """InvalidArgument if a draw of ``randomize`` could make the bottom tension T - w_s l <= 0."""
    if riser.w_s == 0.0 or not rand:
        return
    lo = riser.T * (1 - rand.get("T", 0.0))
    hi = riser.w_s * (1 + rand.get("w_s", 0.0)) * riser.l * (1 + rand.get("l", 0.0))
    if not lo > hi:
        raise InvalidArgument(
            f"randomize={rand!r} is invalid with T={riser.T:g}, w_s={riser.w_s:g}, l={riser.l:g}: the "
            f"lowest T ({lo:g} N) is not above the largest submerged weight w_s l ({hi:g} N); allowed: "
            "ranges that keep the bottom tension T - w_s l > 0"
        )


def _delay(s: FaultSchedule, dt: float) -> FaultSchedule:
    return FaultSchedule(
        windows=tuple((a + dt, b + dt) for a, b in s.windows),
        period=s.period,
        on_time=s.on_time,
        start=s.start + dt,
    )


def sample_episode(cfg: EnvConfig, rng: np.random.Generator):
    """Draw one episode's (riser, loads, actuators, omega) from ``rng`` (the env's np_random)."""
    riser, loads, act = cfg.riser, cfg.loads, cfg.actuators
    r = cfg.randomize
    if r:

        def draw(obj, names):
            kw = {}
            for n in names:
                if n in r:
                    val = getattr(obj, n)
                    f = 1.0 + rng.uniform(-r[n], r[n], size=np.shape(val))
                    kw[n] = tuple(np.asarray(val) * f) if np.ndim(val) else float(val * f)
            return obj.replace(**kw) if kw else obj

        riser = draw(riser, numeric_fields(RiserParams))
        loads = draw(loads, numeric_fields(LoadParams))
        kw = {}
        if "u_h" in r:
            kw["u_h"] = tuple(np.clip(np.asarray(act.u_h) * (1 + rng.uniform(-r["u_h"], r["u_h"], 3)), 0, 1))
        if "u_f" in r:
            kw["u_f"] = tuple(np.asarray(act.u_f) * (1 + rng.uniform(-r["u_f"], r["u_f"], 3)))
        if r.get("fault_delay", 0) > 0:
            dt = float(rng.uniform(0.0, r["fault_delay"]))
            kw["u_h_schedule"] = tuple(_delay(s, dt) for s in act.u_h_schedule)
            kw["u_f_schedule"] = tuple(_delay(s, dt) for s in act.u_f_schedule)
        if kw:
            act = act.replace(**kw)
    if act.omega is None and act.omega_negative_prob == 0.5:
        omega = tuple(float(s) for s in rng.choice([-1.0, 1.0], size=3))
    elif act.omega is None:
        omega = tuple(float(s) for s in np.where(rng.random(3) < act.omega_negative_prob, -1.0, 1.0))
    else:
        omega = act.omega
    return riser, loads, act, omega


def scenario_table() -> str:
    """Markdown table of the scenarios (for the README)."""
    rows = ["| scenario | what changes |", "|---|---|"]
    rows += [f"| `{s.name}` | {s.description} |" for s in SCENARIOS.values()]
    return "\n".join(rows)
