"""The config schema: the defaults validate, bad values fail naming the key, before any job runs."""

from pathlib import Path

import pytest
import yaml
from snakemake.exceptions import WorkflowError
from snakemake.utils import validate

from realscale.references import GEOM_CUE_NAMES
from realscale.methods import BASELINE_METHODS, BLEND_METHODS, LEARNED_METHODS
from realscale.scale_model import METHODS
from realscale.cues import CUE_SETS
from realscale.train import TrainConfig, train_config

from workflow_utils import make_workdir, snakemake

REPO = Path(__file__).resolve().parents[1]
SCHEMA = str(REPO / "config" / "schema.yaml")


def default_config():
    return yaml.safe_load((REPO / "config" / "config.yaml").read_text())


@pytest.mark.parametrize("name", ["config.yaml", "paper.yaml"])
def test_shipped_configs_validate(name):
    config = yaml.safe_load((REPO / "config" / name).read_text())
    validate(config, SCHEMA)


def test_every_schema_key_has_description_and_default():
    schema = yaml.safe_load(Path(SCHEMA).read_text())

    def walk(node, path):
        for key, sub in node.get("properties", {}).items():
            assert "description" in sub, f"{path}{key} lacks a description"
            assert "default" in sub, f"{path}{key} lacks a default"
            walk(sub, f"{path}{key}.")

    walk(schema, "")


def test_the_schema_names_every_learned_method_train_setting_and_cue():
    train = yaml.safe_load(Path(SCHEMA).read_text())["properties"]["train"]["properties"]
    per_method = train["methods"]
    assert per_method["propertyNames"]["enum"] == list(METHODS)
    settings = set(train) - {"methods"}
    assert set(per_method["additionalProperties"]["propertyNames"]["enum"]) == settings
    assert settings <= set(TrainConfig.__dataclass_fields__)
    assert train["cues"]["oneOf"][1]["items"]["enum"] == list(GEOM_CUE_NAMES)
    assert train["cues"]["oneOf"][0]["enum"] == ["all", *CUE_SETS]
    no_plate = ("food_area_frac", "food_bbox_w_frac", "food_bbox_h_frac", "food_sqrt_area_frac", "has_ref",
                "ref_major_frac", "food_sqrt_area_m", "food_bbox_m", "log_food_area_m2")
    assert train_config({"cues": "no_plate"}, 1).cues == no_plate and train_config({"cues": "all"}, 1).cues is None
    overlay = yaml.safe_load((REPO / "config" / "sim2real.yaml").read_text())["train"]
    config = default_config()
    config["train"].update(overlay)
    validate(config, SCHEMA)
    # The estimates' own settings are train settings too; the embedded-on-ECUSTFD run scores
    # pairwise_geom with exactly them.
    estimate = yaml.safe_load(Path(SCHEMA).read_text())["properties"]["estimate"]["properties"]["train"]
    assert set(estimate["propertyNames"]["enum"]) == settings
    config = default_config()
    config["train"].update(config["estimate"]["train"])
    validate(config, SCHEMA)
    embedded_on_ecustfd = yaml.safe_load((REPO / "config" / "embedded_on_ecustfd.yaml").read_text())
    assert embedded_on_ecustfd["train"]["methods"]["pairwise_geom"] == default_config()["estimate"]["train"]


def test_the_schema_lists_exactly_the_methods_the_workflow_runs():
    evaluate = yaml.safe_load(Path(SCHEMA).read_text())["properties"]["evaluate"]["properties"]
    assert set(evaluate["methods"]["items"]["enum"]) == set(LEARNED_METHODS) | set(BASELINE_METHODS) | set(BLEND_METHODS)


def test_defaults_fill_a_partial_config():
    config = {"dataset": {"adapter": "synthfood"}}
    validate(config, SCHEMA)
    assert config["train"]["lr"] == pytest.approx(1e-4)
    assert config["render"]["elevations_deg"] == [-45, 0, 45]
    assert config["dataset"]["synthfood"]["photo"]["resolution"] == 224


BAD = [
    (("dataset", "frames_per_item"), -1, "frames_per_item"),
    (("dataset", "adapter"), "nosuch", "adapter"),
    (("dataset", "synthfood", "items_per_category"), 1, "items_per_category"),
    (("segment", "method"), "magic", "method"),
    (("reconstruct", "frames"), 0, "frames"),
    (("render", "views"), "many", "views"),
    (("features", "encoder"), "resnet-9000", "encoder"),
    (("train", "lr"), -0.1, "lr"),
    (("predict", "views"), 0, "views"),
    (("evaluate", "methods"), ["magic"], "methods"),
    (("train", "cues"), ["food_size_in_bananas"], "food_size_in_bananas"),
    (("train", "methods"), {"pairwise_gem": {"lr": 0.1}}, "pairwise_gem"),
    (("train", "methods"), {"pairwise_geom": {"learning_rate": 0.1}}, "learning_rate"),
    (("estimate", "segment"), "magic", "segment"),
]


@pytest.mark.parametrize("keys,value,named", BAD, ids=[".".join(k) for k, _, _ in BAD])
def test_bad_values_are_refused_naming_the_key(keys, value, named):
    config = default_config()
    node = config
    for key in keys[:-1]:
        node = node[key]
    node[keys[-1]] = value
    with pytest.raises(WorkflowError) as info:
        validate(config, SCHEMA)
    assert named in str(info.value)


def test_unknown_key_is_refused():
    config = default_config()
    config["train"]["learning_rate"] = 0.1
    with pytest.raises(WorkflowError, match="learning_rate"):
        validate(config, SCHEMA)


def test_workflow_refuses_a_bad_config_before_any_job(tmp_path):
    workdir = make_workdir(tmp_path, {"train": {"epochs": -3}})
    result = snakemake(workdir, "-n", "results/metrics.csv", check=False)
    assert result.returncode != 0
    assert "epochs" in result.stderr + result.stdout
    assert not (workdir / "results").exists()


def test_unknown_category_is_refused(tmp_path):
    workdir = make_workdir(tmp_path, {"dataset": {"synthfood": {"categories": ["apple", "pizza"]}}})
    result = snakemake(workdir, "-n", "results/metrics.csv", check=False)
    assert result.returncode != 0
    assert "pizza" in result.stderr + result.stdout
