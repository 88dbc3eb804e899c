#!/usr/bin/python3
"""Figures and summary tables of `trg bench paper`, drawn with Debian's python3-matplotlib.

    scripts/plot_bench.py OUT_DIR
    scripts/plot_bench.py --summary OUT_DIR [OUT_DIR ...]
    scripts/plot_bench.py --claims OUT_DIR [OUT_DIR ...]
    scripts/plot_bench.py --failed N PICK_DIR OUT_DIR [OUT_DIR ...]

The first form reads OUT_DIR/runs.csv, paths_long.csv, terrain.npy and terrain.json (and, for a
physics bench, physics_runs.csv and report.md) and writes OUT_DIR/fig8_success.png,
OUT_DIR/fig9_paths.png and, for a physics bench, OUT_DIR/fig_outcomes.png.

Fig. 8 of the paper: path-planning success S_path, travel success S_trav and the mean T of the
successful travels per method and sequence, as grouped bars; the title says where S_trav and T
come from (physics and its robot, or the kinematic screen). Fig. 9: every method's (smoothed)
path on five Long scenarios, on a hillshade of the terrain. fig_outcomes: how every run of a
method ended in physics (reached, fell, stuck, left the map, timeout, unstable, no path).

--summary prints Markdown tables over one or more bench directories (for docs/results): S_trav
and the travel outcomes per method, T and T_stop, and the claims' numbers. --claims prints, per physics bench, travel success per method and
sequence, paired comparisons on the same scenarios (exact McNemar test), success by path risk W
and the other numbers docs/results/README.md checks the paper's claims with. --failed picks N failed physics travels of the benches
(failed_paths.json), writes each path to PICK_DIR for `trg traverse --path` and prints one line
per pick: MAP ROBOT SEED PATH.
"""
import csv
import json
import math
import os
import re
import sys

import matplotlib
import numpy as np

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


def fig9(out_dir):
    """The paths of paths_long.csv on the hillshaded terrain, one panel per scenario."""
    paths_file = os.path.join(out_dir, "paths_long.csv")
    if not os.path.exists(paths_file):
        print(f"plot_bench: no {paths_file}, Fig. 9 skipped")
        return
    from matplotlib.colors import LightSource

    with open(os.path.join(out_dir, "terrain.json")) as f:
        ext = json.load(f)
    z = np.load(os.path.join(out_dir, "terrain.npy"))
    paths = {}  # scenario -> method -> (L, W, xs, ys)
    with open(paths_file, newline="") as f:
        for r in csv.DictReader(f):
            p = paths.setdefault(int(r["scenario"]), {}).setdefault(
                r["method"], [float(r["length_m"]), float(r["risk_W"]), [], []])
            p[2].append(float(r["x"]))
            p[3].append(float(r["y"]))
    ends = {}
    scen_file = os.path.join(out_dir, "scenarios.csv")
    if os.path.exists(scen_file):
        with open(scen_file, newline="") as f:
            for r in csv.DictReader(f):
                ends[int(r["scenario"])] = (float(r["start_x"]), float(r["start_y"]),
                                           float(r["goal_x"]), float(r["goal_y"]))
    if not paths:
        print("plot_bench: paths_long.csv holds no paths, Fig. 9 skipped")
        return
    filled = np.where(np.isnan(z), np.nanmin(z) if np.isfinite(z).any() else 0.0, z)
    cell = ext["resolution"] * ext["stride"]
    shade = LightSource(azdeg=315, altdeg=45).shade(filled, cmap=plt.cm.terrain, vert_exag=1.0,
                                                    dx=cell, dy=cell, blend_mode="soft")
    shade[np.isnan(z)] = (0.85, 0.85, 0.85, 1.0)  # unknown cells in light grey
    extent = (ext["x_min"], ext["x_max"], ext["y_min"], ext["y_max"])
    methods = list(dict.fromkeys(m for s in paths.values() for m in s))
    colours = dict(zip(methods, plt.cm.tab10.colors))
    ids = sorted(paths)
    fig, axes = plt.subplots(1, len(ids), figsize=(4.2 * len(ids), 4.8), squeeze=False)
    for ax, sid in zip(axes[0], ids):
        ax.imshow(shade, extent=extent, origin="upper", interpolation="bilinear")
        for m in methods:
            if m in paths[sid]:
                length, risk, xs, ys = paths[sid][m]
                ax.plot(xs, ys, color=colours[m], lw=1.6, label=f"{m}: {length:.1f} m, W {risk:.3f}")
        if sid in ends:
            sx, sy, gx, gy = ends[sid]
            ax.plot([sx], [sy], "o", color="white", mec="black", ms=7)
            ax.plot([gx], [gy], "*", color="white", mec="black", ms=11)
        ax.set_title(f"Long scenario {sid}")
        ax.set_xlabel("x [m]")
        ax.set_aspect("equal")
        ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.12), fontsize=7, frameon=False)
    axes[0][0].set_ylabel("y [m]")
    fig.tight_layout()
    target = os.path.join(out_dir, "fig9_paths.png")
    fig.savefig(target, dpi=110, bbox_inches="tight")  # keeps the legends under the panels
    print(f"wrote     {target}")


OUTCOMES = ["reached", "fell", "stuck", "left map", "timeout", "unstable", "not travelled", "no path"]


def traversal_label(out_dir):
    """'physics, robot X' for a physics bench (from its report.md), else 'kinematic screen'."""
    report = os.path.join(out_dir, "report.md")
    if os.path.exists(os.path.join(out_dir, "physics_runs.csv")) and os.path.exists(report):
        with open(report) as f:
            m = re.search(r"Physics traversal: robot `([^`]+)`", f.read())
        if m:
            return f"physics, robot {m.group(1)}"
    return "kinematic screen"


def mean_T(rows):
    """Mean trav_T over the successful travels per (method, sequence); NaN where none."""
    methods = list(dict.fromkeys(r["method"] for r in rows))
    out = {}
    for m in methods:
        for s in SEQUENCES:
            ts = [float(r["trav_T"]) for r in rows
                  if r["method"] == m and r["sequence"] == s and r.get("trav_success") == "1"]
            out[(m, s)] = sum(ts) / len(ts) if ts else math.nan
    return methods, out


def mean_T_stop(prow):
    """Mean T_stop of physics_runs.csv over the reached travels per (method, sequence)."""
    methods = list(dict.fromkeys(r["method"] for r in prow))
    out = {}
    for m in methods:
        for s in SEQUENCES:
            ts = [float(r["T_stop"]) for r in prow
                  if r["method"] == m and r["sequence"] == s and r["outcome"] == "reached"]
            out[(m, s)] = sum(ts) / len(ts) if ts else math.nan
    return methods, out


def fig8(out_dir, rows, prow=None):
    label = traversal_label(out_dir)
    panels = [("found", "path-planning success S_path [%]", lambda: rates(rows, "found"), True)]
    if "trav_success" in rows[0]:
        panels.append(("trav_success", f"travel success S_trav [%]\n({label})", lambda: rates(rows, "trav_success"), True))
        panels.append(("trav_T", f"T of the successful travels\n({label})", lambda: mean_T(rows), False))
    if prow:
        panels.append(("T_stop", f"T_stop of the successful travels\n({label})", lambda: mean_T_stop(prow), False))
    fig, axes = plt.subplots(1, len(panels), figsize=(5.0 * len(panels), 4.4), squeeze=False)
    for ax, (column, title, fn, percent) in zip(axes[0], panels):
        methods, r = fn()
        width = 0.8 / len(methods)
        for k, m in enumerate(methods):
            xs = [i + (k - (len(methods) - 1) / 2) * width for i in range(len(SEQUENCES))]
            ax.bar(xs, [0.0 if math.isnan(r[(m, s)]) else r[(m, s)] for s in SEQUENCES], width, label=m)
        ax.set_xticks(range(len(SEQUENCES)), SEQUENCES)
        if percent:
            ax.set_ylim(0, 105)
        else:
            top = max([v for v in r.values() if not math.isnan(v)] + [0.0])
            ax.set_ylim(0, max(0.01, 1.25 * top))
        ax.set_title(title, fontsize=9)
        ax.grid(axis="y", alpha=0.3)
    handles, labels = axes[0][0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="lower center", ncol=len(labels), fontsize=8, frameon=False)
    fig.tight_layout(rect=(0, 0.07, 1, 1))
    target = os.path.join(out_dir, "fig8_success.png")
    fig.savefig(target, dpi=110)
    plt.close(fig)
    print(f"wrote     {target}")


def load_physics(out_dir):
    path = os.path.join(out_dir, "physics_runs.csv")
    if not os.path.exists(path):
        return None
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def fig_outcomes(out_dir, prow):
    """Stacked bars: how each method's runs ended in physics (all sequences)."""
    methods = list(dict.fromkeys(r["method"] for r in prow))
    colours = {"reached": "#2c7fb8", "fell": "#d7301f", "stuck": "#fc8d59", "left map": "#762a83",
               "timeout": "#fee08b", "unstable": "#000000", "not travelled": "#999999", "no path": "#d9d9d9"}
    fig, ax = plt.subplots(figsize=(8.5, 4.2))
    bottom = [0] * len(methods)
    for o in OUTCOMES:
        counts = [sum(1 for r in prow if r["method"] == m and r["outcome"] == o) for m in methods]
        if not any(counts):
            continue
        ax.bar(range(len(methods)), counts, 0.6, bottom=bottom, label=o, color=colours[o])
        bottom = [b + c for b, c in zip(bottom, counts)]
    ax.set_xticks(range(len(methods)), methods, fontsize=8)
    ax.set_ylabel("runs")
    ax.set_title(f"how the runs ended ({traversal_label(out_dir)}), all sequences", fontsize=10)
    ax.legend(loc="upper left", bbox_to_anchor=(1.0, 1.0), fontsize=8, frameon=False)
    fig.tight_layout()
    target = os.path.join(out_dir, "fig_outcomes.png")
    fig.savefig(target, dpi=110)
    plt.close(fig)
    print(f"wrote     {target}")


def fmt(v, digits=1):
    return "—" if v is None or (isinstance(v, float) and math.isnan(v)) else f"{v:.{digits}f}"


def summary(dirs):
    """Markdown tables over bench directories: outcomes, S_trav, T, T_stop per method."""
    for d in dirs:
        prow = load_physics(d)
        rows = load(os.path.join(d, "runs.csv"))
        print(f"\n#### {d} ({traversal_label(d)})\n")
        methods = list(dict.fromkeys(r["method"] for r in rows))
        n_runs = {m: sum(1 for r in rows if r["method"] == m) for m in methods}
        if prow is None:
            print("| method | runs | S_path [%] | S_trav [%] | failures |")
            print("|---|---|---|---|---|")
            for m in methods:
                sel = [r for r in rows if r["method"] == m]
                kinds = {}
                for r in sel:
                    if r["found"] == "1" and r["trav_success"] != "1":
                        kinds[r["trav_failure"]] = kinds.get(r["trav_failure"], 0) + 1
                fails = ", ".join(f"{k} {v}" for k, v in sorted(kinds.items())) or "none"
                print(f"| {m} | {len(sel)} | {fmt(100 * sum(r['found'] == '1' for r in sel) / len(sel))} | "
                      f"{fmt(100 * sum(r['trav_success'] == '1' for r in sel) / len(sel))} | {fails} |")
            continue
        kinds = [o for o in OUTCOMES if any(r["outcome"] == o for r in prow)]
        print("| method | runs | " + " | ".join(kinds) + " | S_trav [%] | T (reached) | T_stop (reached) | T > 0 [%] |")
        print("|---|---|" + "---|" * len(kinds) + "---|---|---|---|")
        for m in methods:
            sel = [r for r in prow if r["method"] == m]
            ok = [r for r in sel if r["outcome"] == "reached"]
            ts = [float(r["T"]) for r in ok]
            tst = [float(r["T_stop"]) for r in ok]
            cells = [str(sum(1 for r in sel if r["outcome"] == o)) for o in kinds]
            print(f"| {m} | {n_runs[m]} | " + " | ".join(cells) +
                  f" | {fmt(100 * len(ok) / n_runs[m])} | {fmt(sum(ts) / len(ts) if ts else math.nan, 4)} | "
                  f"{fmt(sum(tst) / len(tst) if tst else math.nan, 4)} | "
                  f"{fmt(100 * sum(t > 0 for t in ts) / len(ts) if ts else math.nan)} |")
        # what made them fall: the fall detail's first words (body contact or tilt)
        falls = {}
        for r in prow:
            if r["outcome"] == "fell":
                key = (r["method"], re.sub(r"[0-9.]+", "#", r["detail"])[:60])
                falls[key] = falls.get(key, 0) + 1
        if falls:
            print("\n| method | fell: detail (numbers as #) | runs |\n|---|---|---|")
            for (m, det), n in sorted(falls.items(), key=lambda kv: (methods.index(kv[0][0]), -kv[1])):
                print(f"| {m} | {det} | {n} |")


def mcnemar(n10, n01):
    """Exact two-sided McNemar (binomial) p-value of n10 against n01 discordant pairs."""
    n, k = n10 + n01, min(n10, n01)
    if n == 0:
        return 1.0
    return min(1.0, 2 * sum(math.comb(n, i) for i in range(k + 1)) / 2 ** n)


PAIRS = [("TRG (Gamma=3)", "A*"), ("TRG (Gamma=3)", "PRM*"), ("TRG (Gamma=3)", "T-Hybrid"),
         ("TRG (Gamma=3)", "TRG (Gamma=1)"), ("TRG (Gamma=3)", "TRG (Gamma=10)"), ("TRG (Gamma=10)", "TRG (Gamma=1)")]


def claims(dirs):
    """The numbers behind the paper's claims, per physics bench directory: travel success per
    method and sequence, of the found paths too; paired comparisons on the same scenarios (exact
    McNemar test); travel success by the path's risk W (tertiles over all found paths); the
    methods on the problems T-Hybrid solved; falls while settling (the start outside the envelope)."""
    for d in dirs:
        prow = load_physics(d)
        if prow is None:
            raise SystemExit(f"plot_bench: {d} has no physics_runs.csv")
        rows = {(r["scenario"], r["method"]): r for r in load(os.path.join(d, "runs.csv"))}
        methods = list(dict.fromkeys(r["method"] for r in prow))
        ok = {(r["scenario"], r["method"]): r["outcome"] == "reached" for r in prow}
        found = {(r["scenario"], r["method"]): r["found"] == "1" for r in prow}
        scen = list(dict.fromkeys(r["scenario"] for r in prow))
        seq = {r["scenario"]: r["sequence"] for r in prow}
        print(f"\n#### {d} ({traversal_label(d)})\n")
        print("| method | S_path [%] | S_trav Short | S_trav Medium | S_trav Long | S_trav all [%] | "
              "reached of found [%] | T | T_stop | W (found) |")
        print("|---|---|---|---|---|---|---|---|---|---|")
        for m in methods:
            cells = []
            for sq in SEQUENCES:
                sel = [s for s in scen if seq[s] == sq]
                cells.append(fmt(100 * sum(ok[(s, m)] for s in sel) / len(sel)) if sel else "—")
            f = [s for s in scen if found[(s, m)]]
            reached = [r for r in prow if r["method"] == m and r["outcome"] == "reached"]
            T = [float(r["T"]) for r in reached]
            Ts = [float(r["T_stop"]) for r in reached]
            W = [float(rows[(s, m)]["risk_W"]) for s in f]
            print(f"| {m} | {fmt(100 * len(f) / len(scen))} | " + " | ".join(cells) +
                  f" | {fmt(100 * sum(ok[(s, m)] for s in scen) / len(scen))} | "
                  f"{fmt(100 * sum(ok[(s, m)] for s in f) / len(f) if f else math.nan)} | "
                  f"{fmt(sum(T) / len(T) if T else math.nan, 4)} | {fmt(sum(Ts) / len(Ts) if Ts else math.nan, 4)} | "
                  f"{fmt(sum(W) / len(W) if W else math.nan, 3)} |")
        print("\n| A | B | A reached, B not | B reached, A not | p (exact McNemar) |\n|---|---|---|---|---|")
        for a, b in PAIRS:
            if a in methods and b in methods:
                n10 = sum(ok[(s, a)] and not ok[(s, b)] for s in scen)
                n01 = sum(ok[(s, b)] and not ok[(s, a)] for s in scen)
                print(f"| {a} | {b} | {n10} | {n01} | {mcnemar(n10, n01):.2g} |")
        fw = sorted((float(rows[(s, m)]["risk_W"]), ok[(s, m)]) for s in scen for m in methods if found[(s, m)])
        if len(fw) >= 3:
            print("\n| path risk W (all methods' found paths, tertiles) | paths | reached [%] |\n|---|---|---|")
            n = len(fw)
            for k, name in enumerate(["lowest third", "middle third", "highest third"]):
                part = fw[k * n // 3:(k + 1) * n // 3]
                print(f"| {name}: W {part[0][0]:.3f}-{part[-1][0]:.3f} | {len(part)} | "
                      f"{fmt(100 * sum(o for _, o in part) / len(part))} |")
        fr = [(float(r["friction"]), r["outcome"] == "reached") for r in prow if r["outcome"] not in ("no path", "not travelled")]
        if fr:
            print("\n| friction of the scenario | travels | reached [%] |\n|---|---|---|")
            for lo in (0.5, 0.6, 0.7, 0.8, 0.9):
                part = [o for f, o in fr if lo <= f < lo + 0.1 or (lo == 0.9 and f == 1.0)]
                if part:
                    print(f"| {lo:.1f}-{lo + 0.1:.1f} | {len(part)} | {fmt(100 * sum(part) / len(part))} |")
            kin = [(r["outcome"] == "reached", r["kinematic_success"] == "1") for r in prow
                   if r["outcome"] not in ("no path", "not travelled")]
            print(f"\nKinematic screen against physics on the same {len(kin)} paths: both reached "
                  f"{sum(a and b for a, b in kin)}, both failed {sum(not a and not b for a, b in kin)}, "
                  f"screen passed but physics failed {sum(b and not a for a, b in kin)}, "
                  f"screen failed but physics reached {sum(a and not b for a, b in kin)}.")
        if "T-Hybrid" in methods:
            th = [s for s in scen if found[(s, "T-Hybrid")]]
            if th:
                print(f"\nOn the {len(th)} problems T-Hybrid solved, reached [%]: " +
                      ", ".join(f"{m} {fmt(100 * sum(ok[(s, m)] for s in th) / len(th))}" for m in methods) + ".")
        settle = {}
        for r in prow:
            if "settling" in r["detail"]:
                settle.setdefault(r["scenario"], set()).add(r["method"])
        print(f"\nFalls while settling (before the path starts: the start outside the envelope): "
              f"{sum(len(v) for v in settle.values())} runs on {len(settle)} scenarios.")
        lm = sum(1 for r in prow if r["outcome"] == "left map")
        print(f"Left the map: {lm} runs" + (" (" + ", ".join(
            f"{m} {sum(1 for r in prow if r['method'] == m and r['outcome'] == 'left map')}" for m in methods
            if any(r['method'] == m and r['outcome'] == 'left map' for r in prow)) + ")" if lm else "") + ".")


def slug(text):
    return re.sub(r"[^A-Za-z0-9]+", "_", text).strip("_").lower()


def pick_failed(n, out_dir, dirs):
    """Chooses n failed physics travels from the benches' failed_paths.json, each of an outcome
    not chosen yet if there is one, else of a method not chosen yet (the directories take turns,
    each in the order of its scenarios; falls while settling, which happen before the path
    starts, only when nothing else is left); writes each path as OUT_DIR/NAME.json for trg
    traverse and prints 'MAP ROBOT SEED PATH' per line."""
    per_dir, settling = [], []
    for d in dirs:
        with open(os.path.join(d, "report.md")) as f:
            m = re.search(r"^# Paper experiments on (\S+)", f.read(), re.M)
        if not m:
            raise SystemExit(f"plot_bench: {d}/report.md names no map")
        with open(os.path.join(d, "failed_paths.json")) as f:
            batch = sorted(json.load(f), key=lambda e: e["scenario"])  # stable: methods in bench order
            per_dir.append([(m.group(1), e) for e in batch if "settling" not in e["detail"]])
            settling += [(m.group(1), e) for e in batch if "settling" in e["detail"]]
    # the benches take turns: the first failure of each, then the second of each, ...
    entries = [lst[i] for i in range(max(map(len, per_dir), default=0)) for lst in per_dir if i < len(lst)]
    chosen, outcomes, methods = [], set(), set()
    for rule in ("outcome", "method", "any", "settling"):
        if rule == "settling":
            entries = settling
        for map_name, e in entries:
            if len(chosen) >= n:
                break
            if any(c[1] is e for c in chosen):
                continue
            if (rule == "outcome" and e["outcome"] in outcomes) or (rule == "method" and e["method"] in methods):
                continue
            chosen.append((map_name, e))
            outcomes.add(e["outcome"])
            methods.add(e["method"])
    os.makedirs(out_dir, exist_ok=True)
    for map_name, e in chosen:
        name = slug(f"{os.path.splitext(os.path.basename(map_name))[0]}_{e['robot']}_s{e['scenario']}_{e['method']}")
        path = os.path.join(out_dir, name + ".json")
        with open(path, "w") as f:
            json.dump(e, f)
        print(map_name, e["robot"], e["seed"], path)


def main():
    if len(sys.argv) >= 3 and sys.argv[1] == "--summary":
        summary(sys.argv[2:])
        return
    if len(sys.argv) >= 3 and sys.argv[1] == "--claims":
        claims(sys.argv[2:])
        return
    if len(sys.argv) >= 5 and sys.argv[1] == "--failed":
        pick_failed(int(sys.argv[2]), sys.argv[3], sys.argv[4:])
        return
    if len(sys.argv) != 2:
        raise SystemExit(__doc__)
    out_dir = sys.argv[1]
    fig9(out_dir)
    rows = load(os.path.join(out_dir, "runs.csv"))
    prow = load_physics(out_dir)
    fig8(out_dir, rows, prow)
    if prow:
        fig_outcomes(out_dir, prow)


if __name__ == "__main__":
    main()
