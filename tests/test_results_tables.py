"""benchmarks/results_tables.py: the docs' results tables written from a run's results/, and --check."""

from __future__ import annotations

import csv
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))

import results_tables  # noqa: E402

COLUMNS = ["method", "encoder", "recon", "protocol", "upper_bound", "n_items", "MAE_ml", "MAPE_pct", "pearson_r",
           "R2", "cos_sim", "mass_MAPE_pct", "train_dataset", "test_dataset"]
LEARNED = ("efficientnet-lite0", "silhouette")


def write_metrics(run: Path, name: str, rows: list[dict], datasets=("ecustfd", "ecustfd")) -> None:
    (run / "results").mkdir(parents=True, exist_ok=True)
    with (run / "results" / name).open("w", newline="") as handle:
        writer = csv.DictWriter(handle, fieldnames=COLUMNS + (["dataset_split"] if "dataset_split" in rows[0] else []))
        writer.writeheader()
        for row in rows:
            writer.writerow({"protocol": "headline", "upper_bound": "False", "cos_sim": "0.9",
                             "train_dataset": datasets[0], "test_dataset": datasets[1], **row})


def row(method, n, mape, mae=10.0, r=0.5, r2=0.25, learned=False, **extra):
    encoder, recon = LEARNED if learned else ("", "")
    return {"method": method, "encoder": encoder, "recon": recon, "n_items": n, "MAPE_pct": mape, "MAE_ml": mae,
            "pearson_r": r, "R2": r2, "mass_MAPE_pct": mape / 2, **extra}


@pytest.fixture
def run(tmp_path):
    run = tmp_path / "run"
    write_metrics(run, "metrics.csv", [
        row("category_mean", 71, 22.75369),
        row("coin_two_view", 71, 14.8712),
        row("plate_prior_true", 59, 40.7049),
        row("pairwise", 71, 42.93, learned=True),
        # an ablation encoder's row of the same method: not the run's main model
        {**row("pairwise", 71, 99.0), "encoder": "clip-vit-b-32", "recon": "silhouette"},
        row("pairwise_two_view_coin", 71, 14.7149, learned=True),
    ])
    write_metrics(run, "metrics_per_photo.csv", [
        row("category_mean", 284, 22.75), row("coin_two_view", 284, 14.87), row("plate_prior_true", 236, 40.70),
        row("pairwise", 284, 38.0741, learned=True), row("pairwise_two_view_coin", 284, 14.8049, learned=True),
    ])
    write_metrics(run, "metrics_all_frames.csv", [
        row("category_mean", 71, 22.75), row("coin_two_view", 71, 14.87), row("plate_prior_true", 59, 40.70),
        row("pairwise", 71, 36.6249, learned=True), row("pairwise_two_view_coin", 71, 14.6751, learned=True),
    ])
    return run


STALE = """# Doc

Some text that stays.

<!-- results:ecustfd begin -->
| method | items | headline | per photo | per item | mass |
| --- | ---: | ---: | ---: | ---: | ---: |
| category_mean | 70 | 1.0 | 1.0 | 1.0 | 1.0 |
| plate_prior_true (the items with a plate) | 59 | 40.7 | 40.7 | 40.70 | 1.0 |
| pairwise, [f(x), f(r)] (the paper's) | 71 | 1.0 | 1.0 | 1.0 | 1.0 |
| **pairwise_two_view_coin** (extension) | 71 | **9.9** | **9.9** | 9.9 | 1.0 |
<!-- results:ecustfd end -->

<!-- results:main begin -->
| method | MAPE (%) |
| --- | ---: |
| untouched | 1.0 |
<!-- results:main end -->
"""

FRESH_TABLE = """| method | items | headline | per photo | per item | mass |
| --- | ---: | ---: | ---: | ---: | ---: |
| category_mean | 71 | 22.8 | 22.8 | 22.8 | 11.4 |
| plate_prior_true (the items with a plate) | 59 | 40.7 | 40.7 | 40.70 | 20.4 |
| pairwise, [f(x), f(r)] (the paper's) | 71 | 42.9 | 38.1 | 36.6 | 21.5 |
| **pairwise_two_view_coin** (extension) | 71 | **14.7** | **14.8** | 14.7 | 7.4 |
"""


def tables(args):
    return results_tables.main([str(a) for a in args])


def test_rewrites_only_the_named_table_keeping_labels_bold_and_decimals(run, tmp_path):
    doc = tmp_path / "doc.md"
    doc.write_text(STALE)
    assert tables(["--run", run, "--table", "ecustfd", doc]) == 0
    text = doc.read_text()
    begin, end = "<!-- results:ecustfd begin -->\n", "<!-- results:ecustfd end -->"
    assert text.split(begin)[1].split(end)[0] == FRESH_TABLE
    assert text.split(begin)[0] == STALE.split(begin)[0]  # the prose before it stays
    assert text.split(end)[1] == STALE.split(end)[1]  # and the main table (another run's) is left alone


def test_check_fails_on_a_stale_file_and_passes_once_rewritten(run, tmp_path, capsys):
    doc = tmp_path / "doc.md"
    doc.write_text(STALE)
    assert tables(["--run", run, "--table", "ecustfd", doc, "--check"]) == 1
    assert doc.read_text() == STALE  # --check writes nothing
    assert "+| category_mean | 71 | 22.8 | 22.8 | 22.8 |" in capsys.readouterr().out
    assert tables(["--run", run, "--table", "ecustfd", doc]) == 0
    assert tables(["--run", run, "--table", "ecustfd", doc, "--check"]) == 0
    # one figure edited by hand is caught
    doc.write_text(doc.read_text().replace("| 71 | 42.9 | 38.1 |", "| 71 | 42.9 | 38.2 |"))
    assert tables(["--run", run, "--table", "ecustfd", doc, "--check"]) == 1


def test_an_empty_block_gets_every_method_of_the_run(run, tmp_path):
    doc = tmp_path / "doc.md"
    doc.write_text("<!-- results:ecustfd begin -->\n<!-- results:ecustfd end -->\n")
    assert tables(["--run", run, "--table", "ecustfd", doc]) == 0
    lines = doc.read_text().splitlines()[1:-1]
    assert [line.split(" | ")[0].lstrip("| ") for line in lines[2:]] == [
        "category_mean", "coin_two_view", "plate_prior_true", "pairwise", "pairwise_two_view_coin"]
    assert lines[5] == "| pairwise | 71 | 42.9 | 38.1 | 36.6 | 21.5 |"  # the main encoder's row, not the ablation's


def test_negative_zero_and_missing_figures(run, tmp_path):
    write_metrics(run, "metrics.csv", [
        row("dataset_mean", 28, 89.4, mae=61.6, r=8.7e-17, r2=-0.0001),
        row("render_only", 28, 53.2, mae=56.6, r="", r2=-0.0937, learned=True),
    ], datasets=("synthfood", "synthfood"))
    doc = tmp_path / "doc.md"
    doc.write_text("<!-- results:main begin -->\n<!-- results:main end -->\n")
    assert tables(["--run", run, "--table", "main", doc]) == 0
    assert doc.read_text().splitlines()[3:5] == [
        "| dataset_mean | 28 | 61.6 | 89.4 | 0.00 | 0.00 |",
        "| render_only | 28 | 56.6 | 53.2 | — | −0.09 |",
    ]


@pytest.mark.parametrize("case", ["other datasets", "unknown method", "no such table in the files", "no run"])
def test_errors(run, tmp_path, case):
    doc = tmp_path / "doc.md"
    doc.write_text(STALE)
    args = ["--run", run, "--table", "ecustfd", doc]
    if case == "other datasets":
        args[3] = "main"  # an ECUSTFD run is no run of the embedded default, though it has every column
        doc.write_text(STALE.replace("results:main", "results:x").replace("results:ecustfd", "results:main"))
    elif case == "unknown method":
        doc.write_text(STALE.replace("| category_mean | 70 |", "| coin_ridge | 70 |"))
    elif case == "no such table in the files":
        doc.write_text("no markers here\n")
    else:
        args[1] = tmp_path / "nowhere"
    before = doc.read_text()
    assert tables(args) == 2
    assert doc.read_text() == before


def test_a_cross_dataset_table_reads_each_split(run, tmp_path):
    datasets = ("synthfood", "ecustfd")
    write_metrics(run, "metrics.csv", [row("pairwise_two_view", 146, 24.43, learned=True, mass_MAPE_pct=23.36)], datasets=datasets)
    write_metrics(run, "metrics_by_dataset_split.csv", [
        row("pairwise_two_view", 71, 24.62, learned=True, dataset_split="test"),
        row("pairwise_two_view", 75, 24.08, learned=True, dataset_split="train"),
    ], datasets=datasets)
    doc = tmp_path / "doc.md"
    doc.write_text("<!-- results:sim2real begin -->\n<!-- results:sim2real end -->\n")
    assert tables(["--run", run, "--table", "sim2real", doc]) == 0
    assert doc.read_text().splitlines()[1:4] == [
        "| method | trainval | test items | all items | mass, all items |",
        "| --- | ---: | ---: | ---: | ---: |",
        "| pairwise_two_view | 24.1 | 24.6 | 24.4 | 23.4 |",
    ]


def test_an_error_in_one_file_writes_no_file(run, tmp_path):
    good, bad = tmp_path / "good.md", tmp_path / "bad.md"
    good.write_text(STALE)
    bad.write_text(STALE.replace("| category_mean | 70 |", "| coin_ridge | 70 |"))
    assert tables(["--run", run, "--table", "ecustfd", good, bad]) == 2
    assert good.read_text() == STALE
