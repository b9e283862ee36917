#!/usr/bin/env python3
"""The learned-planner study's tables (issue #29) from `usv-bench --model` runs.

Usage: scripts/study-table.py EVAL_DIR > TABLE.md

EVAL_DIR holds one directory per variant, each with one `usv-bench` output per chart
(`EVAL_DIR/VARIANT/CHART/pairs.csv`), every run with three models (seeds 0-2). Success is
the mean over the training seeds of each seed's success on the 100 pairs, with a 95%
Student-t interval over the seeds (2 degrees of freedom: t = 4.303); collisions and the
length and time ratios pool the seeds' runs (the ratios over the runs that reached the goal).
LOS and least-time do not depend on the model: their rows come from the ipd3qn variant's run.
"""
import csv
import math
import sys
from collections import defaultdict
from pathlib import Path

CHARTS = ["zhoushan-1000m", "stockholm-1000m", "aegean-cyclades-1000m", "trondheimsfjord-500m"]
T_975 = {1: 12.706, 2: 4.303, 3: 3.182, 4: 2.776}
VARIANTS = [
    ("ipd3qn", "IPD3QN (today's; true current observed)"),
    ("nstep3", "+ 3-step"),
    ("qr", "+ QR (16 quantiles)"),
    ("qrdrift", "+ QR, drift observed"),
    ("drift", "drift observed, not the true current"),
    ("none", "no current observed"),
    ("all", "3-step + QR + drift"),
    ("alllong", "3-step + QR + drift, 30,000 episodes"),
    ("dt8", "IPD3QN, 8 s decisions"),
    ("dt32", "IPD3QN, 32 s decisions"),
    ("all32", "3-step + QR + drift, 32 s decisions"),
    ("beams24", "IPD3QN, 24 beams"),
]


def load(path):
    rows = defaultdict(list)
    with open(path) as f:
        for r in csv.DictReader(f):
            rows[(r["planner"], int(r["seed"] or 0))].append(r)
    return rows


def cell(rows, planner):
    seeds = sorted(s for (p, s) in rows if p == planner)
    if not seeds:
        return None
    rates = []
    pooled = []
    for s in seeds:
        runs = rows[(planner, s)]
        rates.append(sum(r["reached_goal"] == "true" for r in runs) / len(runs))
        pooled += runs
    mean = sum(rates) / len(rates)
    if len(rates) > 1:
        sd = math.sqrt(sum((x - mean) ** 2 for x in rates) / (len(rates) - 1))
        half = T_975.get(len(rates) - 1, 1.96) * sd / math.sqrt(len(rates))
    else:
        half = None
    reached = [r for r in pooled if r["reached_goal"] == "true"]
    mean_of = lambda key: sum(float(r[key]) for r in reached) / len(reached) if reached else float("nan")
    return {
        "success": mean,
        "half": half,
        "seeds": len(rates),
        "collisions": sum(r["end_reason"] == "collision" for r in pooled),
        "runs": len(pooled),
        "length_ratio": mean_of("length_ratio"),
        "time_ratio": mean_of("time_ratio"),
        "ends": pooled,
    }


def fmt(c):
    if c is None:
        return "-"
    ci = "" if c["half"] is None else f" ± {100 * c['half']:.1f}"
    return f"{100 * c['success']:.1f}%{ci} / {c['collisions']}/{c['runs']} / {c['time_ratio']:.3f}"


def main():
    root = Path(sys.argv[1])
    data = {}
    for v, _ in VARIANTS:
        for chart in CHARTS:
            p = root / v / chart / "pairs.csv"
            if p.is_file():
                data[(v, chart)] = load(p)
    head = "| variant | planner | " + " | ".join(CHARTS) + " |"
    print(head)
    print("|" + "---|" * (2 + len(CHARTS)))
    for v, label in VARIANTS:
        if not any((v, c) in data for c in CHARTS):
            continue
        for planner in ["learned", "learned+shield"]:
            cells = [fmt(cell(data[(v, c)], planner)) if (v, c) in data else "-" for c in CHARTS]
            print(f"| {label} | {planner} | " + " | ".join(cells) + " |")
    for planner in ["los", "los+shield", "least-time", "least-time+shield"]:
        cells = [fmt(cell(data[("ipd3qn", c)], planner)) if ("ipd3qn", c) in data else "-" for c in CHARTS]
        print(f"| (no model) | {planner} | " + " | ".join(cells) + " |")
    print()
    print("Each cell: success (mean over the seeds ± the 95% t half-width over them; LOS and")
    print("least-time: one run) / collisions of runs / mean time ratio over the runs that reached")
    print("the goal.")
    print()
    print("| variant | planner | " + " | ".join(f"{c} length ratio" for c in CHARTS) + " |")
    print("|" + "---|" * (2 + len(CHARTS)))
    for v, label in VARIANTS:
        if not any((v, c) in data for c in CHARTS):
            continue
        for planner in ["learned", "learned+shield"]:
            cells = []
            for c in CHARTS:
                x = cell(data[(v, c)], planner) if (v, c) in data else None
                cells.append("-" if x is None else f"{x['length_ratio']:.3f}")
            print(f"| {label} | {planner} | " + " | ".join(cells) + " |")
    for planner in ["los", "los+shield"]:
        cells = []
        for c in CHARTS:
            x = cell(data[("ipd3qn", c)], planner) if ("ipd3qn", c) in data else None
            cells.append("-" if x is None else f"{x['length_ratio']:.3f}")
        print(f"| (no model) | {planner} | " + " | ".join(cells) + " |")


if __name__ == "__main__":
    main()
