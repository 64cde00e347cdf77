"""The item plan: ids, stratified seeded split, frame order and pairing."""

import pandas as pd
import pytest

from realscale import dataset as ds
from realscale import layout
from realscale.errors import ConfigError


def plan(n=8, cats=("apple", "egg", "cheese"), seed=0, frac=0.25, frames=3):
    return ds.plan_synthfood(cats, n, frames, seed, frac)


def test_split_is_stratified_and_sized():
    items = plan().items
    for category, group in items.groupby("category"):
        assert (group.split == "test").sum() == 2, category  # round(0.25 * 8)
        assert (group.split == "train").sum() == 6, category


def test_split_is_deterministic_and_seeded():
    a, b = plan().items, plan().items
    pd.testing.assert_frame_equal(a, b)
    other = plan(seed=1).items
    assert list(other.split) != list(a.split)


def test_adding_an_item_keeps_existing_items_and_mostly_their_split():
    small, big = plan(n=8).items, plan(n=9).items
    assert set(small.item_id) < set(big.item_id)
    moved = (small.split != big.loc[small.item_id, "split"]).sum()
    assert moved <= len(small.category.unique())  # at most the item at each category's cut-off


def test_every_category_in_both_splits_even_when_tiny():
    items = plan(n=2, frac=0.05).items
    for _, group in items.groupby("category"):
        assert set(group.split) == {"train", "test"}


def test_too_few_items_is_refused():
    with pytest.raises(ConfigError, match="at least 2 items"):
        plan(n=1)


def test_item_counts_add_items_to_one_category_only():
    base = ds.plan_synthfood(["apple", "bread"], 3, 1, 0, 0.34)
    more = ds.plan_synthfood(["apple", "bread"], 3, 1, 0, 0.34, item_counts={"apple": 4})
    assert set(more.items.item_id) - set(base.items.item_id) == {"apple_003"}
    with pytest.raises(ConfigError, match="not in the plan"):
        ds.plan_synthfood(["apple"], 3, 1, 0, 0.34, item_counts={"pear": 3})


def test_frame_ids_and_order():
    assert ds.frame_ids(3) == ["f00", "f01", "f02"]
    order = ds.frame_order("apple_000", ds.frame_ids(5), seed=0)
    assert sorted(order) == ds.frame_ids(5)
    assert order == ds.frame_order("apple_000", list(reversed(ds.frame_ids(5))), seed=0)


def test_recon_frames_and_pairing():
    frames = ds.frame_ids(4)
    one = ds.recon_frames("egg_001", frames, 1, seed=0)
    primary = ds.frame_order("egg_001", frames, seed=0)[0]
    assert one == [primary]
    assert ds.recon_frames("egg_001", frames, "all", seed=0) == frames
    for frame in frames:
        assert ds.pairing_frame("egg_001", frame, one, seed=0) == primary
        assert ds.pairing_frame("egg_001", frame, frames, seed=0) == frame
    with pytest.raises(ConfigError, match="reconstruct.frames"):
        ds.recon_frames("egg_001", frames, 0, seed=0)


@pytest.mark.parametrize("bad", ["has space", "a/b", "ünïcode", "", "-lead"])
def test_bad_item_ids_are_refused_with_the_id(bad):
    with pytest.raises(ConfigError, match="not supported"):
        layout.check_item_id(bad)


def test_good_item_ids_pass():
    assert layout.check_item_id("apple_000") == "apple_000"
    assert layout.check_item_id("carrot-8.v2") == "carrot-8.v2"
