#!/usr/bin/python3
"""Plots and tables of the reconstruction experiments (scripts/experiments.sh).

Reads DIR/json/*.json (posewatch-eval --json), writes DIR/*.png and
DIR/tables.md. Needs Debian's python3-matplotlib.
"""
import glob
import json
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

METHODS = ["mean-pose", "knn", "olng", "ciolng"]


def load(directory):
    runs = {}
    for path in sorted(glob.glob(os.path.join(directory, "json", "*.json"))):
        with open(path) as f:
            runs[os.path.basename(path)[:-5]] = json.load(f)
    return runs


def bars(ax, groups, series, value, title, ylabel):
    width = 0.8 / max(1, len(series))
    for k, (label, get) in enumerate(series):
        xs = [i + k * width for i in range(len(groups))]
        ax.bar(xs, [value(get(g)) for g in groups], width, label=label)
    ax.set_xticks([i + width * (len(series) - 1) / 2 for i in range(len(groups))])
    ax.set_xticklabels(groups)
    ax.set_title(title)
    ax.set_ylabel(ylabel)
    ax.legend(fontsize=8)


def err(run):
    return run["mean_joint_error_cm"] if run else 0.0


def table(rows, header):
    out = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    out += ["| " + " | ".join(str(c) for c in r) + " |" for r in rows]
    return "\n".join(out) + "\n"


def row(name, r):
    return [name, f"{r['mean_joint_error_cm']:.2f}", f"{r['p90_joint_error_cm']:.2f}",
            f"{r['mean_angle_error_deg']:.1f}", f"{r['root_height_error_cm']:.2f}",
            f"{r['jitter']:.0f} / {r['jitter_gt']:.0f}", f"{r['action_accuracy']:.3f}",
            f"{r['frames_per_second']:.0f}", str(r["test_frames"])]


HEADER = ["run", "error cm", "p90 cm", "angle deg", "root height cm", "jitter / gt",
          "action", "frames/s", "frames"]


def main(directory):
    runs = load(directory)
    md = []
    for name, pattern in [("noise", "noise-"), ("ablation", "ablation-"), ("sensors", "sensors-"), ("features", "features-"),
                          ("actor", "actor-"), ("speed", "speed-")]:
        rows = [row(k, v) for k, v in runs.items() if k.startswith(pattern)]
        if rows:
            md.append(f"### {name}\n\n" + table(rows, HEADER))
    with open(os.path.join(directory, "tables.md"), "w") as f:
        f.write("\n".join(md))

    def get(key):
        return runs.get(key)

    fig, axes = plt.subplots(1, 2, figsize=(11, 4))
    for ax, coll in zip(axes, ["cmu", "bandai"]):
        bars(ax, ["none", "thesis", "wiimote"],
             [(m, lambda n, m=m, c=coll: get(f"noise-{c}-{m}-{n}")) for m in METHODS], err,
             f"{coll}: noise models (sensor set 5)", "mean joint error (cm)")
    fig.tight_layout()
    fig.savefig(os.path.join(directory, "noise.png"), dpi=110)

    fig, ax = plt.subplots(figsize=(7, 4))
    sets = ["2", "4", "5", "6u", "6l", "8", "10"]
    for m in ["knn", "ciolng"]:
        ax.plot(sets, [err(get(f"sensors-cmu-{m}-{s}")) for s in sets], marker="o", label=m)
    ax.set_title("cmu-cc: sensor sets (wiimote noise)")
    ax.set_xlabel("sensor set")
    ax.set_ylabel("mean joint error (cm)")
    ax.legend()
    fig.tight_layout()
    fig.savefig(os.path.join(directory, "sensors.png"), dpi=110)

    fig, ax = plt.subplots(figsize=(7, 4))
    bars(ax, ["acc", "acc+gyro", "acc+ori"],
         [(m, lambda f, m=m: get(f"features-cmu-{m}-{f}")) for m in ["knn", "olng", "ciolng"]],
         err, "cmu-cc: feature sets (set 5, wiimote)", "mean joint error (cm)")
    fig.tight_layout()
    fig.savefig(os.path.join(directory, "features.png"), dpi=110)

    fig, ax = plt.subplots(figsize=(7, 4))
    subjects = ["002", "005", "006", "007"]
    bars(ax, subjects, [(m, lambda s, m=m: get(f"actor-cmu-{m}-{s}")) for m in ["knn", "ciolng"]],
         err, "cmu-cc: test subject not in the database", "mean joint error (cm)")
    fig.tight_layout()
    fig.savefig(os.path.join(directory, "actor.png"), dpi=110)

    fig, ax = plt.subplots(figsize=(7, 4))
    bars(ax, METHODS, [(c, lambda m, c=c: get(f"speed-{c}-{m}")) for c in ["cmu", "bandai"]],
         lambda r: r["frames_per_second"] if r else 0, "frames per second on one core",
         "frames/s (log)")
    ax.set_yscale("log")
    fig.tight_layout()
    fig.savefig(os.path.join(directory, "speed.png"), dpi=110)


if __name__ == "__main__":
    main(sys.argv[1] if len(sys.argv) > 1 else "docs/results")
