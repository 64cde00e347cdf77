"""Per-item input checks: the gate between a dataset and everything that learns from it.

Each item's photos, given masks and ground-truth mesh are read once, up front, and
every problem is recorded (item, frame, file, message), never raised: the check of one
item does not depend on any setting. The item sheets then refuse the dataset, naming
every bad file, or with ``dataset.skip_invalid`` leave those items out and list them.

The checks run inside the item-sheets job (one process, not one per item). Each item's
record, ``results/checks/{item}.json``, keeps the size and modification time of every
file it read, so a later run re-reads only the items whose files changed.
"""

from __future__ import annotations

import os
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Callable, Iterable, Mapping, Sequence

import pandas as pd

from .errors import InputError
from .io import load_image, read_json, write_csv, write_json
from .layout import gate_paths
from .mesh import check_mesh, load_mesh, open_edge_count
from .segment.masks import load_mask, validate_mask

CHECK_VERSION = "1"
EXCLUDED_COLUMNS = ["item_id", "category", "split", "frame_id", "path", "reason"]


@dataclass(frozen=True)
class Problem:
    item_id: str
    frame_id: str
    path: str
    message: str

    def describe(self) -> str:
        frame = f" frame {self.frame_id!r}" if self.frame_id else ""
        where = "" if self.path in self.message else f" ({self.path})"
        return f"item {self.item_id!r}{frame}: {self.message}{where}"


def _recorded(item_id: str, frame_id: str, path: str, check: Callable[[], object], problems: list[Problem]) -> None:
    try:
        check()
    except InputError as exc:
        problems.append(Problem(item_id, frame_id, str(exc.path or path), exc.message))


def check_photo(path: str) -> None:
    load_image(path)


def check_given_mask(path: str) -> None:
    validate_mask(load_mask(path), path)


def check_gt_mesh(path: str) -> float:
    """A ground-truth mesh must load and be closed: its volume *is* the label."""
    mesh = load_mesh(path)
    mesh.merge_vertices()
    if not mesh.is_watertight:
        open_edges = open_edge_count(mesh)
        raise InputError(
            f"ground-truth mesh {path} is not watertight ({open_edges} open edges), "
            "so its volume cannot be trusted as the label",
            path=path,
        )
    return check_mesh(mesh, path)


def check_item(
    item_id: str,
    frame_ids: Sequence[str],
    photo_paths: Sequence[str],
    mask_paths: Sequence[str] = (),
    gt_mesh: str | None = None,
) -> dict:
    """Every problem with one item's inputs; ``{"ok": True}`` when there are none."""
    problems: list[Problem] = []
    for frame, photo in zip(frame_ids, photo_paths):
        _recorded(item_id, frame, photo, lambda: check_photo(photo), problems)
    for frame, mask in zip(frame_ids, mask_paths):
        _recorded(item_id, frame, mask, lambda: check_given_mask(mask), problems)
    if gt_mesh:
        _recorded(item_id, "", gt_mesh, lambda: check_gt_mesh(gt_mesh), problems)
    return {
        "item_id": item_id,
        "ok": not problems,
        "problems": [asdict(p) for p in problems],
        "version": CHECK_VERSION,
    }


def file_stamps(paths: Iterable[str]) -> dict[str, list[int] | None]:
    """(size, mtime in ns) of each file, None where it is missing: what says a file changed."""
    stamps: dict[str, list[int] | None] = {}
    for path in paths:
        try:
            st = os.stat(path)
        except OSError:
            stamps[path] = None
        else:
            stamps[path] = [st.st_size, st.st_mtime_ns]
    return stamps


def _earlier_record(path: Path) -> dict | None:
    """The record an earlier run left, or None (none, or one that is not a JSON object: checked again)."""
    try:
        record = read_json(path)
    except InputError:
        return None
    return record if isinstance(record, dict) else None


def checked_items(
    items: Sequence[Mapping], record_dir: str | os.PathLike, version: str, log: Callable[[str], None] = print
) -> list[dict]:
    """Every item's check record, re-reading only the items whose files (or the checks' ``version``) changed.

    ``items`` are as :func:`gate_paths` takes them. A record is written to
    ``record_dir/{item}.json`` beside the stamps of the files it read.
    """
    records, fresh = [], 0
    for item in items:
        path = Path(record_dir) / f"{item['item_id']}.json"
        stamps = file_stamps(gate_paths(item))
        earlier = _earlier_record(path)
        if earlier and earlier.get("version") == version and earlier.get("files") == stamps:
            records.append(earlier)
            continue
        record = check_item(item["item_id"], item["frame_ids"], item["photos"], item.get("masks") or (),
                            item.get("gt_mesh"))
        record.update(version=version, files=stamps)
        write_json(path, record)
        records.append(record)
        fresh += 1
        if fresh % 100 == 0:
            log(f"checked {fresh} items so far")
    log(f"input checks: {fresh} item(s) read, {len(items) - fresh} unchanged since their last check")
    return records


def problems_of(records: Iterable[Mapping]) -> list[Problem]:
    return [Problem(**p) for record in records for p in record["problems"]]


def refuse(problems: Sequence[Problem]) -> None:
    """Raise one InputError naming every problem (strict mode); nothing when there is none."""
    if problems:
        items = sorted({p.item_id for p in problems})
        listing = "\n  ".join(p.describe() for p in problems)
        raise InputError(
            f"{len(problems)} problem(s) with the inputs of {len(items)} item(s):\n  {listing}\n"
            "Fix or remove the file; or set dataset.skip_invalid: true (for one run, in a file "
            "given with --configfile) to leave the item out and list it in results/failed_items.csv",
            item=problems[0].item_id,
            path=problems[0].path,
        )


def gate_items(
    items: pd.DataFrame, frames: pd.DataFrame, records: Iterable[Mapping], skip_invalid: bool, log=print
) -> tuple[pd.DataFrame, pd.DataFrame, pd.DataFrame]:
    """(items, frames, excluded): the sheets without the items whose check found problems.

    Without ``skip_invalid`` any problem is refused instead (:func:`refuse`).
    """
    problems = problems_of(records)
    if not skip_invalid:
        refuse(problems)
    bad = sorted({p.item_id for p in problems})
    for problem in problems:
        log(f"excluded: {problem.describe()}")
    info = items.set_index("item_id")
    excluded = pd.DataFrame(
        [
            {
                "item_id": p.item_id,
                "category": info.category.get(p.item_id, ""),
                "split": info.split.get(p.item_id, ""),
                "frame_id": p.frame_id,
                "path": p.path,
                "reason": p.message,
            }
            for p in problems
        ],
        columns=EXCLUDED_COLUMNS,
    )
    if bad:
        log(f"{len(bad)} of {len(items)} items excluded for bad input: {', '.join(bad)}")
    return items[~items.item_id.isin(bad)], frames[~frames.item_id.isin(bad)], excluded


def write_usable_items(item_sheet: str | os.PathLike, out_path: str | os.PathLike) -> int:
    """The id and split of every item of ``item_sheet`` (the gated results/items.csv), written
    atomically to ``out_path``: the usable_items checkpoint's table. Returns their count."""
    usable = pd.read_csv(item_sheet, usecols=["item_id", "split"], dtype=str)
    write_csv(out_path, usable)
    return len(usable)
