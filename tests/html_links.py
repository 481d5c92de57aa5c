"""An HTML check for the pages the simulator writes: the page parses, its elements are closed in
order, and every file it references (href, src) exists beside it."""

from __future__ import annotations

from html.parser import HTMLParser
from pathlib import Path
from urllib.parse import unquote, urlparse

_VOID = {"area", "base", "br", "col", "embed", "hr", "img", "input", "link", "meta", "source",
         "track", "wbr"}


class _Page(HTMLParser):
    def __init__(self):
        super().__init__()
        self.references: list[str] = []
        self.problems: list[str] = []
        self._open: list[str] = []

    def handle_starttag(self, tag, attrs):
        for name, value in attrs:
            if name in ("href", "src"):
                if not value:
                    self.problems.append(f"<{tag}> with an empty {name}")
                else:
                    self.references.append(value)
        if tag not in _VOID:
            self._open.append(tag)

    def handle_endtag(self, tag):
        if tag in _VOID:
            return
        if not self._open or self._open[-1] != tag:
            self.problems.append(f"</{tag}> closes {self._open[-1] if self._open else 'nothing'}")
        else:
            self._open.pop()


def check_page(page: Path) -> tuple[list[str], list[str]]:
    """(the page's local references, its problems: unclosed or misnested elements, empty or
    broken references)."""
    parser = _Page()
    parser.feed(page.read_text())
    parser.close()
    problems = list(parser.problems) + [f"<{t}> not closed" for t in parser._open]
    local = []
    for ref in parser.references:
        url = urlparse(ref)
        if url.scheme or url.netloc or ref.startswith("#"):
            continue
        local.append(unquote(url.path))
        if not (page.parent / unquote(url.path)).is_file():
            problems.append(f"broken reference {ref!r}")
    return local, problems
