"""Job-seconds per rule from a Snakemake log: where a run's time went.

    python benchmarks/job_seconds.py [.snakemake/log/<run>.snakemake.log]

Each job's time runs from the timestamp before its ``rule``/``localrule`` block to the one
before its ``Finished jobid`` line (one-second resolution). Without an argument the newest log
in ``.snakemake/log`` is read.
"""

from __future__ import annotations

import re
import sys
from collections import defaultdict
from datetime import datetime
from pathlib import Path

STAMP = re.compile(r"^\[(\w{3} \w{3} +\d+ \d\d:\d\d:\d\d \d{4})\]$")
START = re.compile(r"^(?:local)?(?:rule|checkpoint) (\w+):$")
JOBID = re.compile(r"^\s+jobid: (\d+)$")
FINISHED = re.compile(r"^Finished jobid: (\d+) \(Rule: (\w+)\)$")


def job_seconds(lines: list[str]) -> dict[str, list[float]]:
    """Seconds of every finished job, grouped by rule."""
    now = None
    started: dict[str, datetime] = {}
    pending = None
    by_rule: dict[str, list[float]] = defaultdict(list)
    for line in lines:
        if match := STAMP.match(line):
            now = datetime.strptime(match.group(1), "%a %b %d %H:%M:%S %Y")
        elif match := START.match(line):
            pending = now
        elif (match := JOBID.match(line)) and pending is not None:
            started[match.group(1)] = pending
            pending = None
        elif match := FINISHED.match(line):
            begin = started.pop(match.group(1), None)
            if begin is not None and now is not None:
                by_rule[match.group(2)].append((now - begin).total_seconds())
    return by_rule


def main(argv: list[str]) -> None:
    if argv:
        path = Path(argv[0])
    else:
        logs = sorted(Path(".snakemake/log").glob("*.snakemake.log"))
        if not logs:
            sys.exit("no Snakemake log in .snakemake/log; pass one")
        path = logs[-1]
    by_rule = job_seconds(path.read_text().splitlines())
    rows = sorted(by_rule.items(), key=lambda kv: -sum(kv[1]))
    total = sum(sum(v) for v in by_rule.values())
    print(f"{path}: {sum(len(v) for v in by_rule.values())} jobs, {total:.0f} job-seconds")
    print(f"{'rule':<22}{'jobs':>6}{'mean s':>9}{'total s':>9}")
    for rule, secs in rows:
        print(f"{rule:<22}{len(secs):>6}{sum(secs) / len(secs):>9.1f}{sum(secs):>9.0f}")


if __name__ == "__main__":
    main(sys.argv[1:])
