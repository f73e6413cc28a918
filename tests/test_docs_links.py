"""Every link in the README and docs/ points at something that exists.

Checked: markdown links ``[text](target)`` and images whose target is a relative path (the
file must exist; a ``#fragment`` into a markdown file must name one of its headings, by the
slug GitHub gives it), and paths written in backticks that name a docs page
(```docs/foo.md```). Web links are not fetched (CI has no network).
"""

from __future__ import annotations

import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PAGES = [ROOT / "README.md", *sorted((ROOT / "docs").rglob("*.md"))]

_LINK = re.compile(r"!?\[[^\]]*\]\(([^)\s]+)(?:\s+\"[^\"]*\")?\)")
_DOC_PATH = re.compile(r"`(docs/[\w./-]+\.md)(?:#[\w-]+)?`")
_FENCE = re.compile(r"^(```|~~~).*?^\1", re.S | re.M)


def _slug(heading: str) -> str:
    """GitHub's anchor of a heading: lower case, punctuation dropped, spaces to hyphens."""
    text = re.sub(r"`|\*\*|\*|_(?=\W)|(?<=\W)_", "", heading.strip().lower())
    text = re.sub(r"[^\w\- ]", "", text)
    return text.replace(" ", "-")


def _anchors(page: Path) -> set[str]:
    text = _FENCE.sub("", page.read_text(encoding="utf-8"))
    seen: dict[str, int] = {}
    out = set()
    for m in re.finditer(r"^#{1,6}\s+(.+?)\s*#*\s*$", text, re.M):
        slug = _slug(m.group(1))
        n = seen.get(slug, 0)
        seen[slug] = n + 1
        out.add(slug if n == 0 else f"{slug}-{n}")
    return out


def _targets(page: Path) -> list[tuple[str, Path]]:
    """(target, the folder it is relative to) of every link on ``page``."""
    text = _FENCE.sub("", page.read_text(encoding="utf-8"))
    text = re.sub(r"`[^`\n]*`", lambda m: m.group(0) if _DOC_PATH.fullmatch(m.group(0)) else "", text)
    links = [m.group(1) for m in _LINK.finditer(text)]
    docs = [m.group(1) for m in _DOC_PATH.finditer(text)]
    return [(t, page.parent) for t in links] + [(d, ROOT) for d in docs]


def _broken(page: Path) -> list[str]:
    bad = []
    for target, base in _targets(page):
        if re.match(r"[a-z][a-z0-9+.-]*:", target, re.I):  # http:, https:, mailto:
            continue
        path_part, _, fragment = target.partition("#")
        dest = base / path_part if path_part else page
        if not dest.exists():
            bad.append(f"{target}: no such file")
        elif fragment and dest.suffix == ".md" and fragment not in _anchors(dest):
            bad.append(f"{target}: no heading #{fragment} in {dest.name}")
    return bad


@pytest.mark.parametrize("page", PAGES, ids=[str(p.relative_to(ROOT)) for p in PAGES])
def test_links_resolve(page):
    assert not _broken(page), f"{page.relative_to(ROOT)}: broken links: {_broken(page)}"


def test_checker_catches_a_broken_link(tmp_path):
    page = tmp_path / "page.md"
    (tmp_path / "there.md").write_text("# A heading\n")
    page.write_text(
        "[ok](there.md) [ok too](there.md#a-heading) [gone](missing.md) [bad anchor](there.md#nope)\n"
        "```\n[in code](ignored.md)\n```\n"
    )
    assert _broken(page) == ["missing.md: no such file", "there.md#nope: no heading #nope in there.md"]
