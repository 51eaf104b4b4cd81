"""The README's code is the tested code: its snippets are the files the tests run, and its quick
start runs as written."""

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
README = (ROOT / "README.md").read_text()


def _blocks(lang="python"):
    return re.findall(rf"```{lang}\n(.*?)```", README, flags=re.S)


def test_readme_snippets_are_the_tested_files():
    blocks = _blocks()
    for name in ("use_shipped_agent.py", "byo_controller.py"):
        text = (ROOT / "docs" / "snippets" / name).read_text().rstrip() + "\n"
        assert text in blocks, f"README's copy of docs/snippets/{name} differs from the file"


def test_readme_quick_start_runs():
    code = _blocks()[0]
    assert 'gym.make("RiserVessel-v0"' in code
    exec(compile(code, "README quick start", "exec"), {})


def test_readme_links_exist():
    for target in re.findall(r"\]\(([^)#]+)\)", README):
        if not target.startswith("http"):
            assert (ROOT / target).exists(), target
