"""Every relative link of README.md and docs/*.md reaches a file that
exists, and every #anchor a heading of its target; the repository's files
name only README sections, docs/ pages and examples/ files that exist."""

import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
PAGES = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]


def slug(heading: str) -> str:
    """GitHub's anchor for a Markdown heading: lower case, punctuation
    dropped (hyphens and underscores kept), spaces as hyphens."""
    text = re.sub(r"[`*]", "", heading.strip().lower())
    text = re.sub(r"[^\w\- ]", "", text)
    return text.replace(" ", "-")


def headings(page: Path) -> list[str]:
    """The page's headings (outside code blocks), as written."""
    out, fenced = [], False
    for line in page.read_text().splitlines():
        if line.startswith("```"):
            fenced = not fenced
        elif not fenced and re.match(r"#{1,6} ", line):
            out.append(line.lstrip("#").strip())
    return out


def anchors(page: Path) -> set[str]:
    seen: dict[str, int] = {}
    out = set()
    for heading in headings(page):
        base = slug(heading)
        n = seen.get(base, 0)
        seen[base] = n + 1
        out.add(base if n == 0 else f"{base}-{n}")
    return out


def links(page: Path) -> list[str]:
    """The targets of the page's Markdown links and images, outside code."""
    text = re.sub(r"```.*?```", "", page.read_text(), flags=re.S)
    text = re.sub(r"`[^`\n]*`", "", text)
    return re.findall(r"\]\(([^)\s]+)\)", text)


def test_slug_is_githubs():
    assert slug("What the letter's claims give in simulation") == (
        "what-the-letters-claims-give-in-simulation"
    )
    assert slug("Where the rest goes: per callback and per pybind11 call") == (
        "where-the-rest-goes-per-callback-and-per-pybind11-call"
    )
    assert (
        slug("Studies: parameter grids and Monte Carlo")
        == "studies-parameter-grids-and-monte-carlo"
    )


def test_the_pages_have_links():
    # The checks below see links: the pattern finds the README's many.
    assert len(links(ROOT / "README.md")) > 10


@pytest.mark.parametrize("page", PAGES, ids=lambda p: p.name)
def test_every_relative_link_and_anchor_resolves(page):
    for link in links(page):
        if re.match(r"[a-z]+:", link):  # https:, mailto: (not checked offline)
            continue
        path, _, anchor = link.partition("#")
        target = (page.parent / path).resolve() if path else page
        assert target.exists(), f"{page.name}: {link}: no such file"
        if anchor:
            assert target.suffix == ".md", f"{page.name}: {link}: an anchor into a non-page"
            assert anchor in anchors(target), (
                f"{page.name}: {link}: no heading #{anchor} in {target.name} "
                f"(it has {sorted(anchors(target))})"
            )


def repository_texts():
    """The text files a user reads: pages, examples, the package, the tests."""
    for pattern in ("*.md", "docs/*.md", "docs/*.py", "examples/*", "drake_el/**/*.py"):
        for path in sorted(ROOT.glob(pattern)):
            if path.is_file() and path.suffix in (".md", ".py", ".yaml"):
                yield path
    yield from sorted((ROOT / "tests").glob("*.py"))
    yield from sorted((ROOT / "benchmarks").glob("*.py"))


def test_named_docs_pages_and_examples_exist():
    texts = list(repository_texts())
    assert len(texts) > 50
    this = Path(__file__).resolve()
    for path in texts:
        if path == this:
            continue
        text = path.read_text()
        for name in re.findall(r"(?<![\w/.])((?:docs|examples)/[\w./-]*\w)", text):
            if "*" in name or "<" in name:
                continue
            assert (ROOT / name).exists(), f"{path.relative_to(ROOT)} names {name}: no such file"


def test_named_readme_sections_exist():
    """A text that sends the reader to a README section by its title
    (README "X", README, "X", README's "X") names a heading the README has."""
    titles = headings(ROOT / "README.md")
    this = Path(__file__).resolve()
    for path in repository_texts():
        if path == this:
            continue
        for title in re.findall(r"README(?:'s)?,? (?:section )?\"([^\"]+)\"", path.read_text()):
            assert title in titles, f'{path.relative_to(ROOT)} cites README "{title}": {titles}'


def test_named_docs_sections_exist():
    """A text that cites a docs/ page's section by its title
    (docs/page.md, "X") names a heading that page has."""
    this = Path(__file__).resolve()
    cited = 0
    for path in repository_texts():
        if path == this:
            continue
        text = re.sub(r"\s*\n\s*(?:#\s*)?", " ", path.read_text())  # titles wrap over lines
        for page, title in re.findall(r"(docs/[\w-]+\.md),? \"([^\"]+)\"", text):
            cited += 1
            titles = headings(ROOT / page)
            assert title in titles, f'{path.relative_to(ROOT)} cites {page}, "{title}": {titles}'
    assert cited > 0  # the pattern finds the examples' citations
