"""agents.studies.multiseed's rules on synthetic learning curves: flattening, time to the reference."""

import json

import numpy as np
import pytest

from agents.studies.multiseed import flattened, kept_groups, seeds_markdown, time_to_reference


def _run(path, steps, scores, times=True):
    path.mkdir()
    (path / "config.json").write_text(json.dumps({"seed": 0, "timesteps": int(steps[-1])}))
    d = {"timesteps": np.asarray(steps), "results": np.asarray(scores, float)[:, None].repeat(2, 1)}
    if times:
        d["train_time_s"] = np.asarray(steps, float) / 1000.0
    np.savez(path / "evaluations.npz", **d)
    return path


def test_a_curve_that_levels_off_is_flat_from_where_it_stays_in_the_band(tmp_path):
    steps = np.arange(1, 11) * 1000
    a = _run(tmp_path / "a", steps, [-9000, -5000, -3000, -2100, -2000, -2050, -1990, -2000, -2010, -2000])
    b = _run(tmp_path / "b", steps, [-9000, -5000, -3000, -1900, -2000, -1950, -2010, -2000, -1990, -2000])
    f = flattened([a, b])
    assert f["steps"] == 4000 and f["train_time_s"] == pytest.approx(4.0)
    assert f["final_level"] == pytest.approx(-2000)


def test_a_curve_still_rising_or_flat_only_at_its_end_is_not_flattened(tmp_path):
    steps = np.arange(1, 11) * 1000
    rising = _run(tmp_path / "r", steps, np.linspace(-9000, -2000, 10))
    assert flattened([rising])["steps"] is None
    late = _run(tmp_path / "l", steps, [-9000] * 7 + [-2000] * 3)  # flat from 8000: after the 7750 cut
    f = flattened([late])
    assert f["final_level"] == pytest.approx(-2000) and f["steps"] is None
    edge = _run(tmp_path / "e", steps, [-9000] * 6 + [-2000] * 4)  # flat from 7000: inside the last 25 %
    assert flattened([edge])["steps"] == 7000
    nan = _run(tmp_path / "n", steps, [-2000] * 5 + [np.nan] + [-2000] * 4)  # a NaN point is off the band
    assert flattened([nan])["steps"] == 7000


def test_only_the_steps_every_run_covers_count(tmp_path):
    a = _run(tmp_path / "a", np.arange(1, 11) * 1000, [-9000] * 4 + [-2000] * 6)
    b = _run(tmp_path / "b", np.arange(5, 11) * 1000, [-2000] * 6)  # starts at 5000
    f = flattened([a, b])
    assert f["steps"] == 5000 and f["steps_covered"] == 10000
    short = _run(tmp_path / "s", [9000, 10000], [-2000, -2000])
    assert flattened([a, short])["final_level"] is None  # 2 common points: too few


def test_runs_without_a_time_column_give_steps_only(tmp_path):
    steps = np.arange(1, 11) * 1000
    old = _run(tmp_path / "o", steps, [-5000] + [-2000] * 9, times=False)
    f = flattened([old])
    assert f["steps"] == 2000 and f["train_time_s"] is None
    t = time_to_reference(old, None)
    assert t["reached"] is None and t["best"] == -2000
    row = {"run": str(old), "seed": 0, "wall_budget_s": "1e4 steps", "timesteps": 1e4, "train_time_s": None,
           "wall_time_s": 12.0, "reference": None, "selection_return": -3000.0, **t}  # fmt: skip
    md = seeds_markdown({"x": {"runs": [row], "selected": str(old), "flattened": f}})
    assert "n/a (evaluations not on fixed episodes)" in md and "12 (wall)" in md
    assert "x: flat from 2e+03 steps (final level -2000" in md


def test_time_to_reference_is_the_first_evaluation_at_or_above_it(tmp_path):
    steps = np.arange(1, 6) * 1000
    r = _run(tmp_path / "t", steps, [-9000, -4000, -3000, -3500, -2500])
    t = time_to_reference(r, -3100)
    assert t["reached"] and t["steps"] == 3000 and t["time_s"] == pytest.approx(3.0)
    assert not time_to_reference(r, -1000)["reached"]


def test_update_keeps_the_other_groups_in_their_order_and_refuses_a_missing_report(tmp_path):
    old = {"a": {"runs": [{"run": "x"}]}, "b": {"runs": [{"run": "y"}]}, "c": {"runs": []}}
    (tmp_path / "seeds.json").write_text(json.dumps(old))
    kept = kept_groups(tmp_path / "seeds.json", {"b": ["z"]})
    assert list(kept) == ["a", "b", "c"]
    assert kept["a"] == old["a"] and kept["b"] == {"runs": []}
    with pytest.raises(ValueError, match="seeds.json does not exist"):
        kept_groups(tmp_path / "nothing" / "seeds.json", {"b": ["z"]})


def test_suite_rows_on_two_processes_equal_those_of_one_in_the_same_order():
    from agents.studies.multiseed import suite_rows

    args = (["zero", "ftc"], ["paper", "tight_saturation"], 1, 3.0)
    one = suite_rows(*args)
    seen = []
    two = suite_rows(*args, progress=seen.append, workers=2)
    assert [(r["scenario"], r["controller"]) for r in one] == [
        ("paper", "zero"), ("paper", "ftc"), ("tight_saturation", "zero"), ("tight_saturation", "ftc")
    ]  # fmt: skip
    assert two == one and sorted(map(str, seen)) == sorted(map(str, one))


def test_a_worker_count_below_one_is_refused_before_anything_runs(tmp_path, capsys):
    from agents.cli import main

    code = main(
        ["multiseed", "--group", f"x={tmp_path / 'run'}", "--out", str(tmp_path / "out"), "--workers", "0"]
    )
    assert code == 2 and "--workers 0; allowed: an integer >= 1" in capsys.readouterr().err
    assert not (tmp_path / "out").exists()


def test_a_students_budget_is_its_teachers_wall_or_step_budget_plus_its_own(tmp_path):
    from agents.studies.multiseed import _budget

    wall, steps = tmp_path / "wall", tmp_path / "steps"
    for path, cfg in (
        (wall, {"wall_budget_s": 300, "timesteps": 4e6}),
        (steps, {"wall_budget_s": None, "target_timesteps": 3e6, "timesteps": 3006464}),
    ):
        path.mkdir()
        (path / "config.json").write_text(json.dumps(cfg))
    student = {"recipe": "teacher_student", "student": {"budget_s": 120}}
    assert _budget({**student, "teacher": str(wall)}) == "300 s + 120 s"
    assert _budget({**student, "teacher": str(steps)}) == "3e+06 steps + 120 s"
    assert (
        _budget({**student, "teacher": str(tmp_path / "gone"), "teacher_train_time_s": 290.5})
        == "290.5 s + 120 s"
    )


def test_an_interrupted_episode_run_keeps_its_finished_episodes_and_resumes_to_the_same_rows(tmp_path):
    from agents.bench.jobs import Job
    from agents.studies.multiseed import episode_rows

    jobs = [Job("zero", "paper", s, 3.0) for s in range(3)] + [Job("ftc", "paper", 0, 3.0)]
    fresh = episode_rows(jobs)
    journal = tmp_path / "episodes.csv"
    seen = []

    def stop_after_two(row):
        seen.append(row)
        if len(seen) == 2:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        episode_rows(jobs, progress=stop_after_two, journal=journal)
    assert len(journal.read_text().splitlines()) == 1 + 2  # header + the finished episodes
    with open(journal, "a") as f:
        f.write("ftc,pap")  # a write cut short by a kill
    ran = []
    resumed = episode_rows(jobs, progress=ran.append, journal=journal)
    assert [(r["controller"], r["seed"]) for r in ran] == [("zero", 2), ("ftc", 0)]
    assert list(map(repr, resumed)) == list(map(repr, fresh))  # the read-back rows bitwise equal
    assert len(journal.read_text().splitlines()) == 1 + 4


def _main_error(argv, capsys):
    from agents.cli import main

    assert main(["multiseed", *argv]) == 2
    return capsys.readouterr().err


def test_a_report_folder_is_kept_unless_resumed_with_its_options_or_forced(tmp_path, capsys):
    out = tmp_path / "out"
    out.mkdir()
    (out / "seeds.json").write_text("{}")
    base = ["--group", "k=agents/models/ppo_known_seed0", "--out", str(out), "--suite-seeds", "1"]
    assert "already holds files; pass --resume" in _main_error(base, capsys)
    assert "run.json does not exist" in _main_error(base + ["--resume"], capsys)
    (out / "run.json").write_text(
        json.dumps({"groups": {"k": ["agents/models/ppo_known_seed0"]}, "suite_seeds": 2,
                    "scenarios": None, "compare": "zero,ftc,ppo_sign", "update": False})
    )  # fmt: skip
    err = _main_error(base + ["--resume"], capsys)
    assert "options differ" in err and "suite_seeds: 2 there, 1 given" in err
    assert "allowed: --force alone" in _main_error(base + ["--force", "--resume"], capsys)
    assert sorted(p.name for p in out.iterdir()) == ["run.json", "seeds.json"]
    assert (out / "seeds.json").read_text() == "{}"


def test_ctrl_c_exits_with_130_and_a_changed_run_or_a_new_run_does_not_take_its_journal(
    tmp_path, capsys, monkeypatch
):
    import shutil

    from agents.cli import main
    from agents.studies import multiseed

    run, out = tmp_path / "run", tmp_path / "out"
    shutil.copytree("agents/models/ppo_known_seed0", run)
    argv = ["--group", f"k={run}", "--out", str(out)]

    def interrupted(*args):
        raise KeyboardInterrupt

    monkeypatch.setattr(multiseed, "_report", interrupted)
    with pytest.raises(SystemExit) as e:
        main(["multiseed", *argv])
    err = capsys.readouterr().err
    assert e.value.code == 130 and "kept 0 finished episodes" in err and "--resume (without --force)" in err
    saved = json.loads((out / "run.json").read_text())
    assert saved["groups"] == [["k", [str(run)]]] and saved["finished"] is False
    assert "holds an unfinished run" in _main_error(argv, capsys)  # a new run would drop the journal
    assert "holds an unfinished run" in _main_error(argv + ["--update"], capsys)
    (run / "normalization.json").write_text((run / "normalization.json").read_text() + " ")
    assert "fingerprints" in _main_error(argv + ["--resume"], capsys)  # the run changed in place
    assert json.loads((out / "run.json").read_text()) == saved


def test_bad_groups_scenarios_and_journals_are_refused_before_anything_runs(tmp_path, capsys):
    from agents.bench.jobs import Job
    from agents.studies.multiseed import episode_rows

    k, out = "agents/models/ppo_known_seed0", str(tmp_path / "out")
    assert "repeat one" in _main_error(["--group", f"a={k}", "--group", f"a={k}", "--out", out], capsys)
    err = _main_error(["--group", f"a={k}", "--group", f"b={k},{k}", "--out", out], capsys)
    assert "repeats a name" in err
    assert "are also --compare controllers" in _main_error(["--group", f"ftc={k}", "--out", out], capsys)
    err = _main_error(["--group", f"a={k}", "--scenarios", "paper,papr", "--out", out], capsys)
    assert "--scenarios 'paper,papr'; allowed: names from" in err
    assert not (tmp_path / "out").exists()
    journal = tmp_path / "episodes.csv"
    episode_rows([Job("zero", "paper", 0, 3.0)], journal=journal)
    with pytest.raises(ValueError, match="of 3.0 s, not 4.0 s"):
        episode_rows([Job("zero", "paper", 0, 4.0)], journal=journal)
    journal.write_text("controller,return\n")
    with pytest.raises(ValueError, match="has the columns controller,return; allowed"):
        episode_rows([Job("zero", "paper", 0, 3.0)], journal=journal)
