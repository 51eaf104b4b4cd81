"""The layer rule (imports run one way), loading without training code, the moved module paths."""

import importlib.util
import subprocess
import sys
import warnings
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent


def _import_graph():
    spec = importlib.util.spec_from_file_location("import_graph", ROOT / "benchmarks" / "import_graph.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_imports_run_one_way_and_form_no_circle():
    ig = _import_graph()
    g = ig.graph(ig.modules())
    assert ig.upward(g) == [] and ig.circles(g) == []
    # the checker sees what it checks: an upward and a circular import are found
    g2 = {k: set(v) for k, v in g.items()}
    g2["riser_gym.env"].add("agents.bench.jobs")
    assert ("riser_gym.env", "agents.bench.jobs") in ig.upward(g2) and ig.circles(g2)


def _modules_after(code: str) -> set[str]:
    out = subprocess.run(
        [sys.executable, "-c", code + "\nimport sys; print(' '.join(sorted(sys.modules)))"],
        capture_output=True, text=True, check=True, cwd=ROOT,
    )  # fmt: skip
    return set(out.stdout.split())


def test_the_env_imports_neither_baselines_nor_agents():
    mods = _modules_after("import gymnasium as gym, riser_gym; gym.make('RiserVessel-v0').reset(seed=0)")
    assert not {m for m in mods if m.split(".")[0] in ("agents", "baselines", "torch")}


@pytest.mark.parametrize("name", ["ppo_sign", "sac_sign_sbx", "ppo_rma"])
def test_loading_a_shipped_agent_imports_no_training_harness_or_study(name):
    pytest.importorskip("torch")
    mods = _modules_after(
        f"import agents; p = agents.load({name!r}); p.predict(p.make_env().reset(seed=0)[0])"
    )
    assert "agents.policy.loading" in mods
    above = {
        m for m in mods if m.startswith(("agents.training", "agents.bench", "agents.studies", "agents.cli"))
    }
    assert not above and "jax" not in mods and "sbx" not in mods


def test_a_moved_module_path_is_the_new_module_with_a_deprecation_warning():
    import agents  # noqa: F401  (installs the alias finder)
    from agents.bench import benchmark

    sys.modules.pop("agents.benchmark", None)
    with warnings.catch_warnings(record=True) as w:
        warnings.simplefilter("always")
        import agents.benchmark as old
    assert old is benchmark
    assert any(
        issubclass(x.category, DeprecationWarning) and "agents.bench.benchmark" in str(x.message) for x in w
    )


def test_riser_gym_evaluate_names_its_new_home():
    import riser_gym

    with pytest.raises(AttributeError, match="agents.evaluate"):
        riser_gym.evaluate  # noqa: B018
