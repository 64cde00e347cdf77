"""A digest of the code a rule script runs: the script and every local module it imports.

Snakemake's code trigger sees a rule's own script but not the modules that script imports.
The workflow passes this digest as a rule param, so editing any module a rule reaches, however
indirectly, reruns that rule. The modules are found by reading the ``import`` statements
(``ast``, nothing is imported), followed transitively, so the list can never go stale.

A module is *local* when it resolves to a file under the scripts folder (``realscale`` and
its subpackages, and the rule scripts); everything else (numpy, torch, the standard library) is left out.
"""

from __future__ import annotations

import ast
import hashlib
import re
from pathlib import Path

#: Hex digits kept of the SHA-256: short enough to read in a param, long enough never to collide.
DIGEST_CHARS = 16


#: Files that decide where a job runs, never what it computes: editing them reruns nothing.
NOT_DIGESTED = ("realscale/worker.py",)

#: Where an import statement may start: a line whose first word is ``import`` or ``from``.
_STATEMENT_START = re.compile(r"^[ \t]*(?:import|from)[ \t(\\]", re.M)


def import_statements(source: str) -> list[str]:
    """The text of every logical line of ``source`` that starts with ``import`` or ``from``,
    at any depth (functions, classes, branches), continued through parentheses and backslashes.

    Finding them first and parsing only them keeps a whole library's digest to milliseconds; a
    full parse of every module costs a noticeable part of the workflow's start-up. The catch is
    an import that does not start its own line (``if x: import y``); ruff and black never write
    one, and tests/test_code_digest.py checks the library against a full parse.
    """
    return [
        source[match.start() : _logical_line_end(source, match.start())].strip()
        for match in _STATEMENT_START.finditer(source)
    ]


def _logical_line_end(source: str, begin: int) -> int:
    """Where the line starting at ``begin`` ends: a newline outside parentheses, not after ``\\``."""
    end = begin
    while True:
        newline = source.find("\n", end)
        end = len(source) if newline < 0 else newline
        line = source[begin:end]
        if newline < 0 or (line.count("(") <= line.count(")") and not line.rstrip().endswith("\\")):
            return end
        end += 1


def imported_names(source: str, package: str) -> set[str]:
    """Dotted names of every module ``source`` may import, anywhere in it (functions too).

    ``package`` is the package the module lives in ("" at the top level); it resolves relative
    imports. ``from a import b`` yields both ``a`` and ``a.b``, since ``b`` may be a submodule.
    Text that only looks like an import (prose in a docstring) does not parse and is skipped.
    """
    names: set[str] = set()
    for statement in import_statements(source):
        try:
            nodes = ast.parse(statement).body
        except SyntaxError:
            continue
        for node in nodes:
            if isinstance(node, ast.Import):
                names.update(alias.name for alias in node.names)
            elif isinstance(node, ast.ImportFrom):
                base = _absolute(node.module, node.level, package)
                if base is None:
                    continue
                if base:
                    names.add(base)
                names.update(
                    f"{base}.{alias.name}" if base else alias.name
                    for alias in node.names
                    if alias.name != "*"
                )
    return names


def _absolute(module: str | None, level: int, package: str) -> str | None:
    """The absolute name of ``from <level dots><module> import``; None when it leaves the tree."""
    if level == 0:
        return module or ""
    parts = package.split(".") if package else []
    if level > len(parts):
        return None
    parts = parts[: len(parts) - (level - 1)]
    if module:
        parts.append(module)
    return ".".join(parts)


class CodeGraph:
    """The local import graph under ``root`` (the folder on ``sys.path`` holding the scripts).

    Each file is read and parsed once per instance; build one per parse of the workflow.
    """

    def __init__(self, root: Path):
        self.root = Path(root).resolve()
        self._files: dict[str, Path | None] = {}
        self._edges: dict[Path, tuple[Path, ...]] = {}
        self._hashes: dict[Path, str] = {}
        self._digests: dict[Path, str] = {}

    def module_file(self, name: str) -> Path | None:
        """The file of local module ``name`` (``a/b.py`` or ``a/b/__init__.py``), or None."""
        if name not in self._files:
            base = self.root.joinpath(*name.split("."))
            found = None
            for candidate in (base.with_name(base.name + ".py"), base / "__init__.py"):
                if candidate.is_file():
                    found = candidate
                    break
            self._files[name] = found
        return self._files[name]

    def _name(self, path: Path) -> str:
        """A file's name in the digest: its path under ``root``, so a move changes the digest."""
        return (
            path.relative_to(self.root).as_posix() if path.is_relative_to(self.root) else path.name
        )

    def _package_of(self, path: Path) -> str:
        """The package a file's relative imports are resolved in ("" for a top-level script)."""
        folder = path.parent.relative_to(self.root)
        return ".".join(folder.parts)

    def imports(self, path: Path) -> tuple[Path, ...]:
        """The local files ``path`` imports directly, with the packages on the way (``a/__init__``)."""
        path = Path(path)
        if path not in self._edges:
            path = path.resolve()
        if path not in self._edges:
            source = path.read_bytes()
            self._hashes[path] = hashlib.sha256(source).hexdigest()
            package = self._package_of(path) if path.is_relative_to(self.root) else ""
            found: set[Path] = set()
            for name in imported_names(source.decode("utf-8"), package):
                parts = name.split(".")
                # Importing a.b.c runs a/__init__.py and a/b/__init__.py first.
                for depth in range(1, len(parts) + 1):
                    module = self.module_file(".".join(parts[:depth]))
                    if module is None:
                        break
                    found.add(module)
            found.discard(path)
            found = {module for module in found if self._name(module) not in NOT_DIGESTED}
            self._edges[path] = tuple(sorted(found))
        return self._edges[path]

    def closure(self, script: Path) -> list[Path]:
        """``script`` and every local file it reaches through imports, sorted (cycles are fine)."""
        start = Path(script).resolve()
        seen = {start}
        todo = [start]
        while todo:
            for module in self.imports(todo.pop()):
                if module not in seen:
                    seen.add(module)
                    todo.append(module)
        return sorted(seen)

    def digest(self, script: Path) -> str:
        """A short hash of the contents (and names) of ``script`` and everything it imports."""
        start = Path(script).resolve()
        if start not in self._digests:
            digest = hashlib.sha256()
            for path in self.closure(start):
                digest.update(f"{self._name(path)}:{self._hashes[path]}\n".encode())
            self._digests[start] = digest.hexdigest()[:DIGEST_CHARS]
        return self._digests[start]
