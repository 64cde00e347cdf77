"""The picture of a coloured real-scale mesh beside its photo (docs/method.md#colour), from a run.

    python benchmarks/colour_figure.py --run RUN [--item ITEM] [--out docs/coloured_mesh.png]

RUN is a finished run of the embedded default (synthfood). The item is a test item (by default the
first banana); its headline photo (cut around the food), its real-scale ``.glb`` from
``results/real_scale/`` and the pairwise prediction give the four panels: the photo, the mesh in
the paper's grey, and the mesh in its own colours seen from the photo's side and from behind (the
mirrored hidden side).
"""

from __future__ import annotations

import argparse
import sys
import tempfile
from dataclasses import replace
from pathlib import Path

import numpy as np
import pandas as pd
import trimesh
from PIL import Image, ImageDraw

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "workflow_scripts"))

from realscale.io import atomic_path, load_image  # noqa: E402
from realscale.mesh import load_mesh, normalize_canonical, vertex_colours  # noqa: E402
from realscale.render import RenderSettings, render_views  # noqa: E402

ENCODER, RECON = "efficientnet-lite0", "silhouette"
PANEL_PX = 224
# Two views 20 degrees above the rig's equator: azimuth 0 faces the photo's side, 180 the hidden one.
SETTINGS = RenderSettings(elevations_deg=(20.0,), n_views=2, resolution=PANEL_PX, samples=32, contact_sheet=False)
# The mesh's axes (x image right, y image up, z towards the photo's camera) turned so that the
# rig's azimuth-0 camera sees the photo's view upright: z -> X, x -> Y, y -> Z (a proper rotation).
PHOTO_VIEW = np.array([[0.0, 0.0, 1.0, 0.0], [1.0, 0.0, 0.0, 0.0], [0.0, 1.0, 0.0, 0.0], [0.0, 0.0, 0.0, 1.0]])


def headline_row(run: Path, item: str | None) -> pd.Series:
    """The pairwise prediction of ``item`` (by default the first banana of the test split)."""
    predictions = pd.read_csv(run / f"results/predictions/{ENCODER}/{RECON}/pairwise.csv", dtype={"item_id": str, "frame_id": str})
    headline = predictions[predictions.headline.astype(bool)].set_index("item_id", drop=False)
    if item is None:
        bananas = sorted(i for i in headline.index if i.startswith("banana"))
        item = bananas[0] if bananas else sorted(headline.index)[0]
    return headline.loc[item]


def mesh_views(glb: Path) -> list[np.ndarray]:
    """Grey from the photo's side, then coloured from the photo's side and from behind (RGB uint8)."""
    real = load_mesh(glb)
    canonical, _, _ = normalize_canonical(real.copy().apply_transform(PHOTO_VIEW))
    vertices, faces, colours = np.asarray(canonical.vertices), np.asarray(canonical.faces), vertex_colours(real)
    views = []
    with tempfile.TemporaryDirectory() as tmp:
        for colour in ("grey", "mesh"):
            out = Path(tmp) / colour
            render_views(vertices, faces, out, replace(SETTINGS, colour=colour), log=lambda _: None, colours=colours)
            views.append([load_image(path) for path in sorted(out.glob("view_*.png"))])
    return [views[0][0], *views[1]]


def food_crop(photo: np.ndarray, mask: np.ndarray, margin: float = 0.6) -> np.ndarray:
    """A square of the photo around the food's mask box, ``margin`` of its longest side on each side."""
    rows, cols = np.nonzero(mask)
    half = (1 + 2 * margin) * max(rows.ptp(), cols.ptp(), 8) / 2
    centre_r, centre_c = (rows.min() + rows.max()) / 2, (cols.min() + cols.max()) / 2
    r0, c0 = (max(0, int(centre - half)) for centre in (centre_r, centre_c))
    return photo[r0 : int(centre_r + half) + 1, c0 : int(centre_c + half) + 1]


def figure(photo: np.ndarray, views: list[np.ndarray], labels: list[str]) -> Image.Image:
    """The photo and the views side by side, each with its label underneath."""
    panels = [Image.fromarray(photo).resize((PANEL_PX, PANEL_PX)), *(Image.fromarray(v) for v in views)]
    label_px = 34
    sheet = Image.new("RGB", (PANEL_PX * len(panels), PANEL_PX + label_px), "white")
    draw = ImageDraw.Draw(sheet)
    for k, (panel, label) in enumerate(zip(panels, labels)):
        sheet.paste(panel, (k * PANEL_PX, 0))
        for line, text in enumerate(label.split("\n")):
            draw.text((k * PANEL_PX + 6, PANEL_PX + 3 + 15 * line), text, fill="black")
    return sheet


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--run", type=Path, required=True)
    parser.add_argument("--item")
    parser.add_argument("--out", type=Path, default=Path("docs/coloured_mesh.png"))
    args = parser.parse_args()
    row = headline_row(args.run, args.item)
    glb = args.run / f"results/real_scale/{ENCODER}/{RECON}/{row.item_id}.glb"
    photo = load_image(args.run / f"data/synthfood/{row.item_id}/photos/{row.frame_id}.png")
    mask = load_image(args.run / f"results/masks/provided/{row.item_id}/{row.frame_id}.png", mode="L") > 127
    extent_cm = 100 * float(np.max(trimesh.load(glb, force="mesh").extents))
    labels = [
        f"synthfood photo (around the food)\n{row.item_id}/{row.frame_id}",
        f"grey (the paper's renders)\n{extent_cm:.1f} cm across",
        f"photo colours, photo's side\nV_est {row.V_est_ml:.0f} mL",
        f"from behind (mirrored)\ntrue {row.gt_volume_ml:.0f} mL",
    ]
    with atomic_path(args.out) as tmp:
        figure(food_crop(photo, mask), mesh_views(glb), labels).save(tmp, optimize=True)
    print(f"{args.out}: {row.item_id} frame {row.frame_id}, {args.out.stat().st_size / 1000:.0f} kB")


if __name__ == "__main__":
    main()
