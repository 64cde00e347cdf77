"""Each rule's code digest covers its script and every local module the script imports."""

from __future__ import annotations

import ast
import re
from pathlib import Path

import pytest

from realscale.code_digest import CodeGraph, imported_names, import_statements

REPO = Path(__file__).resolve().parents[1]
SCRIPTS = REPO / "workflow_scripts"

# A fake scripts folder: a script, a helper beside it, and a package with a subpackage.
FAKE = {
    "script.py": "import os\nimport numpy as np\nfrom pkg import a\nimport helper\n",
    "helper.py": "def run():\n    import pkg.sub.e  # inside a function\n",
    "pkg/__init__.py": "",
    "pkg/a.py": "from .b import thing\n",
    "pkg/b.py": "thing = 1\n\n\ndef late():\n    from . import c\n",
    "pkg/c.py": "from pkg import a  # a -> b -> c -> a: a cycle\n",
    "pkg/d.py": "import io  # the standard library, not a local io.py\n",
    "pkg/io.py": "",
    "pkg/sub/__init__.py": "from ..d import anything\n",
    "pkg/sub/e.py": "from .. import c\n",
    "pkg/unused.py": "import pkg.a\n",
    "lonely.py": "from pkg.a import thing\n",
}


@pytest.fixture
def fake(tmp_path) -> Path:
    for name, source in FAKE.items():
        path = tmp_path / name
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(source)
    return tmp_path.resolve()


def _names(graph: CodeGraph, script: Path) -> list[str]:
    return [path.relative_to(graph.root).as_posix() for path in graph.closure(script)]


def test_imported_names_resolves_relative_imports_against_the_package():
    source = "from . import x\nfrom ..y import z\nfrom .w import *\nimport a.b\nfrom c import d\n"
    assert imported_names(source, "p.q") == {"p.q", "p.q.x", "p.y", "p.y.z", "p.q.w", "a.b", "c", "c.d"}
    # Beyond the top of the tree (as Python would refuse it): nothing.
    assert imported_names("from ... import x\n", "p.q") == set()
    assert imported_names("from . import x\n", "") == set()


def test_import_statements_follow_parentheses_and_backslashes_and_skip_prose():
    source = (
        '"""A docstring.\n\nfrom the photo, import nothing (prose\n"""\n'
        "from .base import (\n    A,\n    B,  # a comment\n)\n"
        "import a, \\\n    b\n"
        "x = 1\n"
    )
    prose, *statements = import_statements(source)
    assert prose.startswith("from the photo")  # it runs on to the end, never parses, and is skipped
    assert statements == ["from .base import (\n    A,\n    B,  # a comment\n)", "import a, \\\n    b"]
    assert imported_names(source, "p") == {"p.base", "p.base.A", "p.base.B", "a", "b"}


def test_imported_names_finds_imports_inside_functions_classes_and_branches():
    source = (
        "def f():\n    import a\n"
        "class K:\n    def g(self):\n        from b import c\n"
        "try:\n    import d\nexcept ImportError:\n    import e\n"
        "if True:\n    with open('x'):\n        import f as g\n"
    )
    assert imported_names(source, "") == {"a", "b", "b.c", "d", "e", "f"}


def test_closure_is_transitive_through_relative_function_level_and_cyclic_imports(fake):
    graph = CodeGraph(fake)
    assert _names(graph, fake / "script.py") == [
        "helper.py",
        "pkg/__init__.py",
        "pkg/a.py",
        "pkg/b.py",
        "pkg/c.py",
        "pkg/d.py",
        "pkg/sub/__init__.py",
        "pkg/sub/e.py",
        "script.py",
    ]
    # from pkg.a import thing runs pkg/__init__.py, then pkg/a.py and what that imports.
    assert _names(graph, fake / "lonely.py") == [
        "lonely.py", "pkg/__init__.py", "pkg/a.py", "pkg/b.py", "pkg/c.py",
    ]


def test_digest_changes_exactly_when_a_reached_module_changes(fake):
    before = CodeGraph(fake).digest(fake / "script.py")
    (fake / "pkg/unused.py").write_text("import pkg.b\n# not reached from script.py\n")
    (fake / "pkg/io.py").write_text("# shadows nothing: pkg/d.py imports the standard io\n")
    assert CodeGraph(fake).digest(fake / "script.py") == before

    (fake / "pkg/sub/e.py").write_text("from .. import c\n# reached only through helper's function\n")
    after = CodeGraph(fake).digest(fake / "script.py")
    assert after != before and len(after) == 16

    lonely = CodeGraph(fake).digest(fake / "lonely.py")
    (fake / "pkg/c.py").write_text("from pkg import a\n# reached from lonely.py through a and b\n")
    assert CodeGraph(fake).digest(fake / "lonely.py") != lonely


def test_each_file_is_read_once_per_graph(fake, monkeypatch):
    graph = CodeGraph(fake)
    reads = []
    original = Path.read_bytes
    monkeypatch.setattr(Path, "read_bytes", lambda self: reads.append(self) or original(self))
    graph.digest(fake / "script.py")
    graph.digest(fake / "lonely.py")
    graph.digest(fake / "helper.py")
    assert len(reads) == len(set(reads)) == 10  # pkg/a.py, reached from all three, was read once
    assert fake / "pkg/a.py" in reads and fake / "lonely.py" in reads


# --------------------------------------------------------------------------- the real workflow


def _rule_blocks():
    """(file, rule name, block text) of every rule, checkpoint and ``use rule`` in rules/*.smk."""
    for smk in sorted((REPO / "rules").glob("*.smk")):
        text = smk.read_text()
        starts = [m for m in re.finditer(r"^(?:rule|checkpoint|use rule) (\w+)", text, re.M)]
        for here, after in zip(starts, [*starts[1:], None]):
            yield smk.name, here.group(1), text[here.start() : after.start() if after else len(text)]


def test_every_rule_with_a_script_carries_the_digest_of_that_script():
    checked = 0
    for smk, rule, block in _rule_blocks():
        script = re.search(r'^    script:\n        "([^"]+)"', block, re.M)
        code = re.findall(r'code=code_version_of\("([^"]+)"\)', block)
        if script:
            assert code == [script.group(1)], f"{smk}: rule {rule} runs {script.group(1)} but digests {code}"
            checked += 1
        else:
            assert code == [], f"{smk}: rule {rule} has no script: of its own but digests {code}"
    assert checked >= 20
    assert "code_version(" not in "".join(path.read_text() for path in (REPO / "rules").glob("*.smk"))


def _imports_by_full_parse(source: str, package: str) -> set[str]:
    """The reference: every Import node of the whole tree, as imported_names reports them."""
    names = set()
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Import):
            names.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            parts = package.split(".") if package else []
            base = ".".join([*parts[: len(parts) - node.level + 1], *([node.module] if node.module else [])])
            base = node.module if node.level == 0 else base
            names.update([base, *(f"{base}.{alias.name}" for alias in node.names)])
    return names


@pytest.mark.parametrize(
    "path", sorted(SCRIPTS.rglob("*.py")), ids=lambda p: p.relative_to(SCRIPTS).as_posix()
)
def test_imports_found_match_a_full_parse_of_every_workflow_module(path):
    """Only import statements are parsed, for speed; on our code that must miss nothing."""
    package = ".".join(path.parent.relative_to(SCRIPTS).parts)
    assert imported_names(path.read_text(), package) == _imports_by_full_parse(path.read_text(), package)


def test_train_and_predict_cover_the_modules_the_hand_kept_lists_left_out():
    graph = CodeGraph(SCRIPTS)
    for script in ("train.py", "predict.py"):
        reached = _names(graph, SCRIPTS / script)
        for module in ("realscale/__init__.py", "realscale/dataset.py", "realscale/references.py", "realscale/scale_model.py"):
            assert module in reached, (script, module)
    # The encoder is reached only by the embedding scripts, so editing it never retrains.
    assert "realscale/encoders.py" in _names(graph, SCRIPTS / "embed_item.py")
    assert "realscale/encoders.py" not in _names(graph, SCRIPTS / "train.py")


def test_the_segment_job_covers_the_segment_package_and_its_deferred_segmenters():
    graph = CodeGraph(SCRIPTS)
    reached = _names(graph, SCRIPTS / "segment_item.py")
    package = sorted(p.relative_to(SCRIPTS).as_posix() for p in (SCRIPTS / "realscale/segment").glob("*.py"))
    assert len(package) > 5 and set(package) <= set(reached)  # grabcut and sam are imported inside functions
