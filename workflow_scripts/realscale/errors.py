"""Errors that name the item, frame and file at fault."""

from __future__ import annotations

import errno
import os


class InputError(Exception):
    """Bad or missing input, with enough context for a user to find it.

    The message always names the file; ``item`` and ``frame`` are added by
    :func:`for_item` once the caller knows which item the file belongs to.
    """

    def __init__(
        self,
        message: str,
        *,
        path: str | os.PathLike | None = None,
        item: str | None = None,
        frame: str | None = None,
    ):
        self.message = message
        self.path = None if path is None else str(path)
        self.item = item
        self.frame = frame
        super().__init__(self._render())

    def _render(self) -> str:
        where = []
        if self.item is not None:
            where.append(f"item {self.item!r}")
        if self.frame is not None:
            where.append(f"frame {self.frame!r}")
        prefix = (", ".join(where) + ": ") if where else ""
        return prefix + self.message

    def for_item(self, item: str | None, frame: str | None = None) -> "InputError":
        """Return a copy tagged with the item/frame (keeps existing tags)."""
        return InputError(
            self.message,
            path=self.path,
            item=self.item or item,
            frame=self.frame or frame,
        )


class ConfigError(ValueError):
    """An invalid configuration value; the message names the key."""


class DiskFullError(OSError):
    """The disk (or quota) filled up while writing a file; the message names the file."""

    def __init__(self, path: str | os.PathLike):
        self.path = str(path)
        super().__init__(
            errno.ENOSPC,
            f"disk full (no space left on device) while writing {self.path}; "
            "nothing was written there: free some space and rerun",
            self.path,
        )

    def __str__(self) -> str:
        return self.strerror


def is_disk_full(exc: BaseException) -> bool:
    return isinstance(exc, OSError) and exc.errno in (errno.ENOSPC, errno.EDQUOT)
