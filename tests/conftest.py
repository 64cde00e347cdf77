"""Shared pytest set-up: make the library importable and keep tests on few threads."""

from __future__ import annotations

import os
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "workflow_scripts"))
os.environ.setdefault("OMP_NUM_THREADS", "2")
