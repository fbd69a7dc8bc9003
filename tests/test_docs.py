"""`docs/` is what the code cites: every cited page and section exists, and nothing cites notes outside the repo.

Citations look like ``docs/four-dof.md#vertical-correction`` (an anchor as GitHub makes it from a
heading) or ``docs/four-dof.md, section "Vertical correction"``. The design notes the project
started from (handeye-math, pipeline, recordings, pose-pairs and style, as ``.md`` files outside
the repository) are not in a user's clone, so a bare citation of one of them is an error. The
pages' own links, and the tests they name, must exist too.
"""

from __future__ import annotations

import re
from functools import cache
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"
#: Where citations live: the package, the tests, the benchmarks, scripts, schemas and the README.
SCANNED = ("handeye_cli", "tests", "bench", "scripts", "schemas", "README.md", "Makefile", "pyproject.toml")
SUFFIXES = {".py", ".json", ".md", ".sh", ".toml", ".yaml", ".yml", ".txt", ""}
#: The notes outside the repository, by stem (built so that this file does not cite them itself).
NOTES = ("handeye-math", "pipeline", "recordings", "pose-pairs", "style")

CITATION = re.compile(r"docs/([A-Za-z0-9_.-]+\.md)(?:#([A-Za-z0-9_-]+))?")
QUOTED_SECTION = re.compile(r"docs/([A-Za-z0-9_.-]+\.md),? section ['\"]([^'\"]+)['\"]")
# A note cited by name without the docs/ prefix: not preceded by a word character, '-', or 'docs/'.
BARE_NOTE = re.compile(r"(?<![\w-])(?<!docs/)(" + "|".join(map(re.escape, NOTES)) + r")\.md\b")
LINK = re.compile(r"\]\(([^)#\s]*)(?:#([^)\s]*))?\)")
TEST_REF = re.compile(r"(tests/[\w/]+\.py)?::(test_\w+)")


def _files() -> list[Path]:
    out = []
    for name in SCANNED:
        path = ROOT / name
        if path.is_file():
            out.append(path)
        elif path.is_dir():
            out += [
                p
                for p in sorted(path.rglob("*"))
                if p.is_file()
                and p.suffix in SUFFIXES
                and "__pycache__" not in p.parts
                and p != Path(__file__)
            ]
    return out


def _slug(heading: str) -> str:
    """GitHub's anchor of a heading: lower case, punctuation dropped, spaces to hyphens."""
    text = re.sub(r"[^\w\- ]", "", heading.strip().lower())
    return text.replace(" ", "-")


@cache
def _headings(page: str) -> tuple[frozenset[str], frozenset[str]]:
    """(anchors, heading texts) of a docs page, fenced code skipped, duplicates numbered as GitHub does."""
    anchors: set[str] = set()
    titles: set[str] = set()
    fenced = False
    for line in (DOCS / page).read_text(encoding="utf-8").splitlines():
        if line.lstrip().startswith("```"):
            fenced = not fenced
            continue
        m = re.match(r"#{1,6}\s+(.*?)\s*#*\s*$", line)
        if fenced or not m:
            continue
        titles.add(m.group(1).replace("`", "").lower())
        base = slug = _slug(m.group(1))
        k = 0
        while slug in anchors:
            k += 1
            slug = f"{base}-{k}"
        anchors.add(slug)
    return frozenset(anchors), frozenset(titles)


def _where(path: Path, text: str, pos: int) -> str:
    return f"{path.relative_to(ROOT)}:{text.count(chr(10), 0, pos) + 1}"


def _citations() -> list[tuple[str, str, str | None]]:
    found = []
    for path in _files():
        text = path.read_text(encoding="utf-8", errors="replace")
        for m in CITATION.finditer(text):
            found.append((_where(path, text, m.start()), m.group(1), m.group(2)))
    return found


def test_the_code_cites_docs_pages():
    """A test that finds nothing to check would pass for any tree: the citations are there."""
    pages = {page for _, page, _ in _citations()}
    assert {"frames.md", "solvers.md", "four-dof.md", "pipeline.md", "recordings.md"} <= pages


def test_every_cited_page_and_anchor_exists():
    missing = []
    for where, page, anchor in _citations():
        if not (DOCS / page).is_file():
            missing.append(f"{where}: docs/{page} does not exist")
        elif anchor is not None and anchor not in _headings(page)[0]:
            missing.append(f"{where}: docs/{page} has no section #{anchor}")
    assert not missing, "\n".join(missing)


def test_every_quoted_section_exists():
    missing = []
    for path in _files():
        text = path.read_text(encoding="utf-8", errors="replace")
        for m in QUOTED_SECTION.finditer(text):
            page, title = m.group(1), m.group(2)
            if not (DOCS / page).is_file() or title.lower() not in _headings(page)[1]:
                missing.append(f"{_where(path, text, m.start())}: docs/{page} has no section {title!r}")
    assert not missing, "\n".join(missing)


def test_nothing_cites_the_notes_outside_the_repository():
    bare = []
    for path in _files():
        text = path.read_text(encoding="utf-8", errors="replace")
        for m in BARE_NOTE.finditer(text):
            bare.append(
                f"{_where(path, text, m.start())}: cites {m.group(0)}, which is not in the repository"
            )
    assert not bare, "\n".join(bare)


def test_bare_note_pattern_tells_citations_apart():
    """The pattern flags the notes' names alone and leaves docs/ pages (and longer names) be."""
    flagged = [
        s
        for s in (f"{NOTES[0]}.md section 4", f"(see {NOTES[2]}.md)", f"../shared/design/{NOTES[1]}.md")
        if BARE_NOTE.search(s)
    ]
    assert len(flagged) == 3
    assert not BARE_NOTE.search(f"docs/{NOTES[2]}.md#tf and docs/formats-{NOTES[2]}.md")


@pytest.mark.parametrize("page", sorted(p.name for p in DOCS.glob("*.md")))
def test_links_between_pages_resolve(page):
    text = (DOCS / page).read_text(encoding="utf-8")
    broken = []
    for m in LINK.finditer(text):
        target, anchor = m.group(1), m.group(2)
        if target.startswith(("http://", "https://", "mailto:")):
            continue
        target_page = target or page
        if not target_page.endswith(".md"):
            if not (DOCS / target_page).resolve().exists():
                broken.append(f"{page}: link to {target} which does not exist")
            continue
        if not (DOCS / target_page).is_file():
            broken.append(f"{page}: link to {target_page} which does not exist")
        elif anchor and anchor not in _headings(target_page)[0]:
            broken.append(f"{page}: link to {target_page}#{anchor}, no such section")
    assert not broken, "\n".join(broken)


@cache
def _defined_tests() -> dict[str, frozenset[str]]:
    return {
        p.relative_to(ROOT).as_posix(): frozenset(re.findall(r"^def (test_\w+)", p.read_text(), re.M))
        for p in (ROOT / "tests").rglob("test_*.py")
    }


@pytest.mark.parametrize("page", sorted(p.name for p in DOCS.glob("*.md")))
def test_tests_named_by_the_pages_exist(page):
    """``tests/x.py::test_y`` and the short ``::test_y`` (a test of the file named just before)."""
    defined = _defined_tests()
    text = (DOCS / page).read_text(encoding="utf-8")
    missing = []
    last_file = None
    for m in TEST_REF.finditer(text):
        file, name = m.group(1), m.group(2)
        last_file = file or last_file
        if last_file is None or name not in defined.get(last_file, frozenset()):
            missing.append(f"{page}: {last_file}::{name} is not a test")
    assert not missing, "\n".join(missing)
