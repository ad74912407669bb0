#!/usr/bin/env python3
# SPDX-License-Identifier: MIT
# Plots of a `brickcast bench` results folder (the harness calls this; docs/bench.md):
#   plot_<scene>.png        true eta_rel (log) against rays (as in the paper's Figures 3-4), samples,
#                           bricks decompressed and seconds, one line per method
#   equal_rays_<scene>.png  the reconstructions and their error maps side by side at about the ray
#                           count fem needed for eta_rel = 1e-2
#   step_doubling.png       integration tolerance against true error and samples per ray
#   calibration.png         the estimate eta_total against the true error, every iteration past the
#                           initial grid (fem, uniform), and the true error where runs stop on it
# Usage: tools/bench_plots.py RESULTS_FOLDER
import csv
import json
import os
import re
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.image as mpimg  # noqa: E402
import matplotlib.pyplot as plt  # noqa: E402


def slug(s):
    return re.sub(r"[^A-Za-z0-9.\-]", "_", s)


def number(v):
    return float(v) if v not in ("", None) else None


def main(out):
    with open(os.path.join(out, "rows.csv"), newline="") as f:
        rows = list(csv.DictReader(f))
    with open(os.path.join(out, "meta.json")) as f:
        meta = json.load(f)
    scenes = []
    for r in rows:
        if r["scene"] not in scenes:
            scenes.append(r["scene"])
    axes_spec = [("rays", "rays"), ("samples", "samples"), ("decodes", "decodes: bricks decompressed on the CPU (raw), "
                 "bricks decoded on the GPU (cached),\n4³ blocks decoded by the ray caster (zfp direct)"),
                 ("seconds", "seconds (ray casting + estimation + marking)")]
    for r in rows:  # each run's own decoding work (suites without GPU codecs: the CPU's)
        r["decodes"] = (number(r.get("blocks_decoded")) or number(r.get("bricks_decoded_gpu"))
                        or number(r["bricks_decompressed"]))
    for scene in scenes:
        fig, axes = plt.subplots(2, 2, figsize=(11, 8))
        configs = []
        for r in rows:
            if r["scene"] == scene and r["config"] not in configs:
                configs.append(r["config"])
        for ax, (key, label) in zip(axes.flat, axes_spec):
            for cfg in configs:
                pts = [(number(r[key]), number(r["eta_true"])) for r in rows if r["scene"] == scene and r["config"] == cfg]
                pts = [(x, y) for x, y in pts if x and y and x > 0 and y > 0]
                if pts:
                    ax.loglog([p[0] for p in pts], [p[1] for p in pts], marker="o", markersize=3, label=cfg)
            for t in meta["targets"]:
                ax.axhline(t, color="0.85", linewidth=0.8, zorder=0)
            ax.set_xlabel(label)
            ax.set_ylabel("true η_rel")
            ax.grid(True, which="both", alpha=0.3)
        axes.flat[0].legend(fontsize=8)
        fig.suptitle(f"{scene}: true error against cost ({meta['machine']}, {meta['date']})", fontsize=9)
        fig.tight_layout()
        fig.savefig(os.path.join(out, f"plot_{slug(scene)}.png"), dpi=90)
        plt.close(fig)

    for s in meta["scenes"]:
        equal = s.get("equal_rays") or []
        if not equal:
            continue
        n = len(equal) + 1
        fig, axes = plt.subplots(2, n, figsize=(3.2 * n, 6.6), squeeze=False)
        ref = os.path.join(out, "images", f"{slug(s['name'])}_reference.png")
        axes[0][0].imshow(mpimg.imread(ref))
        axes[0][0].set_title("reference", fontsize=8)
        axes[1][0].axis("off")
        axes[1][0].text(0.05, 0.5, "error maps:\n|u - u_ref| over\n10 % of the peak,\nblack-red-yellow-white",
                        fontsize=8, va="center")
        for k, e in enumerate(equal, start=1):
            axes[0][k].imshow(mpimg.imread(os.path.join(out, e["image"])))
            axes[0][k].set_title(f"{e['config']}\n{e['rays']} rays, η_rel {e['eta_true']:.3g}", fontsize=8)
            axes[1][k].imshow(mpimg.imread(os.path.join(out, e["error"])))
        for ax in axes.flat:
            ax.set_xticks([])
            ax.set_yticks([])
        fig.suptitle(f"{s['name']}: reconstructions at about equal ray counts", fontsize=9)
        fig.tight_layout()
        fig.savefig(os.path.join(out, f"equal_rays_{slug(s['name'])}.png"), dpi=90)
        plt.close(fig)

    sweep_path = os.path.join(out, "sweep.csv")
    with open(sweep_path, newline="") as f:
        sweep = list(csv.DictReader(f))
    if sweep:
        fig, (a, b) = plt.subplots(1, 2, figsize=(10, 4))
        for scene in sorted({r["scene"] for r in sweep}):
            pts = sorted((float(r["tolerance"]), float(r["eta_true"]), float(r["samples"]) / float(r["rays"]))
                         for r in sweep if r["scene"] == scene)
            a.loglog([p[0] for p in pts], [p[1] for p in pts], marker="o", label=scene)
            b.semilogx([p[0] for p in pts], [p[2] for p in pts], marker="o", label=scene)
        a.set_xlabel("step-doubling tolerance")
        a.set_ylabel("true η_rel (every pixel)")
        b.set_xlabel("step-doubling tolerance")
        b.set_ylabel("samples per ray")
        for ax in (a, b):
            ax.grid(True, which="both", alpha=0.3)
            ax.legend(fontsize=8)
        fig.tight_layout()
        fig.savefig(os.path.join(out, "step_doubling.png"), dpi=90)
        plt.close(fig)

    calibration(out, rows)


def calibration(out, rows):
    # eta_total against the true error over iterations, and the true error at each stop over its target.
    cal_path = os.path.join(out, "calibration.csv")
    pts = [r for r in rows if r["method"] != "levoy" and r.get("eta_screen") not in (None, "")
           and int(r["iteration"]) >= 1 and number(r["eta_true"]) and number(r["eta_est"])]
    if not pts or not os.path.exists(cal_path):
        return
    with open(cal_path, newline="") as f:
        stops = [r for r in csv.DictReader(f) if r["outcome"] in ("met", "missed", "error-floor")]
    fig, (a, b) = plt.subplots(1, 2, figsize=(11, 4.5))
    groups = sorted({(r["integrator"], r["gpu_codec"]) for r in pts})
    for g in groups:
        sel = [r for r in pts if (r["integrator"], r["gpu_codec"]) == g]
        a.loglog([number(r["eta_true"]) for r in sel], [number(r["eta_est"]) for r in sel], ".", markersize=3,
                 label=f"{g[0]}, {g[1]}")
    lo = min(number(r["eta_true"]) for r in pts)
    hi = max(number(r["eta_true"]) for r in pts)
    for k, style in ((1, "-"), (0.5, ":"), (2, ":")):
        a.loglog([lo, hi], [k * lo, k * hi], "k" + style, linewidth=0.8)
    a.set_xlabel("true η_rel")
    a.set_ylabel("estimated η_total / ‖u_n‖")
    a.set_title("every iteration past the initial grid (lines: 1/2, 1, 2)", fontsize=8)
    a.legend(fontsize=7)
    for outcome, marker in (("met", "o"), ("missed", "x"), ("error-floor", "s")):
        sel = [r for r in stops if r["outcome"] == outcome]
        if sel:
            b.semilogx([float(r["target"]) for r in sel], [float(r["eta_true"]) / float(r["target"]) for r in sel],
                       marker, linestyle="none", label=outcome)
    b.axhline(2, color="k", linewidth=0.8)
    b.set_xlabel("target τ")
    b.set_ylabel("true η_rel / τ where the run stops")
    b.set_title("stops on η_total (line: 2τ)", fontsize=8)
    b.legend(fontsize=7)
    for ax in (a, b):
        ax.grid(True, which="both", alpha=0.3)
    fig.tight_layout()
    fig.savefig(os.path.join(out, "calibration.png"), dpi=90)
    plt.close(fig)


if __name__ == "__main__":
    if len(sys.argv) != 2:
        sys.exit("usage: bench_plots.py RESULTS_FOLDER")
    main(sys.argv[1])
