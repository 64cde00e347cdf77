"""How often an estimate's 80% interval holds the truth: the interval calibrated on the training
items' cross-validation (rule calibrate_interval, scope ``main``), applied to the main job's
predictions of the test split, which took no part in it.

    python benchmarks/bench_interval.py --run RUN [--method pairwise_geom_coin] [--configfile ...]

Runs ``snakemake`` in RUN for the interval and the method's test predictions, then prints the
coverage over all test photos and the headline photos, with and without a reference object
where the method is a blend, the median width (hi / lo) and the share of photos whose interval
is narrow enough for a confident answer, beside the bare baseline of a fixed ±50% interval.
"""

from __future__ import annotations

import argparse
import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import yaml

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "workflow_scripts"))

from realscale.interval import CONFIDENT_MAX_RATIO, coverage, log_residuals  # noqa: E402


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--run", type=Path, required=True)
    parser.add_argument("--method", default="pairwise_geom_coin")
    parser.add_argument("--configfile", default=None)
    parser.add_argument("--snakemake-args", default="")
    args = parser.parse_args()
    config = yaml.safe_load((args.run / "config" / "config.yaml").read_text())
    if args.configfile:
        config.update(yaml.safe_load((args.run / args.configfile).read_text()) or {})
    encoder, recon = config["features"]["encoder"], config["reconstruct"]["method"]
    interval = f"results/intervals/{encoder}/{recon}/main/{args.method}.json"
    predictions = f"results/predictions/{encoder}/{recon}/{args.method}.csv"
    command = ["snakemake", "-j2", interval, predictions] + (["--configfile", args.configfile] if args.configfile else [])
    subprocess.run(command + args.snakemake_args.split(), cwd=args.run, check=True)
    calibration = json.loads((args.run / interval).read_text())
    fit = calibration["model"]
    test = pd.read_csv(args.run / predictions, dtype={"item_id": str, "frame_id": str})
    rows = {"all test photos": test, "headline photos": test[test.headline.astype(str).str.lower() == "true"]}
    if "blended" in test:
        blended = test.blended.astype(str).str.lower() == "true"
        rows.update({"with a reference object": test[blended], "without": test[~blended]})
    print(f"{args.method}: calibrated on {fit['all']['photos']} held-out training photos; strata: "
          + ", ".join(f"{k} {v['photos']} photos, x{math.exp(v['log_q']):.2f}" for k, v in fit.items() if isinstance(v, dict) and v.get("log_q") is not None))
    print("| photos | n | inside the 80% interval | bare baseline: inside ±50% | median width (hi/lo) | narrow enough to be confident |")
    print("| --- | ---: | ---: | ---: | ---: | ---: |")
    for label, table in rows.items():
        if table.empty:
            continue
        r = log_residuals(table)
        r = r[np.isfinite(r)]
        ratio = np.abs(table.V_est_ml / table.gt_volume_ml - 1.0)
        strata = [fit["reference"] if b else fit["no_reference"] for b in blended[table.index]] if "reference" in fit and "blended" in table else [fit["all"]] * len(table)
        widths = np.array([math.exp(2 * s["log_q"]) if s.get("log_q") is not None else math.inf for s in strata])
        print(
            f"| {label} | {len(table)} | {coverage(fit, table):.1%} | {np.mean(ratio <= 0.5):.1%} | "
            f"{np.median(widths):.2f} | {np.mean(widths <= CONFIDENT_MAX_RATIO):.0%} |"
        )


if __name__ == "__main__":
    main()
