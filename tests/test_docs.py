"""The front page stays true: its example runs, and every headline figure is in the report it links."""

import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent


def test_the_readme_example_runs_in_ten_lines_from_any_directory(capsys, monkeypatch, tmp_path):
    monkeypatch.chdir(tmp_path)  # the example names a preset, which does not depend on the working directory
    (code,) = re.findall(r"```python\n(.*?)```", (ROOT / "README.md").read_text(), re.S)
    assert len(code.strip().splitlines()) <= 10
    exec(compile(code, "README.md", "exec"), {})
    assert re.fullmatch(r"\d+ served, \d+ W a UAV, return -?\d+\n", capsys.readouterr().out)


@pytest.mark.parametrize("page", ["README.md", "docs/results/overview.md"])
def test_every_figure_of_a_results_table_is_in_the_report_its_row_links(page):
    path = ROOT / page
    rows = [line for line in path.read_text().splitlines() if line.startswith("|") and "](" in line]
    assert rows
    for row in rows:
        (link,) = re.findall(r"\]\(([^)#]+\.md)", row)
        report = (path.parent / link).read_text()
        for figure in re.findall(r"-?\d+\.\d+(?: %)?", row):
            assert figure in report, f"{page}: {figure} of the row for {link} is not in {link}"


def test_the_readme_test_command_says_why_a_test_was_skipped(tmp_path):
    import subprocess
    import sys

    (tmp_path / "test_skipping.py").write_text("import pytest\n\n\ndef test_x():\n    pytest.skip('no browser here')\n")
    done = subprocess.run([sys.executable, "-m", "pytest", "-c", str(ROOT / "pyproject.toml"), "--rootdir", str(tmp_path),
                           "-p", "no:cacheprovider", str(tmp_path / "test_skipping.py")],
                          capture_output=True, text=True, timeout=120)
    assert "SKIPPED [1] " in done.stdout and "no browser here" in done.stdout, done.stdout


def markdown_pages() -> list[Path]:
    return [ROOT / "README.md", *sorted((ROOT / "docs").rglob("*.md"))]


def test_every_link_of_the_readme_and_the_docs_resolves():
    broken = []
    for page in markdown_pages():
        for target in re.findall(r"\]\(([^)\s]+)\)", page.read_text()):
            path = target.split("#")[0]
            if re.match(r"^[a-z]+:", target) or not path:
                continue
            if not (page.parent / path).exists():
                broken.append(f"{page.relative_to(ROOT)}: {target}")
    assert not broken, "\n".join(broken)


def test_every_docs_path_the_pages_name_exists():
    named = set()  # a path in prose (docs/results/learners.md), not a link; PLACEHOLDERS in capitals are none
    for page in markdown_pages():
        named |= {(page, p) for p in re.findall(r"\b(docs/[\w./-]+\.(?:md|png))", page.read_text())
                  if not re.search(r"/[A-Z_]+\.md$", p)}
    missing = sorted(f"{page.relative_to(ROOT)}: {path}" for page, path in named if not (ROOT / path).exists())
    assert not missing, "\n".join(missing)
