import subprocess
import sys


def run(*args):
    return subprocess.run([sys.executable, "-m", "riser_gym.cli", *args], capture_output=True, text=True)


def test_simulate_prints_summary_and_writes_figure(tmp_path):
    fig = tmp_path / "sim.png"
    r = run("simulate", "--scenario", "paper", "--controller", "ftc", "--seconds", "20", "--out", str(fig))
    assert r.returncode == 0, r.stderr
    assert "RMS over riser" in r.stdout and "quantizer events" in r.stdout
    assert fig.stat().st_size > 10_000


def test_bad_scenario_is_a_clear_error():
    r = run("simulate", "--scenario", "nope", "--out", "")
    assert r.returncode == 2 and "scenario='nope' is unknown" in r.stderr


def test_figures_written(tmp_path):
    from baselines.figures import paper_figures

    paths = paper_figures(tmp_path)
    assert len(paths) == 12 and all(p.stat().st_size > 10_000 for p in paths)
