"""Every relative link of the README, msg_conventions.md and docs/*.md points to a file of the
repository, and where it names an #anchor, to a heading of that file (the anchors GitHub
makes: lower case, punctuation dropped, spaces as hyphens, a repeated heading numbered)."""

from __future__ import annotations

import os
import re
from collections import Counter
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PAGES = sorted([ROOT / "README.md", ROOT / "msg_conventions.md", *(ROOT / "docs").glob("*.md")])

#: [text](target) and ![alt](target), the target up to a space or the closing parenthesis
LINK = re.compile(r"!?\[[^\]]*\]\(([^)\s]+)(?:\s+\"[^\"]*\")?\)")
FENCE = re.compile(r"^(```|~~~).*?^\1", re.M | re.S)
CODE = re.compile(r"`[^`\n]*`")


def slug(heading: str) -> str:
    """GitHub's anchor of a heading's text."""
    text = re.sub(r"[*`]|<[^>]+>", "", heading.strip()).lower()
    text = re.sub(r"[^\w\- ]", "", text)
    return text.replace(" ", "-")


def anchors(page: Path) -> set[str]:
    """The anchors of ``page``'s headings (outside code blocks)."""
    seen: Counter[str] = Counter()
    out = set()
    for line in FENCE.sub("", page.read_text()).splitlines():
        match = re.match(r"^#{1,6}\s+(.*?)\s*#*\s*$", line)
        if not match:
            continue
        base = slug(match.group(1))
        out.add(base if seen[base] == 0 else f"{base}-{seen[base]}")
        seen[base] += 1
    return out


def links(page: Path) -> list[str]:
    """The relative link targets of ``page`` (code blocks and code spans left out)."""
    text = CODE.sub("", FENCE.sub("", page.read_text()))
    return [t for t in LINK.findall(text)
            if not re.match(r"^[a-z][a-z0-9+.-]*:", t) and not t.startswith("/")]


def test_the_slug_is_githubs() -> None:
    assert slug("Beyond the paper: the robust autopilot (`config/robust.yaml`)") == \
        "beyond-the-paper-the-robust-autopilot-configrobustyaml"
    assert slug("The blind side and the families' search (#24)") == \
        "the-blind-side-and-the-families-search-24"
    assert slug("Eye (Eqs. 2-3, section 2.4, Table III)") == "eye-eqs-2-3-section-24-table-iii"
    assert slug("`lmaze_0.8`, `lmaze_1.0`") == "lmaze_08-lmaze_10"


def test_links_are_found() -> None:
    """The reader sees links: the pages hold some, and a broken one would be caught."""
    assert sum(len(links(page)) for page in PAGES) > 20
    assert "docs/model.md#calibration" in links(ROOT / "README.md")


@pytest.mark.parametrize("page", PAGES, ids=lambda p: str(p.relative_to(ROOT)))
def test_every_relative_link_resolves(page: Path) -> None:
    broken = []
    for target in links(page):
        path, _, anchor = target.partition("#")
        dest = (page.parent / path).resolve() if path else page
        if not dest.exists():
            broken.append(f"{target}: no file {os.path.relpath(dest, ROOT)}")
        elif anchor and dest.suffix == ".md" and anchor not in anchors(dest):
            broken.append(f"{target}: no heading #{anchor} in {os.path.relpath(dest, ROOT)}")
    assert broken == []


#: a page named with a section in quotes: docs/model.md, "Beyond the paper"
SECTION_REF = re.compile(r"\b((?:docs/)?[a-z_]+\.md),? \(?([\"'])(.+?)\2")
SOURCES = sorted([*PAGES, *(ROOT / "hovercraft_autopilot").rglob("*.py"),
                  *(ROOT / "hovercraft_sim").rglob("*.py"), *(ROOT / "test").glob("*.py"),
                  *(ROOT / "bench").glob("*.py"), *(ROOT / "config").glob("*.yaml")])


def sections(page: Path) -> list[str]:
    """The headings of ``page``, its bold labels (``**Texture.**``) and its paragraphs' lead
    words (``Compilation: ...``), as lower-case text."""
    text = FENCE.sub("", page.read_text())
    heads = re.findall(r"^#{1,6}\s+(.*?)\s*$", text, re.M)
    bold = re.findall(r"\*\*([^*\n]+?)\.?\*\*", text)
    leads = re.findall(r"^([A-Z][^:\n]{0,60}):", text, re.M)
    return [h.replace("`", "").lower() for h in heads + bold + leads]


def test_every_section_named_in_quotes_exists() -> None:
    """A docstring's or a page's `docs/model.md, "Readings"` names a heading (or a bold label)
    of that page that begins so: a section renamed or cut must take its references along."""
    pages = {p.name: p for p in PAGES}
    missing = []
    for source in SOURCES:
        if source.name == "test_docs_links.py":
            continue
        for line in source.read_text().splitlines():
            for name, _, ref in SECTION_REF.findall(line):
                page = pages.get(Path(name).name)
                if page is None or ref.endswith((".md", ".png")):
                    continue
                if not any(s.startswith(ref.replace("`", "").lower()) for s in sections(page)):
                    missing.append(f"{source.relative_to(ROOT)}: {name}, {ref!r}")
    assert missing == []
