"""The files a user puts in ``inputs/``: photos, their side photos, and the files beside them.

``<name>.<ext>`` is a photo to estimate; ``<name>.side.<ext>`` a side photo of its food;
``<name>.mask.png``, ``<name>.box.txt`` (one food box per line), ``<name>.txt`` (one category per
line) and ``<name>.ref.txt`` (a reference object and its box) override what the workflow would
find. A photo's k-th food (k >= 2, largest first) is estimated as the unit ``<name>~<k>``.
Light to import: the workflow's parse reads it.
"""

from __future__ import annotations

from pathlib import Path
from typing import Mapping

from .errors import ConfigError
from .layout import ID_REGEX, check_item_id

#: Photo names never hold the mark (:func:`check_item_id`), so units and photos cannot collide.
UNIT_MARK = "~"
UNIT_REGEX = rf"{ID_REGEX}(?:{UNIT_MARK}[0-9]+)?"

PHOTO_SUFFIXES = (".png", ".jpg", ".jpeg", ".heic", ".heif", ".tif", ".tiff", ".webp", ".bmp")
#: ``<name>.side.<ext>`` beside ``<name>.<ext>`` is a side photo of the same food.
SIDE_SUFFIX = ".side"
#: What each file beside a photo gives, by the suffix that follows the photo's name.
BESIDE = {"mask": ".mask.png", "box": ".box.txt", "category": ".txt", "ref": ".ref.txt"}


def food_unit(photo: str, index: int) -> str:
    """The estimate unit of ``photo``'s ``index``-th food (1-based)."""
    return photo if index == 1 else f"{photo}{UNIT_MARK}{index}"


def unit_parts(unit: str) -> tuple[str, int]:
    """``(photo, index)`` of an estimate unit: ``"lunch~2"`` -> ``("lunch", 2)``, ``"lunch"`` -> ``("lunch", 1)``."""
    photo, mark, index = unit.partition(UNIT_MARK)
    if not mark:
        return unit, 1
    if not index.isdigit() or int(index) < 2:
        raise ValueError(f"estimate {unit!r}: after {UNIT_MARK!r} comes the food's number, 2 or more")
    return photo, int(index)


def beside(photo: str, kind: str, folder: str = "inputs") -> str | None:
    """The ``kind`` file (:data:`BESIDE`) beside ``photo`` in ``folder``, or None where there is none."""
    path = Path(folder) / f"{photo}{BESIDE[kind]}"
    return str(path) if path.is_file() else None


def given_files(photo: str, folder: str = "inputs") -> dict[str, str]:
    """Every file beside ``photo`` in ``folder``, by kind (:data:`BESIDE`)."""
    return {kind: path for kind in BESIDE if (path := beside(photo, kind))}


def text_lines(path: str | None) -> list[tuple[int, str]]:
    """``(line number, stripped text)`` of each non-empty line of a text file; [] without one."""
    if not path or not Path(path).is_file():
        return []
    lines = Path(path).read_text().splitlines()
    return [(number, line.strip()) for number, line in enumerate(lines, start=1) if line.strip()]


def _all_photos(folder: str) -> dict[str, str]:
    root = Path(folder)
    if not root.is_dir():
        return {}
    photos = {}
    for path in sorted(root.iterdir()):
        if path.suffix.lower() not in PHOTO_SUFFIXES or path.name.lower().endswith(BESIDE["mask"]):
            continue
        name = check_item_id(path.stem, source=str(path))
        if name in photos:
            raise ConfigError(f"two photos named {name!r} in {folder}: {photos[name]} and {path}")
        photos[name] = str(path)
    return photos


def _is_side(name: str, photos: Mapping[str, str]) -> bool:
    return name.endswith(SIDE_SUFFIX) and name[: -len(SIDE_SUFFIX)] in photos


def discover_inputs(folder: str) -> tuple[dict[str, str], dict[str, str]]:
    """``({name: path}, {name: side path})``, from one listing of ``folder``: the photos to estimate
    (``<name>.mask.png`` masks are not photos, nor ``<name>.side.<ext>`` side photos of another),
    and the side photo of each photo that has one."""
    photos = _all_photos(folder)
    sides = [name for name in photos if _is_side(name, photos)]  # in name order, as the photos
    return (
        {name: path for name, path in photos.items() if name not in sides},
        {name[: -len(SIDE_SUFFIX)]: photos[name] for name in sides},
    )
