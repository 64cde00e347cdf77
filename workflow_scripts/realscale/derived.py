"""Text written from the code's own tables, so that it cannot drift from them: the config
schema's lists of methods, adapters and encoders, and the docs' table of methods.

``python workflow_scripts/write_derived.py`` writes them; ``--check`` fails where one is stale
(tests/test_methods.py runs the check).
"""

from __future__ import annotations

import re
from pathlib import Path
from typing import Callable

from . import versions
from .adapters import available_adapters
from .io import write_text
from .methods import ESTIMATE_METHODS, LEARNED_METHODS, TABLE, TWO_PHOTO_METHODS, docs_table

#: A config/schema.yaml line ``enum: [...]  # derived: <list>`` carries this list as its enum.
SCHEMA_LISTS: dict[str, tuple[str, ...]] = {
    "learned_methods": LEARNED_METHODS,
    "methods": tuple(m.name for m in TABLE),
    "estimate_methods": ESTIMATE_METHODS,
    "two_photo_methods": TWO_PHOTO_METHODS,
    "adapters": tuple(available_adapters()),
    "adapters_or_empty": ('""', *available_adapters()),
    "encoders": tuple(versions.ENCODERS),
    # the food finder's feature maps and coin crops need a convolutional encoder
    "conv_encoders": tuple(name for name in versions.ENCODERS if name.startswith("efficientnet-")),
}
DOCS_BEGIN, DOCS_END = "<!-- methods table: begin -->", "<!-- methods table: end -->"
_SCHEMA_LINE = re.compile(r"(?m)^(?P<head>.*?enum: )\[[^\]\n]*\](?P<tail>\s*# derived: (?P<list>\w+))$")


def with_schema_lists(text: str) -> str:
    """config/schema.yaml's text with every derived enum written anew."""
    return _SCHEMA_LINE.sub(lambda m: f"{m['head']}[{', '.join(SCHEMA_LISTS[m['list']])}]{m['tail']}", text)


def with_docs_table(text: str) -> str:
    """docs/method.md's text with the table of methods between its markers written anew."""
    begin, end = text.index(DOCS_BEGIN) + len(DOCS_BEGIN), text.index(DOCS_END)
    return f"{text[:begin]}\n{docs_table()}\n{text[end:]}"


def derived_files(repo: Path) -> dict[Path, Callable[[str], str]]:
    return {repo / "config" / "schema.yaml": with_schema_lists, repo / "docs" / "method.md": with_docs_table}


def stale_files(repo: Path, write: bool = False) -> list[Path]:
    """The files whose derived text differs from the tables; ``write`` rewrites them."""
    stale = []
    for path, rewrite in derived_files(repo).items():
        text = path.read_text()
        if rewrite(text) != text:
            stale.append(path)
            if write:
                write_text(path, rewrite(text))
    return stale
