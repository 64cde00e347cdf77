"""The table of methods and the datasets' abilities: each declared once, and what is derived from them."""

from __future__ import annotations

import shutil
import subprocess
import sys
import types

import pytest

from adapter_layouts import photos_csv
from realscale import adapters, methods, scale_model
from realscale.derived import stale_files, with_schema_lists
from realscale.plan import make_plan
from test_plan import config_with
from workflow_utils import REPO


def test_the_schema_lists_and_the_docs_table_are_written_from_the_tables():
    assert stale_files(REPO) == [], "run: python workflow_scripts/write_derived.py"


def test_every_row_is_well_formed():
    names = [m.name for m in methods.TABLE]
    assert len(names) == len(set(names))
    for m in methods.TABLE:
        assert m.kind in ("learned", "baseline", "blend") and m.about
        assert set(m.needs) <= set(methods.NEEDS)
        if m.kind == "learned":
            assert m.blocks and set(m.blocks) <= set(methods.BLOCKS) and m.target in methods.TARGETS
        else:
            assert not m.blocks and not m.target
        if m.kind == "blend":
            learned, reference = m.parts
            assert methods.BY_NAME[learned].kind == "learned" and methods.BY_NAME[reference].kind == "baseline"


def test_the_views_follow_the_rows():
    assert methods.PHOTO_ONLY_METHODS == ("image_only", "image_direct")
    assert methods.COIN_METHODS == ("coin_prior", "coin_ridge", "coin_two_view", "coin_fill")
    assert methods.BLEND_METHODS["pairwise_geom_coin"] == ("pairwise_geom", "coin_prior")
    assert [m for m in methods.LEARNED_METHODS if scale_model.uses_prior(m)] == list(methods.PRIOR_METHODS)
    assert not scale_model.uses_photo("render_only") and not scale_model.uses_render("image_direct")
    assert scale_model.predicts_volume("image_direct") and not scale_model.predicts_volume("pairwise")


def _toy_method(monkeypatch, row):
    """The table with one more row, as if it had been written into methods.py."""
    monkeypatch.setattr(methods, "TABLE", methods.TABLE + (row,))
    monkeypatch.setitem(methods.BY_NAME, row.name, row)


def test_a_toy_learned_method_is_one_row(monkeypatch):
    toy = methods.Method("photo_geom", "learned", "f(x) and the mask's cues", blocks=("photo", "geom"), target="recon_scale")
    _toy_method(monkeypatch, toy)
    # the model's input blocks and its target come from the row
    assert scale_model.uses_photo("photo_geom") and scale_model.uses_geom("photo_geom")
    assert not scale_model.uses_render("photo_geom") and not scale_model.uses_prior("photo_geom")
    assert "`photo_geom`" in methods.docs_table()
    # the schema's list of methods, written anew, names it
    monkeypatch.setitem(sys.modules["realscale.derived"].SCHEMA_LISTS, "methods", tuple(m.name for m in methods.TABLE))
    line = "          enum: [pairwise]  # derived: methods"
    assert "photo_geom" in with_schema_lists(line) and with_schema_lists(line).endswith("# derived: methods")


def test_a_toy_dataset_declares_its_abilities_on_its_adapter(monkeypatch, tmp_path):
    """A dataset is its module (scan, ABILITIES) and its line in the registry; here one that reads
    photos_csv's layout, has no meshes and shows plates."""
    toy = types.SimpleNamespace(scan=adapters.photos_csv.scan, ABILITIES=frozenset({"plates"}))
    monkeypatch.setitem(adapters._ADAPTERS, "toy", toy)
    config = config_with({"dataset": {"adapter": "photos_csv", "photos_csv": {"csv": str(photos_csv(tmp_path, frames=3))}}})
    config["dataset"]["toy"] = config["dataset"].pop("photos_csv")
    config["dataset"]["adapter"] = "toy"
    plan = make_plan(config, log=lambda _: None)
    assert set(plan.items.dataset) == {"toy"}
    assert all(plan.gate_inputs(item)["gt_mesh"] is None for item in plan.items.item_id)
    assert "plate_prior_nominal" in plan.methods  # it shows plates
    monkeypatch.setitem(adapters._ADAPTERS, "toy", types.SimpleNamespace(scan=toy.scan, ABILITIES=frozenset()))
    assert "plate_prior_nominal" not in make_plan(config, log=lambda _: None).methods
    config["evaluate"]["extra_recons"] = ["oracle"]
    with pytest.raises(Exception, match="oracle needs ground-truth meshes, which dataset toy"):
        make_plan(config, log=lambda _: None)


def test_a_stale_schema_list_fails_the_check(tmp_path):
    for part in ("config", "docs"):
        shutil.copytree(REPO / part, tmp_path / part)
    schema = tmp_path / "config" / "schema.yaml"
    schema.write_text(schema.read_text().replace("pairwise_geom_coin]  # derived: estimate_methods", "typo]  # derived: estimate_methods"))
    script = REPO / "workflow_scripts" / "write_derived.py"
    assert stale_files(tmp_path) == [schema]
    assert stale_files(tmp_path, write=True) == [schema] and stale_files(tmp_path) == []
    assert "pairwise_geom_coin]  # derived: estimate_methods" in schema.read_text()
    checked = subprocess.run([sys.executable, str(script), "--check"], cwd=REPO, capture_output=True, text=True)
    assert checked.returncode == 0, checked.stdout + checked.stderr
