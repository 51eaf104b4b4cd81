"""agents.studies.seed_spread: joining the shipped agents' benchmark run with the other seeds' run."""

import json

import pytest

pytest.importorskip("stable_baselines3")


def _copy_run(src, dst, edit):
    """A benchmark folder whose results.json is ``src``'s after ``edit(data)``."""
    dst.mkdir()
    d = json.loads((src / "results.json").read_text())
    edit(d)
    (dst / "results.json").write_text(json.dumps(d))
    return dst


@pytest.fixture(scope="module")
def two_runs(tmp_path_factory):
    """A real quick benchmark of zero, ftc, ppo (``main``), and ``seeds``: its zero and ppo
    episodes, ppo's under the name of a seed folder (the same weights, so the same numbers)."""
    from agents.bench.benchmark import benchmark

    tmp = tmp_path_factory.mktemp("spread")
    benchmark(tmp / "main", controllers=("zero", "ftc", "ppo"), quick=True, workers=1, progress=False)

    def as_seed_run(d):
        d["episodes"] = [r for r in d["episodes"] if r["controller"] in ("zero", "ppo")]
        for r in d["episodes"]:
            r["controller"] = "models/ppo_seed7" if r["controller"] == "ppo" else r["controller"]

    _copy_run(tmp / "main", tmp / "seeds", as_seed_run)
    return tmp


def test_join_names_each_training_seed_and_keeps_one_copy_of_the_baselines(two_runs):
    from agents.studies.seed_spread import join

    rows, groups, baselines = join(two_runs / "main", two_runs / "seeds")
    assert groups == {"ppo": ["ppo#0", "ppo#7"]} and baselines == ["zero", "ftc"]
    by = {(r["controller"], r["scenario"]): r for r in rows}
    assert len(rows) == len(by) == 2 * 4  # zero, ftc, ppo#0, ppo#7 on 2 scenarios; zero once
    for sc in {r["scenario"] for r in rows}:  # the same weights on the same episodes
        assert by["ppo#0", sc]["return"] == by["ppo#7", sc]["return"]


def test_spread_markdown_has_every_scenario_and_both_aggregates(two_runs):
    pytest.importorskip("rliable")
    from agents.studies.seed_spread import join, spread_markdown

    md = spread_markdown(*join(two_runs / "main", two_runs / "seeds"))
    assert "| ppo (2 seeds) |" in md and "| paper |" in md
    line = next(ln for ln in md.splitlines() if ln.startswith("| ppo |"))
    iqm_sel, iqm_all = line.split("|")[2:4]
    assert iqm_sel.split()[0] == iqm_all.split()[0]  # identical seeds: the same point estimate


def test_join_refuses_runs_on_other_episodes_or_a_seed_twice(two_runs, tmp_path):
    from agents.studies.seed_spread import join

    with pytest.raises(ValueError, match="ppo#0 is in both"):
        join(two_runs / "main", two_runs / "main")
    _copy_run(two_runs / "seeds", tmp_path / "short", lambda d: d["meta"].update(episode_seconds=20.0))
    with pytest.raises(ValueError, match="episode_seconds: 30.0 in .* but 20.0"):
        join(two_runs / "main", tmp_path / "short")
    _copy_run(two_runs / "seeds", tmp_path / "more", lambda d: d["meta"].update(seeds=2))
    with pytest.raises(ValueError, match="seeds: 2 in .* but 1 in .*; allowed: at most 1"):
        join(two_runs / "main", tmp_path / "more")
    with pytest.raises(ValueError, match="holds no results.json"):
        join(two_runs / "main", tmp_path)

    def nudge(d):  # one ZeroControl episode changed
        next(r for r in d["episodes"] if r["controller"] == "zero")["rms_g"] *= 1.001

    _copy_run(two_runs / "seeds", tmp_path / "edited", nudge)
    with pytest.raises(ValueError, match="zero on .* seed 0: rms_g .* not on the same episodes"):
        join(two_runs / "main", tmp_path / "edited")

    def no_zero(d):
        d["episodes"] = [r for r in d["episodes"] if r["controller"] != "zero"]

    _copy_run(two_runs / "seeds", tmp_path / "nozero", no_zero)
    with pytest.raises(ValueError, match="both runs need the zero controller"):
        join(two_runs / "main", tmp_path / "nozero")
    _copy_run(two_runs / "seeds", tmp_path / "odd", lambda d: d["episodes"][0].update(controller="mystery"))
    with pytest.raises(ValueError, match="'mystery' is neither a baseline"):
        join(two_runs / "main", tmp_path / "odd")
    with pytest.raises(ValueError, match=r"\['ppo'\]: no shipped agent of that name in .*seeds"):
        join(two_runs / "seeds", two_runs / "main")  # the roles swapped: ppo's shipped seed is not first
