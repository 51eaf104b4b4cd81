import subprocess
import sys


def run(*args):
    return subprocess.run([sys.executable, "-m", "agents.cli", *args], capture_output=True, text=True)


def test_simulate_prints_summary_and_writes_figure(tmp_path):
    fig = tmp_path / "sim.png"
    r = run("simulate", "--scenario", "paper", "--controller", "ftc", "--seconds", "20", "--out", str(fig))
    assert r.returncode == 0, r.stderr
    assert "RMS over riser" in r.stdout and "quantizer events" in r.stdout
    assert fig.stat().st_size > 10_000
    r = run("simulate", "--scenario", "sign_flip", "--seconds", "1.2", "--out", "")
    assert r.returncode == 0, r.stderr
    assert "omega +1 → −1 at 100 s," in r.stdout  # the reversal of the scenario, not omega at reset only


def test_bad_scenario_is_a_clear_error():
    r = run("simulate", "--scenario", "nope", "--out", "")
    assert r.returncode == 2 and "scenario='nope' is unknown" in r.stderr and "sign_flip" in r.stderr
    r = run("simulate", "--scenario", "paper~morrison", "--out", "")
    assert r.returncode == 2 and "did you mean 'morison'" in r.stderr


def _one_line_error(r):
    lines = [ln for ln in r.stderr.splitlines() if ln.strip()]
    return r.returncode == 2 and len(lines) == 1 and lines[0].startswith("riser-gym: error:") and not r.stdout


def test_unknown_controller_lists_every_kind_before_any_work(tmp_path):
    r = run("simulate", "--controller", "nussbaum", "--out", "")
    assert _one_line_error(r)
    for name in ("ftc", "ppo_sign", "module:attr", "./run"):
        assert name in r.stderr
    out = tmp_path / "b"
    r = run("benchmark", "--controllers", "zero,nussbaum", "--out", str(out), "--no-progress")
    assert _one_line_error(r) and "nussbaum" in r.stderr and not (out / "episodes.csv").exists()


def test_simulate_output_paths_checked_before_the_episode(tmp_path):
    for out, match in (
        (str(tmp_path), "is a folder"),
        (str(tmp_path / "missing" / "x.png"), "does not exist"),
        (str(tmp_path / "x.txt"), "figure suffix"),
    ):
        r = run("simulate", "--seconds", "1", "--out", out)
        assert _one_line_error(r) and match in r.stderr and "RMS" not in r.stdout
    r = run("simulate", "--seconds", "1", "--out", "", "--set", "T")
    assert _one_line_error(r) and "key=value" in r.stderr
    for key, option in (("scenario=sign_flip", "--scenario"), ("episode_seconds=10", "--seconds")):
        r = run("simulate", "--controller", "zero", "--seconds", "1", "--out", "", "--set", key)
        assert _one_line_error(r) and f"allowed: {option}" in r.stderr, r.stderr


def test_a_misspelt_long_option_is_refused_not_read_as_another(tmp_path):
    """argparse would read --resum as --resume and --seed as --seeds; every parser refuses that."""
    from agents.cli import build_parser

    p = build_parser()
    sub = next(a for a in p._actions if a.dest == "cmd")
    assert not p.allow_abbrev and not any(c.allow_abbrev for c in sub.choices.values())
    out = tmp_path / "t.json"
    r = run("tune", "--resum", "--out", str(out))
    assert r.returncode == 2 and "unrecognized arguments: --resum" in r.stderr
    assert not out.exists() and not (tmp_path / "t.json.episodes.jsonl").exists()
    r = run("benchmark", "--seed", "1", "--out", str(tmp_path / "b"), "--no-progress")
    assert r.returncode == 2 and "--seed" in r.stderr and not (tmp_path / "b").exists()


def test_every_option_has_help_with_its_default():
    from agents.cli import build_parser

    p = build_parser()
    sub = next(a for a in p._actions if a.dest == "cmd")
    for name, cmd in sub.choices.items():
        for action in cmd._actions:
            if action.dest == "help":
                continue
            assert action.help, f"{name} {action.option_strings} has no help"
            text = cmd.formatter_class(prog="x")._get_help_string(action)
            if action.default not in (None, False):
                assert "default" in text, f"{name} {action.option_strings}: default not shown"
    text = p.format_help() + "".join(c.format_help() for c in sub.choices.values())
    assert "``" not in text and ":func:" not in text  # no raw reST
    assert "heldout_T+20%" in sub.choices["benchmark"].format_help()


def test_simulate_writes_a_video(tmp_path):
    import pytest

    pytest.importorskip("imageio_ffmpeg")
    video = tmp_path / "ep.mp4"
    r = run("simulate", "--seconds", "1.2", "--out", "", "--video", str(video), "--video-every", "1")
    assert r.returncode == 0, r.stderr
    assert video.stat().st_size > 1000 and "video" in r.stdout


def test_figures_written(tmp_path):
    from baselines.figures import paper_figures

    paths = paper_figures(tmp_path)
    assert len(paths) == 12 and all(p.stat().st_size > 10_000 for p in paths)


def test_file_path_controller_and_missing_resume_folder_are_one_line_errors(tmp_path):
    r = run("simulate", "--controller", "docs/snippets/byo_controller.py:make_policy", "--out", "")
    assert _one_line_error(r) and "'docs.snippets.byo_controller:make_policy'" in r.stderr
    r = run("train", "--resume", str(tmp_path / "missing"), "--no-progress")
    assert _one_line_error(r) and "does not exist" in r.stderr


def test_train_algorithms_of_the_cli_are_those_of_agents_train():
    from agents.cli.common import TRAIN_ALGOS
    from agents.policy.config import ALGOS

    assert sorted(TRAIN_ALGOS) == sorted(ALGOS)


def test_distill_is_a_cli_command(tmp_path):
    missing = str(tmp_path / "no_teacher")
    r = run("distill", "--teacher", missing, "--out", str(tmp_path / "s"))
    assert _one_line_error(r) and "no_teacher" in r.stderr and "is missing" in r.stderr, r.stderr
    assert not (tmp_path / "s").exists()


def test_misspelt_controller_gets_a_did_you_mean():
    r = run("simulate", "--controller", "ppo_sgn", "--out", "")
    assert _one_line_error(r) and "did you mean 'ppo_sign'?" in r.stderr
    r = run("benchmark", "--controllers", "zero,ppo_sgn", "--no-progress")
    assert _one_line_error(r) and "did you mean 'ppo_sign'?" in r.stderr


def test_a_used_out_folder_suggests_a_new_one(tmp_path):
    (tmp_path / "notes.txt").write_text("earlier results\n")
    r = run("benchmark", "--quick", "--controllers", "zero", "--out", str(tmp_path), "--no-progress")
    assert _one_line_error(r) and "already holds files" in r.stderr
    assert "--resume" in r.stderr and "--force" in r.stderr and "--out NEWDIR" in r.stderr
    assert (tmp_path / "notes.txt").read_text() == "earlier results\n"  # nothing touched


def test_help_lines_fit_100_characters_on_any_terminal():
    """Every verb's --help (its description too, which argparse prints as written) in lines of at
    most 100 characters, even on a 250-column terminal."""
    import os

    from agents.cli import VERBS

    env = dict(os.environ, COLUMNS="250")
    for verb in ("", *VERBS):
        args = [sys.executable, "-m", "agents.cli", *([verb] if verb else []), "--help"]
        r = subprocess.run(args, capture_output=True, text=True, env=env)
        assert r.returncode == 0, r.stderr
        long = [ln for ln in r.stdout.splitlines() if len(ln) > 100]
        assert not long, f"riser-gym {verb} --help: {long}"
    r = subprocess.run(
        [sys.executable, "-m", "agents.cli", "train", "--help"], capture_output=True, text=True
    )
    assert "--budget-seconds SECONDS" in r.stdout and "wall-clock budget" in r.stdout
