"""What a user gives beside a photo: a reference object and its box, and the foods' categories."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Mapping, Sequence

from ..errors import InputError
from ..segment.boxes import box_text, checked_box, parse_box, scaled_box
from ..user_inputs import text_lines


@dataclass(frozen=True)
class Reference:
    """An object of known size in a user's photo: its name, box (prepared-photo pixels) and size."""

    name: str
    box: str  # "x0,y0,x1,y1"
    size_m: float


def read_reference(
    ref_file: str | None, references: Mapping, original_size: Sequence[int], photo_size: Sequence[int]
) -> Reference | None:
    """``<name>.ref.txt``: an object of ``config/reference_objects.csv`` and its box in the original
    photo's pixels, e.g. ``coin_cny_1yuan 82,334,144,392``; None without the file."""
    if not ref_file:
        return None
    words = Path(ref_file).read_text().split()
    if len(words) != 2:
        raise InputError(
            f"reference file {ref_file}: write '<object> x0,y0,x1,y1' (an object of the reference-object "
            f"table, e.g. coin_cny_1yuan), got {' '.join(words)!r}",
            path=ref_file,
        )
    name, given = words
    if name not in references:
        raise InputError(f"reference file {ref_file}: {name!r} is not a known object ({', '.join(sorted(references))})", path=ref_file)
    box = scaled_box(parse_box(checked_box(given, ref_file, None, f"the {name} box")), original_size, photo_size)
    return Reference(name=name, box=box_text(box), size_m=float(references[name].size_m))


def read_category(category_file: str | None, default: str, food: int = 1) -> str:
    """The category of the photo's ``food``-th food from ``<name>.txt`` (the first word of its
    ``food``-th non-empty line: one line per food, in the order of the boxes), else ``default``."""
    lines = text_lines(category_file)
    if len(lines) >= food:
        return lines[food - 1][1].split()[0].lower()
    return default
