"""Packages that only some settings need, imported on first use: an encoder family, SAM, the
ONNX export and runtime. The rest of the library imports without them, and a setting that needs
a missing one gets an error saying what to install."""

from __future__ import annotations

import importlib
from types import ModuleType


def optional_import(module: str, missing: str, error: type[Exception] = RuntimeError) -> ModuleType:
    """``module``, imported now; ``error(missing)`` where it is not installed."""
    try:
        return importlib.import_module(module)
    except ImportError as exc:
        raise error(missing) from exc
