"""The docs stay a small tree that tells the truth: a short README, every results folder indexed
and described, every code citation of docs/design.md naming a heading that exists."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
README = ROOT / "README.md"
RESULTS = ROOT / "results"
DESIGN = ROOT / "docs" / "design.md"
README_MAX_LINES = 300
CODE_DIRS = ("mopor_maniskill", "tasks", "policies", "tests", "benchmarks")

CITATION = re.compile(r"docs/design\.md,\s*(?:#\s*)?(\"[^\"]+\"|[^\n]*)")
"""``docs/design.md, "Heading"`` (quoted) or ``docs/design.md, Heading ...`` (unquoted: the
text after the comma must start with a heading). The comma may end a line, the heading start the
next one (in a docstring, or after a ``#`` in a comment)."""

OLD_DESIGN = re.compile(r"(?<![\w/])DESIGN\.md")
PENDING_OLD_CITATIONS: set[str] = set()
"""Files that still cite the absent top-level DESIGN.md, to be repointed at docs/design.md by the
eval redesign: remove each from this set when it is done. No other file may cite it."""


def _headings(markdown: str) -> set[str]:
    out = set()
    in_code = False
    for line in markdown.splitlines():
        if line.startswith("```"):
            in_code = not in_code
        elif not in_code and line.startswith("#"):
            out.add(line.lstrip("#").strip())
    return out


def _code_files():
    for d in CODE_DIRS:
        for p in sorted((ROOT / d).rglob("*.py")):
            if "__pycache__" not in p.parts and p != Path(__file__).resolve():  # this file quotes bad citations
                yield p


def _cited_section(match: re.Match, headings: set[str]) -> str | None:
    """The heading a citation names, or None when it names none of ``headings``."""
    text = match.group(1)
    if text.startswith('"'):
        name = text.strip('"')
        return name if name in headings else None
    rest = " ".join(text.split())
    for h in sorted(headings, key=len, reverse=True):
        if rest.startswith(h) and (len(rest) == len(h) or not rest[len(h)].isalnum()):
            return h
    return None


def _results_folders() -> list[str]:
    return sorted(p.name for p in RESULTS.iterdir() if p.is_dir() and not p.name.startswith("."))


def test_readme_is_a_front_page():
    n = len(README.read_text(encoding="utf-8").splitlines())
    assert n <= README_MAX_LINES, f"README.md has {n} lines (at most {README_MAX_LINES}): move detail to docs/ or results/"


def test_readme_keeps_the_two_commands():
    text = README.read_text(encoding="utf-8")
    assert "make demo" in text and "make test" in text


@pytest.mark.parametrize("folder", _results_folders())
def test_every_results_folder_is_indexed_and_described(folder):
    index = (RESULTS / "README.md").read_text(encoding="utf-8")
    assert re.search(rf"\[{re.escape(folder)}\]\({re.escape(folder)}/?\)", index), \
        f"results/README.md has no row linking {folder}/"
    own = RESULTS / folder / "README.md"
    assert own.is_file(), f"results/{folder}/ has no README.md (commit, command, machine, wall time, what it shows)"
    assert f"results/{folder}" in own.read_text(encoding="utf-8").splitlines()[0], \
        f"results/{folder}/README.md should start with a heading naming the folder"


def test_readme_table1_is_the_one_of_its_results_folder():
    """The Table 1 rows on the front page are those of the summary.md of the folder it names."""
    text = README.read_text(encoding="utf-8")
    section = text.split("\n## Table 1", 1)[1].split("\n## ", 1)[0]
    folder = re.search(r"results/([\w.-]+)/", section).group(1)
    summary = (RESULTS / folder / "summary.md").read_text(encoding="utf-8").splitlines()
    rows = [ln for ln in section.splitlines() if ln.startswith("| ")]
    assert rows, "the README's Table 1 section has no table"
    missing = [ln for ln in rows if ln not in summary]
    assert missing == [], f"README Table 1 rows not in results/{folder}/summary.md: {missing}"


def test_design_citations_name_existing_sections():
    headings = _headings(DESIGN.read_text(encoding="utf-8"))
    bad = []
    for p in _code_files():
        text = p.read_text(encoding="utf-8")
        for m in CITATION.finditer(text):
            if _cited_section(m, headings) is None:
                line = text.count("\n", 0, m.start()) + 1
                bad.append(f"{p.relative_to(ROOT)}:{line}: {m.group(0).strip()!r}")
    assert bad == [], "citations of docs/design.md naming no heading of it:\n" + "\n".join(bad)


def test_no_new_citations_of_the_absent_design_md():
    assert not (ROOT / "DESIGN.md").exists()
    citing = {str(p.relative_to(ROOT)) for p in _code_files() if OLD_DESIGN.search(p.read_text(encoding="utf-8"))}
    assert citing <= PENDING_OLD_CITATIONS, f"cite docs/design.md instead of DESIGN.md: {sorted(citing - PENDING_OLD_CITATIONS)}"


def test_citation_matching_follows_headings():
    headings = {"Metrics", "Failure codes", "EpisodeRow and episodes.csv"}

    def cite(text: str) -> str | None:
        return _cited_section(CITATION.search(text), headings)

    assert cite('see docs/design.md, "Failure codes".') == "Failure codes"
    assert cite('See docs/design.md,\n    "Failure codes".') == "Failure codes"
    assert cite("# docs/design.md,\n# Metrics.") == "Metrics"
    assert cite("(docs/design.md, EpisodeRow and episodes.csv)") == "EpisodeRow and episodes.csv"
    assert cite('docs/design.md, "Metric"') is None
    assert cite("docs/design.md, §6") is None
    assert cite("docs/design.md, Metricsx") is None
