"""The README's code is the tested code: its snippets are the files the tests run, its quick start
runs as written, its commands parse, and it reads in five minutes (short lines, one narrow
headline table, the long tables in docs/)."""

import re
import shlex
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
README = (ROOT / "README.md").read_text()


def _blocks(lang="python"):
    return re.findall(rf"```{lang}\n(.*?)```", README, flags=re.S)


def _prose_lines():
    """README lines outside fenced code, indented commands and tables."""
    out, fenced = [], False
    for ln in README.splitlines():
        if ln.startswith("```"):
            fenced = not fenced
            continue
        if not fenced and not ln.startswith(("    ", "|")):
            out.append(ln)
    return out


def test_readme_snippets_are_the_tested_files():
    blocks = _blocks()
    for name in ("use_shipped_agent.py", "byo_controller.py", "train_and_compare.py"):
        text = (ROOT / "docs" / "snippets" / name).read_text().rstrip() + "\n"
        assert text in blocks, f"README's copy of docs/snippets/{name} differs from the file"


def test_readme_quick_start_runs():
    code = _blocks()[0]
    assert 'gym.make("RiserVessel-v0"' in code
    exec(compile(code, "README quick start", "exec"), {})


def test_readme_links_exist():
    for doc in (ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))):
        for target in re.findall(r"\]\(([^)#]+)\)", doc.read_text()):
            if not target.startswith("http"):
                assert (doc.parent / target).exists(), f"{doc.name}: {target}"


def test_readme_commands_parse():
    """Every indented `riser-gym ...` command of the README is a valid command line."""
    from agents.cli import build_parser

    commands = [ln.strip() for ln in README.splitlines() if ln.startswith("    riser-gym ")]
    assert any("benchmark --quick" in c for c in commands)  # the smoke run comes first
    assert commands.index(next(c for c in commands if "--quick" in c)) < commands.index("riser-gym benchmark")
    for c in commands:
        build_parser().parse_args(shlex.split(c.split("#")[0])[1:])


def test_readme_reads_in_five_minutes():
    assert len(README.split()) < 2500
    long = [ln for ln in _prose_lines() if len(ln) > 100]
    assert not long, long
    rows = [ln for ln in README.splitlines() if ln.startswith("|")]
    assert rows and max(len(r) for r in rows) <= 200
    widths = {r.count("|") - 1 for r in rows}
    assert max(widths) <= 5, "one headline table of at most five columns"
    for word in ("venv", "Python 3.10", "IQM", "RMS", "failed"):
        assert word in README, word
    quick = README.split("## Quick start", 1)[1].split("\n## ", 1)[0]
    assert (
        re.search(r"took \d+ minutes", quick) and "docs/performance.md" in quick
    )  # measured, with its source


def test_readme_headline_numbers_come_from_the_shipped_summary():
    """Each cell of the headline table is a cell of docs/benchmark/summary.md."""
    summary = (ROOT / "docs" / "benchmark" / "summary.md").read_text()
    cells = {c.strip() for ln in summary.splitlines() if ln.startswith("|") for c in ln.split("|")}
    rows = [ln for ln in README.splitlines() if ln.startswith("| ") and "`" in ln and "score" not in ln]
    assert len(rows) == 15
    for r in rows:
        _, label, _, iqm, paper, _time, _ = r.split("|")
        assert label.strip() in cells and paper.strip() in cells, r
        assert iqm.strip() in cells or "reference" in iqm, r


def test_every_fact_of_the_old_readme_moved_to_docs():
    """The sections the README gave up are in docs/ (spot checks of each)."""
    docs = {p.name: p.read_text() for p in (ROOT / "docs").glob("*.md")}
    for page, text in (
        ("env.md", "autoreset_mode"),
        ("env.md", "| `sign_flip` |"),
        ("results.md", "**Randomised plants**"),
        ("results.md", "**After an event**"),
        ("results.md", "Reading it:"),
        ("agents.md", "| `ppo_rma` |"),
        ("agents.md", "Approaches tried beyond the shipped recipes"),
        ("commands.md", "python benchmarks/soak.py"),
        ("commands.md", "Ray: a cluster and sweeps"),
        ("commands.md", "constraints-cpu.txt"),
    ):
        assert text in docs[page], (page, text)
