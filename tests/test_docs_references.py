"""Every reference the code and the docs make to the design or to docs/ points into the repository: a named file
exists, and a quoted section of docs/design.md is one of its headings."""
from __future__ import annotations

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SOURCES = [*ROOT.glob("isli/**/*.py"), *ROOT.glob("isli/**/*.md"), *ROOT.glob("conf/**/*.yaml"),
           *ROOT.glob("experiments/*.yaml"), *ROOT.glob("sweeps/*.yaml"), *ROOT.glob("bench/*.py"),
           *ROOT.glob("tests/*.py"), *ROOT.glob("docs/*.md"), ROOT / "README.md", ROOT / "results" / "README.md",
           ROOT / "bench" / "RESULTS.md", ROOT / "outputs" / "README.md"]
DOC_PATH = re.compile(r"docs/[\w./-]*\w")
SECTION = re.compile(r'docs/design\.md[,:]? \(?"([^"]+)"')


def _headings() -> set[str]:
    return {line.lstrip("#").strip() for line in (ROOT / "docs" / "design.md").read_text().splitlines()
            if line.startswith("#")}


def test_every_docs_reference_names_a_file_and_a_heading_that_exist():
    headings, missing = _headings(), []
    for path in (p for p in SOURCES if p.name != Path(__file__).name):  # this file names bad references on purpose
        text = path.read_text()
        assert "DESIGN.md" not in text, f"{path.relative_to(ROOT)} cites DESIGN.md, which the repository lacks"
        missing += [f"{path.relative_to(ROOT)}: {ref}" for ref in DOC_PATH.findall(text) if not (ROOT / ref).exists()]
        missing += [f"{path.relative_to(ROOT)}: section {name!r}" for name in SECTION.findall(text)
                    if name not in headings]
    assert not missing, missing


def test_the_check_finds_a_missing_file_and_a_missing_section():
    assert DOC_PATH.findall("see docs/nowhere.md.") == ["docs/nowhere.md"]
    assert SECTION.findall('docs/design.md "No such part" and docs/design.md ("The leader")') == \
        ["No such part", "The leader"]
    assert "No such part" not in _headings() and "The leader" in _headings()


def test_the_readme_is_read_in_five_minutes():
    """At most 150 lines: what it is, the two commands, the results against the paper, the gallery, the map of the
    packages; the rest lives in docs/, each page linked from it."""
    text = (ROOT / "README.md").read_text()
    assert len(text.splitlines()) <= 150
    for page in sorted((ROOT / "docs").glob("*.md")):
        assert f"docs/{page.name}" in text, f"README links no docs/{page.name}"
