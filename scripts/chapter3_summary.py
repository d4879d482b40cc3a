"""The chapter 3 study's numbers that `dexlfd compare` does not tabulate (REPRODUCTION.md,
"chapter 3"): PSES's optimality per seed (thesis Table 3.2) and which variant it chose, the
density fits' cost per epoch (GDP, MEP), and PL-CGS's acceptance. Reads the runs'
metrics.csv under the given task directory; prints Markdown. Standard library only.

    python3 scripts/chapter3_summary.py results/chapter3/point-push > results/chapter3/summary.md
"""

import csv
import tomllib
import statistics
import sys
from pathlib import Path


def rows(run: Path):
    with open(run / "metrics.csv", newline="") as f:
        return list(csv.DictReader(f))


def runs(task: Path, label: str):
    return sorted(
        (p for p in task.glob(f"{label}-s*") if (p / "metrics.csv").is_file() and rows(p)),
        key=lambda p: int(p.name.rsplit("-s", 1)[1]),
    )


def main(task: Path) -> None:
    print(f"# Chapter 3 study: PSES, density fits, PL-CGS ({task.name})\n")
    pses = runs(task, "pses")
    if pses:
        variants = None
        print("## PSES optimality (thesis Table 3.2)\n")
        print("Share of epochs whose output variant had the best test success of that epoch")
        print("(ties count as best), and how many epochs each variant was the output.\n")
        print("| seed | epochs | optimality | output epochs per variant |")
        print("|---|---|---|---|")
        opts = []
        for run in pses:
            r = rows(run)
            if variants is None:
                with open(run / "config.toml", "rb") as f:
                    variants = tomllib.load(f)["train"]["pses"]["variants"]
            counts = [0] * len(variants)
            for x in r:
                counts[int(x["pses_selected"])] += 1
            opt = float(r[-1]["pses_optimality"])
            opts.append(opt)
            per = ", ".join(f"{v} {c}" for v, c in zip(variants, counts))
            print(f"| {run.name.rsplit('-s', 1)[1]} | {len(r)} | {100 * opt:.1f}% | {per} |")
        if len(opts) > 1:
            print(
                f"\nMean {100 * statistics.mean(opts):.1f}%, std {100 * statistics.stdev(opts):.1f}%"
                f" (thesis, window 2: 63.6% on FetchSlide, 63.0% on HandManipulatePenRotate).\n"
            )
    print("## Density fits (once per epoch)\n")
    print("| runs | fits | points per fit (last) | seconds per fit: mean | max |")
    print("|---|---|---|---|---|")
    for label in ["her+gdp", "her+mep"]:
        secs, pts, n = [], [], 0
        for run in runs(task, label):
            r = [x for x in rows(run) if int(x["sampler_fit_points"]) > 0]
            secs += [float(x["sampler_fit_secs"]) for x in r]
            pts.append(int(r[-1]["sampler_fit_points"]) if r else 0)
            n += 1
        if secs:
            print(
                f"| {label} ({n} runs) | {len(secs)} | {max(pts)} | "
                f"{statistics.mean(secs):.2f} | {max(secs):.2f} |"
            )
    print("\n## PL-CGS\n")
    print("Per epoch, means over seeds and epochs: share of training episodes filtered, share of")
    print("proposed pairs accepted, resets after a rejection, positive pairs in the buffer.\n")
    print("| runs | filtered | accepted | rejections per epoch | positives |")
    print("|---|---|---|---|---|")
    for label in ["her+pl-cgs-gmm", "her+pl-cgs-mlp"]:
        r = [x for run in runs(task, label) for x in rows(run)]
        if not r:
            continue
        mean = lambda k: statistics.mean(float(x[k]) for x in r)
        print(
            f"| {label} ({len(runs(task, label))} runs) | {mean('curriculum_filtered'):.2f} | "
            f"{mean('curriculum_accept_rate'):.2f} | {mean('curriculum_rejected'):.1f} | "
            f"{mean('curriculum_positives'):.0f} |"
        )


if __name__ == "__main__":
    main(Path(sys.argv[1] if len(sys.argv) > 1 else "results/chapter3/point-push"))
