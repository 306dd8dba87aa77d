#!/usr/bin/env python3
"""Plots for `roadlux lamp assess`: isolux diagrams, their difference, and the 25 m screen.

Usage: plot_photometry.py isolux|difference|screen DATA.json OUT.png
The data files are written by headlamps/src/assessment.cpp; this script only draws.
"""
import json
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.colors import BoundaryNorm, LogNorm  # noqa: E402


def grid_array(g):
    e = np.asarray(g["lx"], dtype=float).reshape(g["ny"], g["nx"])
    x = np.linspace(g["x0"], g["x1"], g["nx"])
    y = np.linspace(g["y0"], g["y1"], g["ny"])
    return x, y, e


def crop(ax, x, y, mask, road):
    """Zooms onto where the light is (mask), keeping the whole road width in view."""
    if not mask.any():
        return
    xs = x[mask.any(axis=0)]
    ys = y[mask.any(axis=1)]
    xmax = min(x[-1], max(30.0, xs.max() * 1.15))
    lines = road["lane_lines_y"]
    ymin = max(y[0], min(ys.min(), min(lines)) - 2.0)
    ymax = min(y[-1], max(ys.max(), max(lines)) + 2.0)
    ax.set_xlim(x[0], xmax)
    ax.set_ylim(ymin, ymax)


def draw_road(ax, road, x0, x1):
    lines = road["lane_lines_y"]
    for k, y in enumerate(lines):
        edge = k == 0 or k == len(lines) - 1
        ax.plot([x0, x1], [y, y], color="white", lw=1.2 if edge else 0.8,
                ls="-" if edge else (0, (6, 6)), alpha=0.9)
    ax.plot([0], [0], marker=">", color="white", ms=9, mec="black")


def isolux(d, out):
    x, y, e = grid_array(d["grid"])
    levels = d["levels_lx"]
    fig, ax = plt.subplots(figsize=(11, 4.4), dpi=110)
    bounds = [0] + levels + [max(levels[-1] * 3, float(e.max()) + 1e-9)]
    cmap = plt.get_cmap("inferno", len(bounds) - 1)
    mesh = ax.contourf(x, y, e, levels=bounds, cmap=cmap, norm=BoundaryNorm(bounds, cmap.N))
    cs = ax.contour(x, y, e, levels=levels, colors="cyan", linewidths=0.8)
    ax.clabel(cs, fmt="%g lx", fontsize=7)
    draw_road(ax, d["road"], x[0], x[-1])
    crop(ax, x, y, e >= 0.5 * levels[0], d["road"])
    ax.set_xlabel("distance ahead of the vehicle origin, x (m)")
    ax.set_ylabel("lateral, y (m, left positive)")
    ax.set_aspect("equal")
    ax.set_title(d["title"], fontsize=10)
    fig.colorbar(mesh, ax=ax, label="illuminance on the road (lx)", ticks=bounds[:-1], fraction=0.03, pad=0.01)
    fig.tight_layout()
    fig.savefig(out)


def difference(d, out):
    x, y, e = grid_array(d["grid"])
    lim = max(float(np.abs(e).max()), 1e-6)
    lim = min(lim, 30.0)
    fig, ax = plt.subplots(figsize=(11, 4.4), dpi=110)
    mesh = ax.pcolormesh(x, y, e, cmap="RdBu_r", vmin=-lim, vmax=lim, shading="auto")
    levels = [v for v in d["levels_lx"] if -lim < v < lim]
    if levels:
        cs = ax.contour(x, y, e, levels=levels, colors="black", linewidths=0.6)
        ax.clabel(cs, fmt="%+g lx", fontsize=7)
    draw_road(ax, d["road"], x[0], x[-1])
    crop(ax, x, y, np.abs(e) >= d.get("crop_lx", 0.25), d["road"])
    ax.set_xlabel("distance ahead of the vehicle origin, x (m)")
    ax.set_ylabel("lateral, y (m)")
    ax.set_aspect("equal")
    ax.set_title(d["title"] + d.get("note", " (red: A brighter)"), fontsize=10)
    fig.colorbar(mesh, ax=ax, label=d.get("colorbar", "E_A - E_B (lx)"), fraction=0.03, pad=0.01)
    fig.tight_layout()
    fig.savefig(out)


def screen(d, out):
    lamps = d["lamps"]
    fig, axes = plt.subplots(len(lamps), 1, figsize=(10, 3.3 * len(lamps)), dpi=110, squeeze=False)
    for ax, lamp in zip(axes[:, 0], lamps):
        cd = np.asarray(lamp["cd"], dtype=float).reshape(lamp["nv"], lamp["nh"])
        h = np.linspace(lamp["h0"], lamp["h1"], lamp["nh"])
        v = np.linspace(lamp["v0"], lamp["v1"], lamp["nv"])
        mesh = ax.pcolormesh(h, v, np.maximum(cd, 1.0), cmap="magma", shading="auto",
                             norm=LogNorm(vmin=10, vmax=max(float(cd.max()), 100.0)))
        cs = ax.contour(h, v, cd, levels=[350, 625, 1700, 5100, 10100], colors="white", linewidths=0.6)
        ax.clabel(cs, fmt="%g cd", fontsize=7)
        for z in lamp["zones"]:
            poly = np.asarray(z["polygon"] + [z["polygon"][0]])
            ax.plot(poly[:, 0], poly[:, 1], color="deepskyblue", lw=1)
            ax.text(poly[:, 0].mean(), poly[:, 1].max() + 0.2, z["name"], color="deepskyblue", fontsize=7, ha="center")
        for p in lamp["points"]:
            ax.plot(p["h"], p["v"], marker="o", ms=6, mec="black", color="lime" if p["pass"] else "red")
            ax.annotate(p["name"], (p["h"], p["v"]), textcoords="offset points", xytext=(5, 4), color="white", fontsize=7)
        ax.axhline(0, color="grey", lw=0.5)
        ax.axvline(0, color="grey", lw=0.5)
        ax.set_xlabel("H (deg, right positive)")
        ax.set_ylabel("V (deg, up positive)")
        ax.set_title(f"{d['title']}: {lamp['name']} on the 25 m screen (green pass, red fail)", fontsize=10)
        fig.colorbar(mesh, ax=ax, label="intensity (cd)", fraction=0.03, pad=0.01)
    fig.tight_layout()
    fig.savefig(out)


def main():
    if len(sys.argv) != 4 or sys.argv[1] not in ("isolux", "difference", "screen"):
        sys.exit(__doc__)
    with open(sys.argv[2], encoding="utf-8") as f:
        data = json.load(f)
    {"isolux": isolux, "difference": difference, "screen": screen}[sys.argv[1]](data, sys.argv[3])


if __name__ == "__main__":
    main()
