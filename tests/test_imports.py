"""The library's imports: no cycles, and the modules light rule scripts import stay light."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

from realscale.code_digest import CodeGraph, imported_names

SCRIPTS = Path(__file__).resolve().parents[1] / "workflow_scripts"
# Imported by the per-item jobs (segment, render, estimate) and by reading the food table;
# render_views reads its PLY without trimesh (bpy is the render job's own, needed package).
LIGHT_MODULES = ("realscale.foods", "realscale.io", "realscale.estimate.prepare", "realscale.estimate.given",
                 "realscale.segment.segmenters",
                 "realscale.segment.masks", "realscale.segment.boxes", "realscale.render", "realscale.features",
                 "realscale.encoder_runtime")
HEAVY_PACKAGES = ("torch", "trimesh", "matplotlib", "pandas", "cv2", "scipy")


def _import_graph() -> dict[Path, set[Path]]:
    """Module -> the local modules it imports, at any depth (functions too), not counting the
    packages a dotted import passes through (every submodule "imports" its package)."""
    graph = CodeGraph(SCRIPTS)
    edges = {}
    for path in sorted((SCRIPTS / "realscale").rglob("*.py")):
        package = ".".join(path.parent.relative_to(SCRIPTS).parts)
        found = {graph.module_file(name) for name in imported_names(path.read_text(), package)}
        edges[path.resolve()] = {f.resolve() for f in found if f is not None} - {path.resolve()}
    return edges


def test_the_library_has_no_import_cycles():
    edges = _import_graph()
    state: dict[Path, str] = {}
    cycles = []

    def visit(module: Path, trail: list[Path]) -> None:
        state[module] = "open"
        for target in sorted(edges.get(module, ())):
            if state.get(target) == "open":
                loop = trail[trail.index(target) :] + [target]
                cycles.append(" -> ".join(p.relative_to(SCRIPTS).as_posix() for p in loop))
            elif target not in state:
                visit(target, trail + [target])
        state[module] = "done"

    for module in edges:
        if module not in state:
            visit(module, [module])
    assert not cycles


def test_light_modules_import_no_heavy_package():
    code = (
        f"import sys; import {', '.join(LIGHT_MODULES)}; "
        f"print(' '.join(p for p in {HEAVY_PACKAGES!r} if p in sys.modules))"
    )
    loaded = subprocess.run([sys.executable, "-c", code], cwd=SCRIPTS, capture_output=True, text=True, check=True)
    assert loaded.stdout.split() == []


def test_the_snakefile_parse_imports_no_mesh_or_model_package():
    """The rule files import these on every parse, dry runs included: trimesh alone is ~1.5 s."""
    found = set()
    for path in (SCRIPTS.parent / "rules").glob("*.smk"):
        for module, name in re.findall(r"^from (realscale[.\w]*) import (\w+)", path.read_text(), re.M):
            found.add(f"{module}.{name}" if module == "realscale" else module)
    assert {"realscale.plan", "realscale.user_inputs", "realscale.versions"} <= found
    parse_modules = sorted(found)
    heavy = ("torch", "trimesh", "matplotlib", "cv2", "bpy")
    code = (
        f"import sys; import {', '.join(parse_modules)}; "
        f"print(' '.join(p for p in {heavy!r} if p in sys.modules))"
    )
    loaded = subprocess.run([sys.executable, "-c", code], cwd=SCRIPTS, capture_output=True, text=True, check=True)
    assert loaded.stdout.split() == []
