#!/usr/bin/env python3
"""Plot for `roadlux bench btf-render --report DIR`: image error against frame time.

Usage: plot_btf_sweep.py SWEEP.json OUT.png
One column per view (day, night). Top: RMSE (cd/m2) of the road half of the frame against the
uncompressed BTF's frame; middle: HDR-FLIP over the same pixels (left out when flip-evaluator is
not installed); x: the road pass's GPU time per frame. Bottom: the RMSE with both at mip level 0
(the compression alone, without the coarse levels) against the compressed file's bytes. One series per method (cmf over k, pca
over c, per sample pair and factored), single points for the Phong baselines; the reference's own time is a vertical line and
the input's noise floor (the uncompressed BTF at spp 16 against the spp-4 reference) a dashed one.
"""
import json
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

STYLE = {"cmf": ("o-", "tab:blue"), "pca": ("s-", "tab:orange"), "pca-factored": ("^-", "tab:purple"),
         "phong": ("x", "tab:gray"), "phong-textured": ("D", "tab:green")}


def main():
    if len(sys.argv) != 3:
        sys.exit(__doc__)
    d = json.load(open(sys.argv[1]))
    rows = d["rows"]
    views = []
    for r in rows:
        if r["view"] not in views:
            views.append(r["view"])
    has_flip = any(r.get("flip") is not None for r in rows)
    metrics = [("rmse_cd_m2", "RMSE, cd/m\u00b2")] + ([("flip", "HDR-FLIP (mean)")] if has_flip else [])
    # The last row: the compression alone (mip level 0 on both sides) against the file's size.
    metrics.append(("rmse_level0_cd_m2", "RMSE at mip level 0, cd/m\u00b2"))
    fig, axes = plt.subplots(len(metrics), len(views), figsize=(6 * len(views), 4.2 * len(metrics)), dpi=110, squeeze=False)
    for col, view in enumerate(views):
        vr = [r for r in rows if r["view"] == view]
        ref = [r for r in vr if r["method"] == "raw"]
        for row, (key, label) in enumerate(metrics):
            ax = axes[row][col]
            xkey = "bytes" if key == "rmse_level0_cd_m2" else "gpu_ms"
            for method, (style, color) in STYLE.items():
                pts = sorted([r for r in vr if r["method"] == method and r.get(key) is not None and r.get(xkey)],
                             key=lambda r: r[xkey])
                if not pts:
                    continue
                ax.plot([p[xkey] for p in pts], [max(p[key], 1e-6) for p in pts], style, color=color, label=method)
                for p in pts:
                    if p.get("param") is not None:
                        ax.annotate("%s=%s" % (p.get("param_name", ""), p["param"]), (p[xkey], max(p[key], 1e-6)), fontsize=7,
                                    xytext=(3, 3), textcoords="offset points")
            noise = [r for r in vr if r["method"] == "raw-spp16" and r.get(key) is not None]
            if noise:
                ax.axhline(max(noise[0][key], 1e-6), color="tab:red", lw=0.8, ls="--",
                           label="input noise (uncompressed at spp 16 vs 4)")
            if ref and xkey == "gpu_ms":
                ax.axvline(ref[0]["gpu_ms"], color="k", lw=0.8, ls=":", label="uncompressed (%.0f ms)" % ref[0]["gpu_ms"])
            ax.set_yscale("log")
            ax.set_xscale("log")
            ax.set_xlabel("bytes of the compressed file" if xkey == "bytes" else "road pass, GPU ms per frame")
            ax.set_ylabel(label)
            ax.set_title("%s: %s" % (view, label), fontsize=10)
            ax.grid(True, which="both", alpha=0.3)
            ax.legend(fontsize=7)
    fig.suptitle("BTF road %dx%d, %s: error against the uncompressed BTF vs frame time\n%s" % (
        d["width"], d["height"], d["material"], d.get("renderer", "")), fontsize=10)
    fig.tight_layout()
    fig.savefig(sys.argv[2])


if __name__ == "__main__":
    main()
