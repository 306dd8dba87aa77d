#!/usr/bin/env python3
"""Plots for `roadlux btf eval` and `roadlux btf sweep`.

Usage: plot_compression.py REPORT.json OUT_DIR
Writes error_vs_ratio.png, error_vs_compress_time.png, error_vs_decode_time.png and
error_by_elevation.png from the report's "results".
"""
import json
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

COLOURS = {"cmf": "tab:red", "pca": "tab:blue", "lpca": "tab:green"}


def label(r):
    p = r.get("params", {})
    if r["method"] == "cmf":
        power = p.get("cluster_power", 1.0)
        return f"k={p.get('clusters')}" + ("" if power == 3.0 else f" p={power:g}")
    if r["method"] == "pca":
        return f"c={p.get('components')}"
    return f"k={p.get('clusters')},c={p.get('components')}"


def scatter(results, xkey, xlabel, out, logx=True):
    """The primary figure (rel_rmse: per light-view pair, relative; against the reference when
    the report has one) and RMSE, against xkey; the input's own noise as a dashed line, so a
    method that only fits the noise shows it."""
    fig, axes = plt.subplots(1, 2, figsize=(12, 4.5), dpi=110)
    against = "the reference" if any(r.get("reference") for r in results) else "the source"
    panels = (("rel_rmse", f"rel_rmse against {against} (primary)", "rel_noise_floor"),
              ("rmse_vs_target", f"RMSE of B against {against} (sr^-1)", "noise_floor"))
    for ax, (ykey, ylabel, floor_key) in zip(axes, panels):
        for method in ("cmf", "pca", "lpca"):
            rs = sorted([r for r in results if r["method"] == method and r.get(ykey) is not None], key=lambda r: r[xkey])
            if not rs:
                continue
            xs = [r[xkey] for r in rs]
            ys = [r[ykey] for r in rs]
            ax.plot(xs, ys, "o-", color=COLOURS[method], label=method)
            for r, x, y in zip(rs, xs, ys):
                ax.annotate(label(r), (x, y), textcoords="offset points", xytext=(4, 3), fontsize=7)
        floors = [r[floor_key] for r in results if r.get(floor_key) is not None]
        if floors:
            ax.axhline(floors[0], color="grey", linestyle="--", linewidth=1, label="the input's own noise")
        if logx:
            ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel(xlabel)
        ax.set_ylabel(ylabel)
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=8)
    water = [r for r in results if r.get("water_layer")]
    if water:
        fig.suptitle("with the water layer: errors of the total B + W B_water", fontsize=10)
    fig.tight_layout()
    fig.savefig(out)
    plt.close(fig)


def by_elevation(results, out):
    fig, axes = plt.subplots(1, 2, figsize=(12, 4), dpi=110, sharey=True)
    for r in results:
        th = r["thetas_deg"]
        for ax, key in zip(axes, ("rmse_by_theta_i", "rmse_by_theta_o")):
            ax.plot(th, r[key], "o-", color=COLOURS[r["method"]], alpha=0.7, label=f"{r['method']} {label(r)}")
    axes[0].set_xlabel("light elevation from the normal, theta_i (deg)")
    axes[1].set_xlabel("view elevation from the normal, theta_o (deg)")
    axes[0].set_ylabel("RMSE (sr^-1)")
    for ax in axes:
        ax.set_yscale("log")
        ax.grid(True, alpha=0.3)
    handles, labels = axes[1].get_legend_handles_labels()
    fig.tight_layout(rect=(0, 0, 0.83, 1))
    fig.legend(handles, labels, loc="center right", fontsize=7)
    fig.savefig(out)
    plt.close(fig)


def main():
    if len(sys.argv) != 3:
        sys.exit(__doc__)
    with open(sys.argv[1], encoding="utf-8") as f:
        results = json.load(f)["results"]
    d = sys.argv[2]
    scatter(results, "ratio_8bit", "compression ratio against 8-bit RGB", os.path.join(d, "error_vs_ratio.png"))
    scatter(results, "compress_seconds", "compression time (s, 2 cores)", os.path.join(d, "error_vs_compress_time.png"))
    scatter(results, "decode_ns_per_sample", "decode time per sample (ns)", os.path.join(d, "error_vs_decode_time.png"))
    by_elevation(results, os.path.join(d, "error_by_elevation.png"))


if __name__ == "__main__":
    main()
