"""The workflow's plan: the items, frames, methods and result files that a config asks for.

Built once per Snakemake parse (``rules/common.smk``) and read by its input functions; free of
Snakemake and light to import (pandas, no torch, cv2 or trimesh), so the tests build plans from
config dicts. Which items pass their checks is known only once the ``usable_items`` checkpoint
has run, so the functions over the gated items take them as an argument.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass
from typing import Callable, Iterable, Mapping, Sequence

import pandas as pd

from . import adapters
from .dataset import frame_ids, primary_frame, recon_frames
from .methods import BY_NAME, BASELINE_METHODS, BLEND_METHODS, COIN_METHODS, LEARNED_METHODS

Log = Callable[[str], None]


@dataclass
class Plan:
    """What one config plans: built by :func:`make_plan`."""

    config: Mapping
    items: pd.DataFrame  # item_id (also the index), category, split, dataset
    frames: list[str]  # every item's frame slots
    source_items: dict  # item -> the adapter's row, as plain values
    source_frames: dict  # item -> the adapter's frame rows
    skipped_at_scan: list
    recon_frames: dict  # item -> its reconstructed frames, sorted
    primary_frame: dict  # item -> its headline frame
    methods: list  # the methods of metrics.csv that can run here

    # ------------------------------------------------------------------ settings
    @property
    def dataset(self) -> Mapping:
        return self.config["dataset"]

    @property
    def train_dataset(self) -> str:
        return train_and_test(self.dataset)[0]

    @property
    def test_dataset(self) -> str:
        return train_and_test(self.dataset)[1]

    @property
    def estimates_fit_every_item(self) -> bool:
        """Whether estimates fit on every item (estimate.train_items: all, in a run of synthfood
        alone, whose test split scores only the main job); else on the main job's training split,
        since a real dataset's test photos are what a benchmark of the estimates photographs."""
        return self.config["estimate"]["train_items"] == "all" and dataset_names(self.dataset) == ["synthfood"]

    @property
    def estimate_item_sheet(self) -> str:
        """The item sheet that estimates fit on (rule estimate_item_sheet's, or the main job's)."""
        return "results/for_estimates/items.csv" if self.estimates_fit_every_item else "results/items.csv"

    @property
    def segment(self) -> str:
        return self.config["segment"]["method"]

    @property
    def recon(self) -> str:
        return self.config["reconstruct"]["method"]

    @property
    def recons(self) -> list[str]:
        """Every reconstructor whose renders are embedded: the main one, then the ablations'."""
        return list(dict.fromkeys([self.recon, *self.config["evaluate"]["extra_recons"]]))

    @property
    def encoder(self) -> str:
        return self.config["features"]["encoder"]

    # ------------------------------------------------------------------ items and their files
    def dataset_of(self, item: str) -> str:
        return self.items.at[item, "dataset"]

    def item_dir(self, item: str) -> str:
        """Where an item's photos, masks and ground-truth mesh live: data/{dataset}/{item}."""
        return f"data/{self.dataset_of(item)}/{item}"

    def frame_files(self, item: str, kind: str) -> list[str]:
        """One file per frame of an item in the layout: kind is photos or masks."""
        return [f"{self.item_dir(item)}/{kind}/{frame}.png" for frame in self.frames]

    def gate_inputs(self, item: str) -> dict:
        """The files of one item that the item gate checks (plain values: a rule param)."""
        meshless = not adapters.has(self.dataset_of(item), "mesh")
        return {
            "item_id": item,
            "frame_ids": self.frames,
            "photos": self.frame_files(item, "photos"),
            "masks": self.frame_files(item, "masks"),
            "gt_mesh": None if meshless else f"{self.item_dir(item)}/mesh.ply",
        }

    def source_item(self, item: str) -> dict:
        """The adapter's row for an item less its split: the split decides training, not staging, so
        a new split (a cross-dataset run) never restages an item."""
        return {k: v for k, v in self.source_items[item].items() if k not in ("split", "dataset_split")}

    def source_frame_files(self, item: str) -> list[str]:
        """The dataset's own photos and masks of an item, so that replacing one restages it."""
        return [f[key] for f in self.source_frames[item] for key in ("source_photo", "source_mask") if f.get(key)]

    def recon_frame_pairs(self, items: Iterable[str]) -> list[tuple[str, str]]:
        """(item, frame) for every reconstructed frame of ``items``."""
        return [(item, frame) for item in items for frame in self.recon_frames[item]]

    def masks(self, items: Iterable[str]) -> list[str]:
        """The food mask of every frame of ``items``."""
        return [f"results/masks/{self.segment}/{item}/{frame}.png" for item in items for frame in self.frames]

    def primary_files(self, pattern: str, items: Iterable[str]) -> list[str]:
        """``pattern`` (with {item_dir}, {item} and {frame}) for each item's headline frame."""
        return [
            pattern.format(item_dir=self.item_dir(item), item=item, frame=self.primary_frame[item]) for item in items
        ]

    # ------------------------------------------------------------------ result files
    def method_combos(self) -> list[tuple[str, str, str]]:
        """(encoder, recon, method) for every learned-method row of metrics.csv."""
        learned = [m for m in self.methods if m in LEARNED_METHODS]
        combos = [(self.encoder, self.recon, m) for m in learned]
        for recon in self.config["evaluate"]["extra_recons"]:
            if recon != self.recon:
                combos += [(self.encoder, recon, m) for m in learned if BY_NAME[m].reads_recon]
        for encoder in self.config["evaluate"]["extra_encoders"]:
            if encoder != self.encoder:
                combos.append((encoder, self.recon, "pairwise"))
        return combos

    def prediction_files(self) -> list[str]:
        main = f"results/predictions/{self.encoder}/{self.recon}"
        learned = [f"results/predictions/{e}/{r}/{m}.csv" for e, r, m in self.method_combos()]
        learned += [f"{main}/{m}.csv" for m in self.methods if m in BLEND_METHODS]
        baselines = [f"results/predictions/baselines/{m}.csv" for m in self.methods if m in BASELINE_METHODS]
        return baselines + learned

    def cv_summary_files(self) -> list[str]:
        """The CV summary of every method of metrics.csv's main rows (the main encoder and recon)."""
        return [
            f"results/cv/baselines/{m}.json" if m in BASELINE_METHODS else f"results/cv/{self.encoder}/{self.recon}/{m}.json"
            for m in self.methods
        ]

    def view_ablation_files(self) -> list[str]:
        views = sorted(set(self.config["evaluate"]["ablation_views"]) | {self.config["predict"]["views"]})
        return [
            f"results/predictions/{self.encoder}/{self.recon}/views/pairwise_m{v}.csv"
            for v in views
            if v <= self.config["render"]["views"]
        ]

    def study_table_inputs(self, encoder: str, recon: str, items: Sequence[str]) -> dict:
        """What the study table gathers for every usable item: the largest input list in the DAG
        (every frame of every item), read once per (encoder, recon) instead of once a model."""
        return {
            "item_sheet": "results/items.csv",
            "frame_sheet": "results/frames.csv",
            "photo_features": [f"results/features/{encoder}/photos/{item}.npy" for item in items],
            "render_features": [f"results/features/{encoder}/renders/{recon}/{item}.npy" for item in items],
            "sidecars": [f"results/meshes/{recon}/{item}/{frame}.json" for item, frame in self.recon_frame_pairs(items)],
            "masks": self.masks(items),
        }


def train_and_test(dataset: Mapping) -> tuple[str, str]:
    """The training and the test dataset: dataset.train_dataset and test_dataset, else dataset.adapter."""
    return dataset["train_dataset"] or dataset["adapter"], dataset["test_dataset"] or dataset["adapter"]


def dataset_names(dataset: Mapping) -> list[str]:
    """The datasets a run reads: one (dataset.adapter), or a training and a test dataset."""
    return list(dict.fromkeys(train_and_test(dataset)))


def _scan(dataset: Mapping, log: Log) -> dict[str, adapters.DatasetScan]:
    """Scan every dataset read (folder listings, a workbook or a CSV) into source tables."""
    settings = adapters.ScanSettings(
        frames_per_item=dataset["frames_per_item"],
        seed=dataset["seed"],
        test_fraction=dataset["test_fraction"],
        skip_invalid=dataset["skip_invalid"],
    )
    scans = {}
    for name in dataset_names(dataset):
        scans[name] = adapters.scan(name, dataset[name], settings, log=log)
        if name != "synthfood":  # its count is the plan's: nothing was read
            log(scans[name].notes[0])
    return scans


def _shows_reference(dataset: Mapping, source_frames: Mapping[str, list]) -> bool:
    """Whether some photo shows a reference object. A dataset's own photos say so in their frames;
    synthfood and meshes_csv photos show a coin only once rendered, when
    dataset.synthfood.photo.coins asks for one."""
    if any(frame.get("ref_object") for frames in source_frames.values() for frame in frames):
        return True
    rendered = {"synthfood", "meshes_csv"} & set(dataset_names(dataset))
    return bool(rendered) and float(dataset["synthfood"]["photo"]["coins"]["probability"]) > 0


def runnable_methods(datasets: list[str], asked: Sequence[str], shows_reference: bool) -> tuple[list[str], list[str]]:
    """The asked methods that can run on these datasets, and a note for each one left out. A blend
    runs where its reference baseline can (its learned part runs on every dataset)."""
    methods, left_out = adapters.methods_for(datasets, list(asked))
    runnable = set(adapters.methods_for(datasets, list(BASELINE_METHODS))[0])
    if not shows_reference:
        shown = ", ".join(datasets)
        left_out += [f"{m} left out: no photo of dataset {shown} shows a reference object" for m in methods if m in COIN_METHODS]
        methods = [m for m in methods if m not in COIN_METHODS]
        runnable -= set(COIN_METHODS)
    blocked = [m for m in methods if m in BLEND_METHODS and BLEND_METHODS[m][1] not in runnable]
    left_out += [f"{m} left out: its part {BLEND_METHODS[m][1]} cannot run here" for m in blocked]
    return [m for m in methods if m not in blocked], left_out


def make_plan(config: Mapping, log: Log = print) -> Plan:
    """Scan the config's datasets and decide the items, frames and methods of the run."""
    dataset = config["dataset"]
    scans = _scan(dataset, log)
    names = dataset_names(dataset)
    items = adapters.combine_datasets({name: scans[name].items for name in names}, *train_and_test(dataset))
    source_frames: dict[str, list] = {}
    for scan in scans.values():  # one pass in row order: a groupby costs ~2 ms an item
        for frame in scan.frames.to_dict("records"):
            source_frames.setdefault(frame["item_id"], []).append(adapters.params_safe(frame))
    frames = frame_ids(dataset["frames_per_item"])
    seed = dataset["seed"]
    recon = {item: recon_frames(item, frames, config["reconstruct"]["frames"], seed) for item in items.item_id}
    methods, left_out = runnable_methods(
        names, config["evaluate"]["methods"], _shows_reference(dataset, source_frames)
    )
    for line in left_out:
        log(line)
    adapters.check_reconstructors(names, [config["reconstruct"]["method"], *config["evaluate"]["extra_recons"]])
    return Plan(
        config=config,
        items=items,
        frames=frames,
        source_items={row["item_id"]: adapters.params_safe(row) for row in items.to_dict("records")},
        source_frames=source_frames,
        skipped_at_scan=[adapters.params_safe(r) for s in scans.values() for r in s.skipped.to_dict("records")],
        recon_frames=recon,
        primary_frame={item: primary_frame(item, fs, seed) for item, fs in recon.items()},
        methods=methods,
    )


@functools.lru_cache(maxsize=4)
def usable_items_sheet(path: str, stamp: int) -> pd.DataFrame:
    """The usable_items checkpoint's table (item_id, split); ``stamp``, the file's mtime, makes a
    rewritten table read again."""
    return pd.read_csv(path, dtype=str)
