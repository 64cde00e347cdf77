"""Logging set-up for rule scripts: progress to the rule's log file and to stderr."""

from __future__ import annotations

import contextlib
import logging
import sys
from pathlib import Path
from typing import Iterator

from .errors import ConfigError, DiskFullError, InputError


def configure(log_path: str | None, name: str) -> logging.Logger:
    """Send INFO and above to ``log_path`` (created) and to stderr."""
    handlers: list[logging.Handler] = [logging.StreamHandler(sys.stderr)]
    if log_path:
        Path(log_path).parent.mkdir(parents=True, exist_ok=True)
        handlers.append(logging.FileHandler(log_path, mode="w"))
    logging.basicConfig(
        level=logging.INFO,
        format="%(asctime)s %(name)s %(levelname)s %(message)s",
        handlers=handlers,
        force=True,
    )
    return logging.getLogger(name)


@contextlib.contextmanager
def reported_errors(logger: logging.Logger) -> Iterator[None]:
    """Turn bad-input (and disk-full) errors into one clear log line and a non-zero exit, not a traceback."""
    try:
        yield
    except (InputError, ConfigError, DiskFullError) as exc:
        logger.error("%s", exc)
        raise SystemExit(f"ERROR: {exc}") from None
