#!/usr/bin/env python3
"""Plot for `roadlux bench fog --report DIR`: airlight error against run time.

Usage: plot_fog.py FOG.json OUT.png
Left: the analytic airlight's F table, relative error (median, p95, max against quadrature)
against its size (its lookup time does not depend on the size), one point per table. Right: the ego beams' march, per-pixel
relative error (median, p95) of the frame against a full-resolution 128-sample march, against the pass's time, one
line per resolution, one point per sample count. Third, where the JSON has them ("march_shapes"): targets of other
shapes, one point each, labelled columns x rows / samples.
"""
import json
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def main():
    if len(sys.argv) != 3:
        sys.exit(__doc__)
    d = json.load(open(sys.argv[1]))
    shapes = d.get("march_shapes", [])
    fig, axes = plt.subplots(1, 3 if shapes else 2, figsize=(18 if shapes else 12, 4.6), dpi=110)
    a, b = axes[0], axes[1]
    for key, style, label in (("median_rel", "o-", "median"), ("p95_rel", "s--", "p95"), ("max_rel", "^:", "max")):
        xs = [t["bytes"] for t in d["tables"]]
        ys = [max(t[key], 1e-9) for t in d["tables"]]
        a.plot(xs, ys, style, label=label)
    for t in d["tables"]:
        a.annotate("%dx%d%s" % (t["nodes"][0], t["nodes"][1], " (in use)" if t["in_use"] else ""),
                   (t["bytes"], max(t["p95_rel"], 1e-9)), fontsize=7, xytext=(3, 3), textcoords="offset points")
    a.axhline(0.01, color="grey", lw=0.8, ls=":")
    a.axhline(0.03, color="grey", lw=0.8, ls=":")
    a.set_yscale("log")
    a.set_xscale("log")
    ns = [t["lookup_ns"] for t in d["tables"]]
    a.set_xlabel("table size, bytes (R32F); a lookup costs %.0f-%.0f ns on the CPU whatever the size" % (min(ns), max(ns)))
    a.set_ylabel("relative error against quadrature")
    a.set_title("analytic airlight: F table size (%d geometries, V 30-1000 m)" % d["table_geometries"], fontsize=9)
    a.legend(fontsize=8)
    for k, down in enumerate(sorted({m["downsample"] for m in d["march"]})):
        ms = [m for m in d["march"] if m["downsample"] == down]
        color = "C%d" % k
        b.plot([m["pass_ms"] for m in ms], [max(m["median_rel"], 1e-9) for m in ms], "o-", color=color,
               label="1/%d resolution, median" % down)
        b.plot([m["pass_ms"] for m in ms], [max(m["p95_rel"], 1e-9) for m in ms], "s--", color=color, alpha=0.6,
               label="1/%d resolution, p95" % down)
        for m in ms:
            b.annotate("%d%s" % (m["samples"], "*" if m["in_use"] else ""), (m["pass_ms"], max(m["median_rel"], 1e-9)),
                       fontsize=7, xytext=(3, 3), textcoords="offset points")
    b.set_yscale("log")
    b.set_xlabel("beam airlight pass, ms (%s)" % d["renderer"].split(" (")[0])
    b.set_ylabel("per-pixel relative error of the frame")
    b.set_title("ego beams' march (%dx%d; labels: samples a lamp, * in use)" % (d["width"], d["height"]), fontsize=9)
    b.legend(fontsize=8)
    if shapes:
        c = axes[2]
        for key, style, label in (("median_rel", "o", "median"), ("p95_rel", "s", "p95")):
            c.plot([m["pass_ms"] for m in shapes], [m[key] for m in shapes], style, label=label)
            for m in shapes:
                c.annotate("%dx%d/%d%s" % (m["target"][0], m["target"][1], m["samples"], "*" if m["in_use"] else ""),
                           (m["pass_ms"], m[key]), fontsize=7, xytext=(3, 2), textcoords="offset points")
        c.set_yscale("log")
        c.set_xlabel("beam airlight pass, ms")
        c.set_ylabel("per-pixel relative error of the frame")
        c.set_title("march target shapes (columns x rows / samples, * in use)", fontsize=9)
        c.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(sys.argv[2])


if __name__ == "__main__":
    main()
