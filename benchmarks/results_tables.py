"""Write the results tables of the README and docs/ from a run's results/, so that they cannot drift.

    python benchmarks/results_tables.py --run RUN --table NAME [--table NAME ...] FILE.md [FILE.md ...] [--check]

A table lives between two marker comments in a markdown file::

    <!-- results:ecustfd begin -->
    | method | items | headline | per photo | per item |
    | --- | ---: | ---: | ---: | ---: |
    | coin_two_view (...) | 71 | 14.9 | 14.9 | 14.9 |
    <!-- results:ecustfd end -->

``NAME`` (one of ``TABLES`` below) says which figures the columns hold and from which file of
``RUN/results/``: ``metrics.csv`` (headline), ``metrics_per_photo.csv``, ``metrics_all_frames.csv``
(each item's photos averaged), ``metrics_by_dataset_split.csv`` and ``cv_summary.csv``. The
columns and the header are the table's; the rows, their labels (the method is the label's first
word, e.g. ``**pairwise, [f(x), f(r)]** (the paper's)`` is ``pairwise``), which cells are bold
and how many decimals a figure has are the file's, and are kept. An empty block gets one row per
method of the run. Only the named tables are rewritten, as one run gives the tables of its config:
``main`` (the embedded default), ``ecustfd`` and ``ecustfd_cv`` (``config/ecustfd.yaml``),
``sim2real`` (``config/sim2real.yaml``) and ``embedded_on_ecustfd``
(``config/embedded_on_ecustfd.yaml``). A row whose method the run lacks, a run of other datasets
than the table's, or a table named in no file is an error (exit 2), and nothing is written.

``--check`` writes nothing and exits 1 when a file differs from what RUN gives (for CI).
"""

from __future__ import annotations

import argparse
import csv
import difflib
import math
import re
import sys
from collections import Counter
from dataclasses import dataclass
from pathlib import Path


@dataclass(frozen=True)
class Column:
    header: str
    source: str  # headline, per_photo, all_frames, split:<dataset_split>, cv
    metric: str  # a column of that file
    decimals: int  # for a cell that has no figure yet


@dataclass(frozen=True)
class Table:
    config: str  # the run's config, for messages
    datasets: tuple[str, str]  # metrics.csv's train_dataset and test_dataset
    columns: tuple[Column, ...]


MAPE = "MAPE_pct"
TABLES: dict[str, Table] = {
    "main": Table("config/config.yaml", ("synthfood", "synthfood"), (
        Column("items", "headline", "n_items", 0),
        Column("MAE (mL)", "headline", "MAE_ml", 1),
        Column("MAPE (%)", "headline", MAPE, 1),
        Column("r", "headline", "pearson_r", 2),
        Column("R²", "headline", "R2", 2),
    )),
    "ecustfd": Table("config/ecustfd.yaml", ("ecustfd", "ecustfd"), (
        Column("items", "headline", "n_items", 0),
        Column("headline", "headline", MAPE, 1),
        Column("per photo", "per_photo", MAPE, 1),
        Column("per item", "all_frames", MAPE, 1),
        Column("mass", "headline", "mass_MAPE_pct", 1),
    )),
    "ecustfd_cv": Table("config/ecustfd.yaml", ("ecustfd", "ecustfd"), (
        Column("CV per photo", "cv", "MAPE_pct_per_photo", 1),
        Column("CV per item", "cv", "MAPE_pct_per_item", 1),
        Column("test per photo", "per_photo", MAPE, 1),
        Column("test per item", "all_frames", MAPE, 1),
    )),
    "sim2real": Table("config/sim2real.yaml", ("synthfood", "ecustfd"), (
        Column("trainval", "split:train", MAPE, 1),
        Column("test items", "split:test", MAPE, 1),
        Column("all items", "headline", MAPE, 1),
        Column("mass, all items", "headline", "mass_MAPE_pct", 1),
    )),
    "embedded_on_ecustfd": Table("config/embedded_on_ecustfd.yaml", ("synthfood", "ecustfd"), (
        Column("trainval", "split:train", MAPE, 1),
        Column("test items", "split:test", MAPE, 1),
    )),
}

FILES = {
    "headline": "metrics.csv",
    "per_photo": "metrics_per_photo.csv",
    "all_frames": "metrics_all_frames.csv",
    "split": "metrics_by_dataset_split.csv",
    "cv": "cv_summary.csv",
}
BLOCK = re.compile(r"(<!-- results:(?P<name>[\w-]+) begin -->\n)(?P<body>.*?)(<!-- results:(?P=name) end -->)", re.S)
METHOD = re.compile(r"^[*`_\s]*([a-z][a-z0-9_]*)")
FIGURE = re.compile(r"^[−-]?\d+(?:\.(\d+))?$")
MINUS = "−"  # U+2212, as the tables print negative figures


class TableError(Exception):
    pass


def _read(path: Path) -> list[dict[str, str]]:
    if not path.exists():
        raise TableError(f"{path} is missing")
    with path.open(newline="") as handle:
        return list(csv.DictReader(handle))


class Run:
    """The figures of one run's results/, read on demand."""

    def __init__(self, root: Path, encoder: str | None = None, recon: str | None = None):
        self.results = root / "results" if (root / "results").is_dir() else root
        self._files: dict[str, list[dict[str, str]]] = {}
        headline = self.rows("headline")
        learned = Counter((r.get("encoder", ""), r.get("recon", "")) for r in headline if r.get("encoder"))
        main = learned.most_common(1)[0][0] if learned else ("", "")
        self.model = (encoder or main[0], recon or main[1])

    def rows(self, kind: str) -> list[dict[str, str]]:
        if kind not in self._files:
            self._files[kind] = _read(self.results / FILES[kind])
        return self._files[kind]

    def datasets(self) -> tuple[str, str] | None:
        first = self.rows("headline")[:1]
        if not first or not first[0].get("train_dataset"):
            return None  # a run from before metrics.csv named its datasets
        return first[0]["train_dataset"], first[0].get("test_dataset", "")

    def methods(self) -> list[str]:
        return list(dict.fromkeys(r["method"] for r in self.rows("headline") if self._main_model(r)))

    def _main_model(self, row: dict[str, str]) -> bool:
        model = (row.get("encoder", ""), row.get("recon", ""))
        return model == ("", "") or model == self.model

    def figure(self, column: Column, method: str) -> float:
        kind, _, split = column.source.partition(":")
        rows = [r for r in self.rows(kind) if r["method"] == method and self._main_model(r)]
        if split:
            rows = [r for r in rows if r.get("dataset_split") == split]
        if len(rows) != 1:
            where = FILES[kind] + (f", dataset_split {split}" if split else "")
            raise TableError(f"{self.results / FILES[kind]}: {len(rows)} rows for {method} ({where}), not one")
        value = rows[0].get(column.metric)
        if value is None:
            raise TableError(f"{self.results / FILES[kind]} has no column {column.metric}")
        return float(value) if value.strip() else math.nan


def format_figure(value: float, decimals: int) -> str:
    if not math.isfinite(value):
        return "—"
    text = f"{value:.{decimals}f}"
    if float(text) == 0:
        text = text.lstrip("-")
    return text.replace("-", MINUS)


def _cells(line: str) -> list[str]:
    return [cell.strip() for cell in line.strip().strip("|").split("|")]


def render_table(name: str, body: str, run: Run) -> str:
    """The table ``name`` with ``run``'s figures, keeping ``body``'s rows, labels, bold and decimals."""
    table = TABLES[name]
    lines = [line for line in body.splitlines() if line.strip()]
    if any(not line.lstrip().startswith("|") for line in lines):
        raise TableError(f"table {name}: its block holds lines that are not a table")
    if lines:
        header = _cells(lines[0])
        where = {cell: i for i, cell in enumerate(header)}
        rows = [_cells(line) for line in lines[2:]]
        first = header[0]
    else:
        where, rows, first = {}, [[method] for method in run.methods()], "method"
    out = [
        "| " + " | ".join([first] + [c.header for c in table.columns]) + " |",
        "| --- |" + " ---: |" * len(table.columns),
    ]
    for row in rows:
        match = METHOD.match(row[0])
        if not match:
            raise TableError(f"table {name}: no method in the row label {row[0]!r}")
        method = match.group(1)
        cells = [row[0]]
        for column in table.columns:
            old = row[where[column.header]] if column.header in where and where[column.header] < len(row) else ""
            bold = old.startswith("**") and old.endswith("**") and len(old) > 4
            figure = FIGURE.match(old.strip("*"))
            decimals = len(figure.group(1) or "") if figure else column.decimals
            text = format_figure(run.figure(column, method), decimals)
            cells.append(f"**{text}**" if bold else text)
        out.append("| " + " | ".join(cells) + " |")
    return "\n".join(out) + "\n"


def rewrite(text: str, names: list[str], run: Run) -> tuple[str, list[str]]:
    """``text`` with the named tables rewritten from ``run``, and the names found in it."""
    found: list[str] = []

    def one(match: re.Match) -> str:
        name = match.group("name")
        if name not in names:
            return match.group(0)
        found.append(name)
        return match.group(1) + render_table(name, match.group("body"), run) + match.group(4)

    return BLOCK.sub(one, text), found


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("files", nargs="+", type=Path, help="markdown files holding the tables")
    parser.add_argument("--run", type=Path, required=True, help="a run's folder (or its results/)")
    parser.add_argument("--table", action="append", required=True, choices=sorted(TABLES), help="a table to write")
    parser.add_argument("--encoder", default=None, help="the learned methods' encoder (default: the run's main one)")
    parser.add_argument("--recon", default=None, help="their reconstructor (default: the run's main one)")
    parser.add_argument("--check", action="store_true", help="write nothing; exit 1 if a file differs")
    args = parser.parse_args(argv)
    try:
        run = Run(args.run, args.encoder, args.recon)
        datasets = run.datasets()
        for name in args.table:
            if datasets is not None and datasets != TABLES[name].datasets:
                raise TableError(
                    f"{args.run} trains on {datasets[0]} and tests on {datasets[1]}; table {name} is a run of "
                    f"{TABLES[name].config} ({TABLES[name].datasets[0]} -> {TABLES[name].datasets[1]})")
        found: set[str] = set()
        changed: dict[Path, tuple[str, str, list[str]]] = {}
        for path in args.files:
            old = path.read_text()
            new, names = rewrite(old, args.table, run)
            found.update(names)
            if new != old:
                changed[path] = (old, new, names)
        if missing := [name for name in args.table if name not in found]:
            raise TableError(f"no file holds table(s) {', '.join(missing)}")
    except TableError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    for path, (old, new, names) in changed.items():
        if args.check:
            sys.stdout.writelines(difflib.unified_diff(
                old.splitlines(True), new.splitlines(True), str(path), f"{path} from {args.run}"))
        else:
            path.write_text(new)
            print(f"{path}: rewrote {', '.join(sorted(set(names)))} from {args.run}")
    if args.check and changed:
        print(f"{len(changed)} file(s) differ from {args.run}: {', '.join(map(str, changed))}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
