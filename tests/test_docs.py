"""The documentation is self-contained: every link and every code pointer into docs/ resolves."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parent.parent
DOCS = REPO / "docs"
PAGES = sorted(DOCS.glob("*.md"))
LINK = re.compile(r"\]\(([^)\s]+)\)")
POINTER = re.compile(r"docs/(\w+\.md)(?:#([\w\-]+))?")


def slug(heading: str) -> str:
    """The anchor a Markdown renderer (GitHub's) gives a heading."""
    text = re.sub(r"[^\w\- ]", "", heading.strip().lower())
    return text.replace(" ", "-")


def anchors(page: Path) -> set[str]:
    out: set[str] = set()
    seen: dict[str, int] = {}
    in_code = False
    for line in page.read_text(encoding="utf-8").splitlines():
        if line.startswith("```"):
            in_code = not in_code
        m = re.match(r"#{1,6} (.+)", line)
        if m and not in_code:
            base = slug(m.group(1))
            n = seen.get(base, 0)
            seen[base] = n + 1
            out.add(base if n == 0 else f"{base}-{n}")
    return out


def test_slug_matches_the_renderers_rules() -> None:
    assert slug("The corrected solution") == "the-corrected-solution"
    assert slug("`filter`: a bootstrap particle filter (default)") == "filter-a-bootstrap-particle-filter-default"
    assert slug("Acceleration to attitude and thrust (`g_kin`)") == "acceleration-to-attitude-and-thrust-g_kin"
    assert slug("[planner]") == "planner"


def test_the_five_pages_exist() -> None:
    assert {p.name for p in PAGES} >= {"method.md", "model.md", "metrics.md", "scenario.md", "performance.md"}


@pytest.mark.parametrize("page", [REPO / "README.md", *PAGES], ids=lambda p: p.name)
def test_relative_links_resolve(page: Path) -> None:
    text = page.read_text(encoding="utf-8")
    links = LINK.findall(text)
    assert links or page.name == "scenario.md"
    for link in links:
        if re.match(r"[a-z]+://", link):
            continue
        target, _, anchor = link.partition("#")
        path = (page.parent / target).resolve() if target else page
        assert path.exists(), f"{page.name}: {link} points at a missing file"
        if anchor:
            assert anchor in anchors(path), f"{page.name}: {link} points at a missing section"


def test_code_pointers_into_docs_resolve() -> None:
    # docstrings and comments cite sections as docs/<page>.md#<anchor>
    found = 0
    for path in sorted([*REPO.glob("workbench/**/*.py"), *REPO.glob("tests/*.py"), *REPO.glob("examples/*.py")]):
        for page, anchor in POINTER.findall(path.read_text(encoding="utf-8")):
            found += 1
            assert (DOCS / page).exists(), f"{path.relative_to(REPO)} cites missing docs/{page}"
            if anchor:
                assert anchor in anchors(DOCS / page), f"{path.relative_to(REPO)} cites docs/{page}#{anchor}"
    assert found >= 10
