"""agents.seed_spread: joining the shipped agents' benchmark run with the other seeds' run."""

import shutil

import pytest

pytest.importorskip("stable_baselines3")


@pytest.fixture(scope="module")
def two_runs(tmp_path_factory):
    from agents.benchmark import benchmark
    from agents.trained import MODELS_DIR

    tmp = tmp_path_factory.mktemp("spread")
    copy = tmp / "models" / "ppo_seed7"  # the shipped ppo's weights under a seed folder's name
    shutil.copytree(MODELS_DIR / "ppo", copy)
    kw = dict(quick=True, workers=1, progress=False)
    benchmark(tmp / "main", controllers=("zero", "ftc", "ppo"), **kw)
    benchmark(tmp / "seeds", controllers=("zero", str(copy)), **kw)
    return tmp


def test_join_names_each_training_seed_and_keeps_one_copy_of_the_baselines(two_runs):
    from agents.seed_spread import join

    rows, groups, baselines = join(two_runs / "main", two_runs / "seeds")
    assert groups == {"ppo": ["ppo#0", "ppo#7"]} and baselines == ["zero", "ftc"]
    by = {(r["controller"], r["scenario"]): r for r in rows}
    assert len(rows) == len(by) == 2 * 4  # zero, ftc, ppo#0, ppo#7 on 2 scenarios; zero once
    for sc in {r["scenario"] for r in rows}:  # the same weights on the same episodes
        assert by["ppo#0", sc]["return"] == by["ppo#7", sc]["return"]


def test_spread_markdown_has_every_scenario_and_both_aggregates(two_runs):
    pytest.importorskip("rliable")
    from agents.seed_spread import join, spread_markdown

    md = spread_markdown(*join(two_runs / "main", two_runs / "seeds"))
    assert "| ppo (2 seeds) |" in md and "| paper |" in md
    line = next(ln for ln in md.splitlines() if ln.startswith("| ppo |"))
    iqm_sel, iqm_all = line.split("|")[2:4]
    assert iqm_sel.split()[0] == iqm_all.split()[0]  # identical seeds: the same point estimate


def test_join_refuses_runs_on_other_episodes_or_a_seed_twice(two_runs, tmp_path):
    from agents.benchmark import benchmark
    from agents.seed_spread import join

    with pytest.raises(ValueError, match="ppo#0 is in both"):
        join(two_runs / "main", two_runs / "main")
    benchmark(
        tmp_path / "short", controllers=("zero",), quick=True, workers=1, progress=False, episode_seconds=20.0
    )
    with pytest.raises(ValueError, match="episode_seconds: 30.0 in .* but 20.0"):
        join(two_runs / "main", tmp_path / "short")
    with pytest.raises(ValueError, match="holds no results.json"):
        join(two_runs / "main", tmp_path)
