#!/usr/bin/env python3
"""HDR-FLIP of test images against a reference, for `roadlux bench btf-render`.

Usage: flip_eval.py OUT.json PPD REF.exr TEST.exr [TEST.exr ...]

HDR-FLIP (Andersson et al., "Visualizing Errors in Rendered High Dynamic Range Images",
Eurographics 2021) from NVIDIA's flip-evaluator package (PyPI), which scripts/setup.sh installs in
.venv-flip. The images are linear Rec.709 in cd/m2; FLIP picks its exposure range from the
reference. PPD: the display's pixels per degree of visual angle (the bench passes its camera's:
width / horizontal field of view). Writes {"ppd": ..., "results": [{"test": PATH, "mean_flip": x}]}
to OUT.json.tmp, then renames it.
"""
import json
import os
import sys


def main():
    if len(sys.argv) < 5:
        sys.exit(__doc__)
    try:
        import flip_evaluator as flip
    except ImportError as e:
        sys.exit("flip_eval.py: %s; scripts/setup.sh installs flip-evaluator in .venv-flip" % e)
    out, ppd, ref = sys.argv[1], float(sys.argv[2]), sys.argv[3]
    results = []
    for test in sys.argv[4:]:
        _, mean, params = flip.evaluate(ref, test, "HDR", applyMagma=False, parameters={"ppd": ppd})
        results.append({"test": test, "mean_flip": float(mean), "exposures": [params.get("startExposure"), params.get("stopExposure")]})
    tmp = out + ".tmp"
    with open(tmp, "w") as f:
        json.dump({"ppd": ppd, "results": results}, f, indent=1)
    os.replace(tmp, out)


if __name__ == "__main__":
    main()
