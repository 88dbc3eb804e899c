#!/usr/bin/python3
"""Figures of `trg bench paper` from its runs.csv, drawn with Debian's python3-matplotlib.

    scripts/plot_bench.py OUT_DIR        # reads OUT_DIR/runs.csv, writes OUT_DIR/fig8_success.png

Fig. 8 of the paper: path-planning success S_path and travel success S_trav per method and
sequence, as grouped bars. (The Fig. 9-style path maps are drawn by `trg bench paper` itself.)
"""
import csv
import os
import sys

import matplotlib

matplotlib.use("Agg")  # no display
import matplotlib.pyplot as plt  # noqa: E402

SEQUENCES = ["Short", "Medium", "Long"]


def load(path):
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    if not rows:
        raise SystemExit(f"plot_bench: {path} has no runs")
    for key in ("sequence", "method", "found"):
        if key not in rows[0]:
            raise SystemExit(f"plot_bench: {path} has no column '{key}'")
    return rows


def rates(rows, column):
    methods = list(dict.fromkeys(r["method"] for r in rows))  # in order of appearance
    out = {}
    for m in methods:
        for s in SEQUENCES:
            sel = [r for r in rows if r["method"] == m and r["sequence"] == s]
            out[(m, s)] = 100.0 * sum(int(r.get(column, "0") or 0) for r in sel) / len(sel) if sel else 0.0
    return methods, out


def main():
    if len(sys.argv) != 2:
        raise SystemExit(__doc__)
    out_dir = sys.argv[1]
    rows = load(os.path.join(out_dir, "runs.csv"))
    columns = [("found", "path-planning success S_path [%]")]
    if "trav_success" in rows[0]:
        columns.append(("trav_success", "travel success S_trav [%]"))
    fig, axes = plt.subplots(1, len(columns), figsize=(6.5 * len(columns), 4.2), squeeze=False)
    for ax, (column, title) in zip(axes[0], columns):
        methods, r = rates(rows, column)
        width = 0.8 / len(methods)
        for k, m in enumerate(methods):
            xs = [i + (k - (len(methods) - 1) / 2) * width for i in range(len(SEQUENCES))]
            ax.bar(xs, [r[(m, s)] for s in SEQUENCES], width, label=m)
        ax.set_xticks(range(len(SEQUENCES)), SEQUENCES)
        ax.set_ylim(0, 105)
        ax.set_title(title)
        ax.grid(axis="y", alpha=0.3)
    axes[0][0].legend(loc="lower left", fontsize=8)
    fig.tight_layout()
    target = os.path.join(out_dir, "fig8_success.png")
    fig.savefig(target, dpi=110)
    print(f"wrote     {target}")


if __name__ == "__main__":
    main()
