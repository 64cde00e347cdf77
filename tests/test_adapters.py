"""Dataset adapters on tiny copies of each layout (tests/adapter_layouts.py): rows, volumes, splits, bad input."""

from __future__ import annotations

import shutil
from collections import Counter
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

import adapter_layouts as layouts
from realscale import adapters
from realscale.adapters import ScanSettings
from realscale.adapters.base import pick_evenly, stratified_split_count
from realscale.layout import ItemFiles
from realscale.errors import ConfigError, InputError

SETTINGS = ScanSettings(frames_per_item=2, seed=0, test_fraction=0.5)
SKIPPING = ScanSettings(frames_per_item=2, seed=0, test_fraction=0.5, skip_invalid=True)


def measured(name: str, cfg: dict, settings: ScanSettings = SETTINGS, log=print) -> tuple[adapters.DatasetScan, pd.DataFrame]:
    found = adapters.scan(name, cfg, settings, log)
    return found, adapters.measure_all(found, cfg, log=log).set_index("item_id")


def assert_sheet_matches_solids(found: adapters.DatasetScan, items: pd.DataFrame) -> None:
    assert sorted(items.index) == sorted(layouts.SOLIDS)
    for item, (category, _, _) in layouts.SOLIDS.items():
        assert items.loc[item, "category"] == category
        assert items.loc[item, "gt_volume_ml"] == pytest.approx(layouts.volume_ml(item), rel=0.005), item
    # Stratified: each category has one test and one training item.
    for category, group in found.items.groupby("category"):
        assert sorted(group.split) == ["test", "train"], category
    assert Counter(found.frames.item_id) == {item: 2 for item in layouts.SOLIDS}
    assert sorted(found.frames.frame_id.unique()) == ["f00", "f01"]


# --------------------------------------------------------------------------- metafood3d


def test_metafood3d_rows_volumes_energy_and_typo_match(tmp_path):
    root = layouts.metafood3d(tmp_path)
    lines = []
    found, items = measured("metafood3d", {"root": str(root)}, log=lines.append)
    assert_sheet_matches_solids(found, items)
    # The closed mesh agrees with the workbook, whichever way up the scan was (odd items are flipped).
    for item in layouts.SOLIDS:
        assert items.loc[item, "mesh_volume_ml"] == pytest.approx(layouts.volume_ml(item), rel=0.005), item
        assert items.loc[item, "mesh_repair"] == "base_closed"
    assert list(items.loc[["tofu_1", "tofu_2", "carrot_1", "carrot_8"], "z_flipped"]) == [False, True, False, True]
    # Swapped names: the category came from Object_name, the id from Food_Type.
    assert items.loc["carrot_8", "density_g_per_ml"] == pytest.approx(0.8, rel=1e-3)
    assert items.loc["carrot_8", "kcal_per_g"] == pytest.approx(1.5)
    text = "\n".join(lines)
    assert "'carrrot_8' matched folder 'carrot_8'" in text
    assert "ghost_1" in text and "1 workbook row(s) match no mesh folder" in text
    for item in layouts.SOLIDS:  # one disagreement line per item
        assert any(line.startswith(f"{item}: workbook") and "%" in line for line in lines), item


def test_metafood3d_picks_evenly_and_keeps_source_names(tmp_path):
    root = layouts.metafood3d(tmp_path)
    found = adapters.scan("metafood3d", {"root": str(root)}, SETTINGS)
    tofu = found.frames[found.frames.item_id == "tofu_1"]
    assert list(tofu.source_frame) == ["0", "2"]  # 2 of its 3 frames, spread out
    assert all(Path(m).parent.name == "masks" and Path(m).stem == Path(p).stem for p, m in zip(tofu.source_photo, tofu.source_mask))
    assert not any("depth" in p for p in found.frames.source_photo)


def test_metafood3d_split_file_and_exact_test_count(tmp_path):
    root = layouts.metafood3d(tmp_path)
    split_file = tmp_path / "test_ids.txt"
    split_file.write_text("tofu_2\nbun_1\n")
    found = adapters.scan("metafood3d", {"root": str(root), "split_file": str(split_file)}, SETTINGS)
    assert sorted(found.items.item_id[found.items.split == "test"]) == ["bun_1", "tofu_2"]
    found = adapters.scan("metafood3d", {"root": str(root), "test_items": 3}, SETTINGS)
    test = found.items[found.items.split == "test"]
    assert len(test) == 3 and sorted(test.category) == ["bun", "carrot", "tofu"]
    split_file.write_text("nosuch_9\n")
    with pytest.raises(InputError, match="nosuch_9"):
        adapters.scan("metafood3d", {"root": str(root), "split_file": str(split_file)}, SETTINGS)


def test_paper_sized_split_is_exact_and_stratified():
    sizes = {f"cat{i:02d}": n for i, n in enumerate([8, 12, 30, 45, 60, 9, 22, 17, 100, 80, 64, 70, 50, 40, 30])}
    ids = [f"{c}_{k}" for c, n in sizes.items() for k in range(n)]
    cats = [i.rsplit("_", 1)[0] for i in ids]
    assert len(ids) == 637
    split = stratified_split_count(ids, cats, seed=3, n_test=102)
    assert Counter(split) == {"train": 535, "test": 102}
    for category, n in sizes.items():
        n_test = sum(s == "test" for s, c in zip(split, cats) if c == category)
        assert 1 <= n_test < n
        assert abs(n_test - 102 * n / 637) < 1.0 + 1e-9, category  # proportional within rounding
    assert split == stratified_split_count(list(reversed(ids)), list(reversed(cats)), seed=3, n_test=102)[::-1]
    assert split != stratified_split_count(ids, cats, seed=4, n_test=102)


def test_metafood3d_missing_root(tmp_path):
    with pytest.raises(InputError, match=r"MetaFood3D root .*nowhere.* does not exist"):
        adapters.scan("metafood3d", {"root": str(tmp_path / "nowhere")}, SETTINGS)


def test_metafood3d_missing_workbook_column(tmp_path):
    root = layouts.metafood3d(tmp_path, drop_column="Volume")
    with pytest.raises(InputError, match=r"complete_dataset_nutrition_v2.xlsx lacks column\(s\) \['Volume'\]"):
        adapters.scan("metafood3d", {"root": str(root)}, SETTINGS)


def test_metafood3d_category_without_meshes_errors_or_is_skipped(tmp_path):
    root = layouts.metafood3d(tmp_path)
    for obj in (root / "3D_Mesh" / "bun").glob("*/*.obj"):
        obj.unlink()
    with pytest.raises(InputError, match=r"category folder .*3D_Mesh/bun holds no meshes"):
        adapters.scan("metafood3d", {"root": str(root)}, SETTINGS)
    lines = []
    found = adapters.scan("metafood3d", {"root": str(root)}, SKIPPING, lines.append)
    assert "bun" not in set(found.items.category) and len(found.items) == 4
    assert len(found.skipped) == 1 and "holds no meshes" in found.skipped.reason[0]
    assert any("skipped (dataset.skip_invalid)" in line for line in lines)
    assert "1 skipped" in found.notes[0]


def test_metafood3d_item_problems_name_the_item(tmp_path):
    root = layouts.metafood3d(tmp_path, typo=False)
    shutil.copy(next((root / "3D_Mesh/tofu/tofu_1").glob("*.obj")), root / "3D_Mesh/tofu/tofu_1/second.obj")
    with pytest.raises(InputError, match=r"item 'tofu_1': mesh folder .*tofu_1 holds 2 .obj files"):
        adapters.scan("metafood3d", {"root": str(root)}, SETTINGS)
    (root / "3D_Mesh/tofu/tofu_1/second.obj").unlink()
    (root / "RGBD_videos/bun/bun_2/masks/1.png").unlink()
    with pytest.raises(InputError, match=r"item 'bun_2', frame 'f01': frame .*original/1.png has no mask"):
        adapters.scan("metafood3d", {"root": str(root)}, SETTINGS)
    found = adapters.scan("metafood3d", {"root": str(root)}, ScanSettings(frames_per_item=1, skip_invalid=True), print)
    assert len(found.items) == 5 and list(found.skipped.item_id) == ["bun_2"]
    with pytest.raises(InputError, match=r"item 'bun_1': has 2 photo\(s\) .* fewer than dataset.frames_per_item = 3"):
        adapters.scan("metafood3d", {"root": str(root)}, ScanSettings(frames_per_item=3))


# --------------------------------------------------------------------------- omniobject3d


@pytest.mark.parametrize("frames", ["blender_renders", "videos"])
def test_omniobject3d_rows_and_millimetre_volumes(tmp_path, frames):
    root = layouts.omniobject3d(tmp_path)
    found, items = measured("omniobject3d", {"root": str(root), "frames": frames})
    assert_sheet_matches_solids(found, items)
    assert items.loc["tofu_2", "mesh_repair"] == "holes_filled"  # the scan with a hole is flagged
    assert set(items.drop(index="tofu_2").mesh_repair) == {"none"}
    if frames == "blender_renders":
        assert all(c.endswith(".png") and "transforms.json#" in c for c in found.frames.source_camera)
        assert set(found.frames.source_mask) == {""}  # the mask is the render's alpha
    else:
        assert all("/standard/matting/" in m for m in found.frames.source_mask)


def test_omniobject3d_voxel_fallback_is_flagged(tmp_path):
    root = layouts.omniobject3d(tmp_path)
    # A 96-edge hole (the whole bottom of a cylinder) is too big to cap: the volume comes from voxels.
    mesh = layouts.solid("carrot_8", open_base=True)
    mesh.apply_scale(1000.0)
    layouts.export(mesh, root / "raw_scans/carrot/carrot_8/Scan/Scan.obj")
    _, items = measured("omniobject3d", {"root": str(root)})
    assert items.loc["carrot_8", "mesh_repair"] == "voxel_remesh"
    assert items.loc["carrot_8", "gt_volume_ml"] == pytest.approx(layouts.volume_ml("carrot_8"), rel=0.1)


def test_omniobject3d_wrong_units_are_refused(tmp_path):
    root = layouts.omniobject3d(tmp_path)
    with pytest.raises(InputError, match=r"is \d+(\.\d+)? m across in its declared units 'm'.*wrong units\? as mm"):
        measured("omniobject3d", {"root": str(root), "mesh_units": "m"})
    found = adapters.scan("omniobject3d", {"root": str(root), "mesh_units": "m"}, SETTINGS)
    lines = []
    items = adapters.measure_all(found, {}, skip_invalid=True, log=lines.append)
    assert items.empty and "6 item(s) skipped while measuring meshes" in lines


def test_omniobject3d_missing_root_and_empty_category(tmp_path):
    with pytest.raises(InputError, match="OmniObject3D root"):
        adapters.scan("omniobject3d", {"root": str(tmp_path / "none")}, SETTINGS)
    root = layouts.omniobject3d(tmp_path)
    shutil.rmtree(root / "raw_scans/carrot/carrot_1/Scan")
    shutil.rmtree(root / "raw_scans/carrot/carrot_8/Scan")
    with pytest.raises(InputError, match=r"raw_scans/carrot holds no meshes"):
        adapters.scan("omniobject3d", {"root": str(root)}, SETTINGS)
    found = adapters.scan("omniobject3d", {"root": str(root)}, SKIPPING, print)
    assert len(found.items) == 4 and len(found.skipped) == 1


# --------------------------------------------------------------------------- meshes_csv


def test_meshes_csv_units_and_volumes(tmp_path):
    csv = layouts.meshes_csv(tmp_path)
    found, items = measured("meshes_csv", {"csv": str(csv)})
    assert_sheet_matches_solids(found, items)
    assert items.loc["bun_1", "gt_volume_ml"] == float(f"{layouts.volume_ml('bun_1'):.3f}")  # from the CSV
    assert set(found.items.has_plate) == {True}  # photographed on the synthfood scene
    assert set(found.frames.source_photo) == {""}


def test_textured_scans_are_staged_with_their_colours(tmp_path):
    """An OBJ whose MTL names its texture, and bare UVs with the texture in meshes_csv's ``texture``
    column: the staged mesh.ply holds the texture's colours (red where x > 0, blue elsewhere)."""
    import trimesh

    from realscale.adapters import stage

    layouts.textured_ball(tmp_path / "meshes", "with_mtl", form="obj")
    layouts.textured_ball(tmp_path / "meshes", "bare", form="obj_bare")
    layouts.export(trimesh.creation.icosphere(radius=0.03), tmp_path / "meshes" / "plain.ply")
    (tmp_path / "meshes.csv").write_text(
        "item_id,category,mesh_path,texture\n"
        "with_mtl,tomato,meshes/with_mtl.obj,\nbare,tomato,meshes/bare.obj,meshes/bare.png\nplain,tomato,meshes/plain.ply,\n"
    )
    found = adapters.scan("meshes_csv", {"csv": str(tmp_path / "meshes.csv")}, SETTINGS)
    for item in found.items.to_dict("records"):
        out = tmp_path / "data" / item["item_id"]
        stage.stage_mesh_files("meshes_csv", item, {}, str(out / "mesh.ply"), str(out / "mesh.json"))
        mesh = trimesh.load(out / "mesh.ply", process=False)
        if item["item_id"] == "plain":
            assert mesh.visual.kind is None
            continue
        colours, x = np.asarray(mesh.visual.vertex_colors)[:, :3], mesh.vertices[:, 0]
        assert (colours[x > 0.003] == layouts.TEXTURE_RED).all() and (colours[x < -0.003] == layouts.TEXTURE_BLUE).all()


def test_meshes_csv_refuses_an_apple_seven_metres_across(tmp_path):
    units = dict(layouts.UNITS, tofu_2="m")  # stored in cm, declared as metres
    csv = layouts.meshes_csv(tmp_path, units=units)
    with pytest.raises(InputError, match=r"item 'tofu_2': mesh .*tofu_2.ply is 9 m across in its declared units 'm'.*as cm it would be 0.09 m"):
        measured("meshes_csv", {"csv": str(csv)})


def test_meshes_csv_bad_rows(tmp_path):
    with pytest.raises(InputError, match=r"CSV .*absent.csv \(dataset.meshes_csv.csv\) is missing"):
        adapters.scan("meshes_csv", {"csv": str(tmp_path / "absent.csv")}, SETTINGS)
    csv = layouts.meshes_csv(tmp_path)
    (tmp_path / "meshes" / "carrot_1.ply").unlink()
    with pytest.raises(InputError, match=r"item 'carrot_1': mesh .*carrot_1.ply \(row 4 of .*meshes.csv\) is missing"):
        adapters.scan("meshes_csv", {"csv": str(csv)}, SETTINGS)
    bad = tmp_path / "bad.csv"
    bad.write_text("item_id,mesh_path\na,b.ply\n")
    with pytest.raises(InputError, match=r"lacks column\(s\) \['category'\]"):
        adapters.scan("meshes_csv", {"csv": str(bad)}, SETTINGS)
    bad.write_text("item_id,category,mesh_path,units\nx_1,tofu,meshes/tofu_1.ply,furlong\n")
    with pytest.raises(InputError, match=r"item 'x_1': unknown units 'furlong'"):
        adapters.scan("meshes_csv", {"csv": str(bad)}, SETTINGS)


# --------------------------------------------------------------------------- photos_csv


def test_photos_csv_rows_frames_and_volumes(tmp_path):
    csv = layouts.photos_csv(tmp_path, frames=3)
    found, items = measured("photos_csv", {"csv": str(csv)})
    assert_sheet_matches_solids(found, items)
    bun = found.frames[found.frames.item_id == "bun_1"]
    assert list(bun.source_frame) == ["v0", "v2"]  # ordered by frame_id, then spread out
    assert set(found.items.source_mesh) == {""}
    with pytest.raises(InputError, match="no ground-truth meshes"):
        adapters.measure("photos_csv", found.items.iloc[0].to_dict(), {})


def test_photos_csv_photo_listed_but_absent(tmp_path):
    csv = layouts.photos_csv(tmp_path)
    (tmp_path / "photos" / "carrot_8_1.png").unlink()
    with pytest.raises(InputError, match=r"item 'carrot_8': photo .*carrot_8_1.png listed in .*photos.csv is missing"):
        adapters.scan("photos_csv", {"csv": str(csv)}, SETTINGS)
    lines = []
    found = adapters.scan("photos_csv", {"csv": str(csv)}, SKIPPING, lines.append)
    assert "carrot_8" not in set(found.items.item_id) and len(found.items) == 5
    assert list(found.skipped.item_id) == ["carrot_8"] and "1 skipped" in found.notes[0]
    assert any("carrot_8_1.png" in line for line in lines)


def test_photos_csv_disagreeing_rows_and_bad_volume(tmp_path):
    csv = tmp_path / "p.csv"
    layouts.write_png(tmp_path / "a.png")
    csv.write_text("item_id,category,photo,gt_volume_ml\nx_1,tofu,a.png,10\nx_1,bun,a.png,10\n")
    with pytest.raises(InputError, match=r"item 'x_1': rows of .*disagree on category"):
        adapters.scan("photos_csv", {"csv": str(csv)}, ScanSettings(frames_per_item=1))
    csv.write_text("item_id,category,photo,gt_volume_ml\nx_1,tofu,a.png,-3\n")
    with pytest.raises(InputError, match=r"gt_volume_ml .* must be a number > 0"):
        adapters.scan("photos_csv", {"csv": str(csv)}, ScanSettings(frames_per_item=1))


def test_photos_csv_optional_mass(tmp_path):
    csv = tmp_path / "p.csv"
    layouts.write_png(tmp_path / "a.png")
    csv.write_text("item_id,category,photo,gt_volume_ml,mass_g\nx_1,tofu,a.png,10,12.5\nx_1,tofu,a.png,10,12.5\ny_1,bun,a.png,20,\n")
    found = adapters.scan("photos_csv", {"csv": str(csv)}, ScanSettings(frames_per_item=1))
    masses = found.items.set_index("item_id").mass_g
    assert masses["x_1"] == 12.5 and np.isnan(masses["y_1"])
    csv.write_text("item_id,category,photo,gt_volume_ml,mass_g\nx_1,tofu,a.png,10,12\nx_1,tofu,a.png,10,13\n")
    with pytest.raises(InputError, match=r"item 'x_1': mass_g in .* must be one number > 0 per item"):
        adapters.scan("photos_csv", {"csv": str(csv)}, ScanSettings(frames_per_item=1))


# --------------------------------------------------------------------------- shared pieces


def test_unknown_adapter_and_bad_ids(tmp_path):
    with pytest.raises(ConfigError, match="unknown dataset adapter 'nope'"):
        adapters.scan("nope", {}, SETTINGS)
    csv = tmp_path / "p.csv"
    layouts.write_png(tmp_path / "a.png")
    csv.write_text("item_id,category,photo,gt_volume_ml\nbad id,tofu,a.png,10\n")
    with pytest.raises(InputError, match="item id 'bad id'"):
        adapters.scan("photos_csv", {"csv": str(csv)}, ScanSettings(frames_per_item=1))


def test_pick_evenly_is_spread_and_natural_ordered():
    paths = [Path(f"frame_{k}.png") for k in (10, 2, 1, 0, 3, 4, 5, 6, 7, 8, 9)]
    picked = [p.stem for p in pick_evenly(paths, 3)]
    assert picked == ["frame_1", "frame_5", "frame_9"]
    assert [p.stem for p in pick_evenly(paths, 11)] == [f"frame_{k}" for k in range(11)]


# --------------------------------------------------------------------------- staging into the canonical layout


def test_stage_photo_item_writes_canonical_layout_and_sheets(tmp_path):
    import numpy as np
    import trimesh
    from PIL import Image

    from realscale.adapters import stage
    from realscale.foods import load_foods

    root = layouts.metafood3d(tmp_path / "src")
    found = adapters.scan("metafood3d", {"root": str(root)}, SETTINGS)
    metas = []
    for item in found.items.to_dict("records"):
        frames = found.frames[found.frames.item_id == item["item_id"]].to_dict("records")
        out = tmp_path / "data/metafood3d" / item["item_id"]
        stage.stage_mesh_files("metafood3d", item, {}, str(out / "mesh.ply"), str(out / "mesh.json"))
        files = ItemFiles(
            str(out / "meta.json"), [str(out / f"photos/{f['frame_id']}.png") for f in frames],
            [str(out / f"masks/{f['frame_id']}.png") for f in frames], mesh=str(out / "mesh.ply"),
        )
        meta = stage.stage_photo_item("metafood3d", item, frames, files, str(out / "mesh.json"))
        assert meta["mesh_repair"] == "base_closed" and "volume_disagreement_pct" in meta
        metas.append(meta)
        mesh = trimesh.load(out / "mesh.ply", process=False)
        assert mesh.is_watertight and abs(mesh.bounds[0, 2]) < 1e-9  # closed, resting on the table plane
        assert mesh.volume * 1e6 == pytest.approx(layouts.volume_ml(item["item_id"]), rel=0.005)
        assert np.asarray(Image.open(out / "masks/f00.png")).max() == 255
    items, frames = stage.build_adapter_sheets(found.items, metas, load_foods("config/foods.csv"))
    assert list(items.columns)[:4] == ["item_id", "category", "split", "gt_volume_ml"]
    assert items.set_index("item_id").loc["carrot_8", "gt_kcal"] == pytest.approx(layouts.volume_ml("carrot_8") * 0.8 * 1.5, rel=1e-3)
    assert len(frames) == 12 and frames.plate_mask.eq("").all()
    # an estimate's density is the category's; the truth is the weighed mass and its own kcal/g
    carrot = items.set_index("item_id").loc["carrot_8"]
    assert carrot["gt_mass_g"] == pytest.approx(found.items.set_index("item_id").loc["carrot_8", "mass_g"])
    assert carrot["density_g_per_ml"] == pytest.approx(0.8, rel=1e-3)  # no carrot in the foods table: the training median


def test_stage_photos_mask_from_alpha_or_grabcut(tmp_path):
    import numpy as np
    from PIL import Image

    from realscale.adapters import stage

    rgba = np.zeros((16, 16, 4), np.uint8)
    rgba[4:12, 4:12] = (200, 100, 50, 255)
    Image.fromarray(rgba).save(tmp_path / "render.png")
    frame = {"frame_id": "f00", "source_photo": str(tmp_path / "render.png"), "source_mask": ""}
    [record] = stage.stage_photos("x_1", [frame], ItemFiles("", [str(tmp_path / "p.png")], [str(tmp_path / "m.png")]), background=0.5)
    assert record["mask_source"] == "alpha"
    assert (np.asarray(Image.open(tmp_path / "m.png")) > 0).sum() == 64
    assert tuple(np.asarray(Image.open(tmp_path / "p.png"))[0, 0]) == (128, 128, 128)  # transparent -> grey
    layouts.write_png(tmp_path / "opaque.png")
    frame = {"frame_id": "f01", "source_photo": str(tmp_path / "opaque.png"), "source_mask": ""}
    # No mask, alpha or box: GrabCut looks for the food; on a blank photo it finds none.
    with pytest.raises(InputError, match=r"item 'x_1', frame 'f01': GrabCut \(no mask, alpha or box\) found no food in photo .*opaque.png"):
        stage.stage_photos("x_1", [frame], ItemFiles("", [str(tmp_path / "p2.png")], [str(tmp_path / "m2.png")]))
    assert not (tmp_path / "p2.png").exists() and not (tmp_path / "m2.png").exists()


def test_cross_dataset_combination_splits_and_refuses_clashes():
    omni = pd.DataFrame({"item_id": ["a_1", "a_2"], "category": ["a", "a"], "split": ["train", "test"]})
    meta = pd.DataFrame({"item_id": ["b_1", "b_2"], "category": ["b", "b"], "split": ["test", "train"]})
    both = adapters.combine_datasets({"omniobject3d": omni, "metafood3d": meta}, "omniobject3d", "metafood3d")
    assert dict(zip(both.item_id, both.split)) == {"a_1": "train", "a_2": "train", "b_1": "test", "b_2": "test"}
    assert dict(zip(both.item_id, both.dataset)) == {"a_1": "omniobject3d", "a_2": "omniobject3d", "b_1": "metafood3d", "b_2": "metafood3d"}
    # each dataset's own split is kept beside, so the test dataset can be scored on its own test items
    assert dict(zip(both.item_id, both.dataset_split)) == {"a_1": "train", "a_2": "test", "b_1": "test", "b_2": "train"}
    alone = adapters.combine_datasets({"metafood3d": meta}, "metafood3d", "metafood3d")
    assert list(alone.split) == ["test", "train"] == list(alone.dataset_split)  # its own split stands
    with pytest.raises(ConfigError, match=r"item ids \['a_1', 'a_2'\] occur in both"):
        adapters.combine_datasets({"omniobject3d": omni, "metafood3d": omni}, "omniobject3d", "metafood3d")


def test_plate_methods_and_oracle_per_dataset():
    methods = ["pairwise", "pairwise_geom", "plate_prior_nominal", "plate_prior_true"]
    assert adapters.methods_for(["meshes_csv"], methods) == (methods, [])
    kept, notes = adapters.methods_for(["omniobject3d", "metafood3d"], methods)
    assert kept == ["pairwise", "pairwise_geom"] and len(notes) == 2 and "no plate" in notes[0]
    adapters.check_reconstructors(["metafood3d"], ["silhouette", "oracle"])
    with pytest.raises(ConfigError, match="oracle needs ground-truth meshes.*photos_csv"):
        adapters.check_reconstructors(["photos_csv"], ["silhouette", "oracle"])
