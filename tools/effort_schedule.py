#!/usr/bin/env python3
# SPDX-License-Identifier: BSD-3-Clause
"""What a keypoint schedule (e.g. 1000 -> 2500 -> 5000, stop at the first trusted result) would give, from
runs of one set at each count (tools/confidence_data.sh conditions k1000, k2500 and clean = 5000) and the
confidence model: per method, correct / trusted / trusted-and-wrong results of the schedule against the fixed
last count, and the mean keypoints spent per pair. Keypoints of a smaller count are the first ones of a
larger count's draw (partial Fisher-Yates), so the schedule's later rounds extend the earlier ones.

usage: effort_schedule.py --runs RUN_1000 RUN_2500 RUN_5000 [--counts 1000,2500,5000] [--model FILE]"""
import argparse
import json
import os
import sys

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import fit_confidence as fc  # noqa: E402


def judged(rows, model):
    out = {}
    for method in {r["method"] for r in rows}:
        sub = [r for r in rows if r["method"] == method]
        m = model[fc.method_key(method)]
        p = fc.predict(m, fc.features(sub, fc.model_features(model, fc.method_key(method))))
        for r, pr in zip(sub, p):
            conf = pr if r["converged"] == "1" else 0.0
            ok = conf >= m["threshold"] and fc.minimums_ok([r], m.get("minimums", {}))[0]
            out[(method, r["benchmark"], r["scene"], r["i"], r["j"])] = (bool(ok), r["correct"])
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--runs", nargs="+", required=True)
    ap.add_argument("--counts", default="1000,2500,5000")
    ap.add_argument("--model", default=os.path.join(os.path.dirname(__file__), "..", "models", "confidence.json"))
    ap.add_argument("--radius", type=float, default=0.3)
    a = ap.parse_args()
    counts = [int(c) for c in a.counts.split(",")]
    with open(a.model) as f:
        model = json.load(f)
    rounds = [judged(fc.read_runs([run], a.radius), model) for run in a.runs]
    print("| method | pairs | fixed %d: correct / trusted (wrong) | schedule: correct / trusted (wrong) | "
          "mean keypoints |" % counts[-1])
    print("|---|---|---|---|---|")
    for method in sorted({k[0] for k in rounds[-1]}, reverse=True):
        keys = [k for k in rounds[-1] if k[0] == method and all(k in r for r in rounds)]
        fixed = [rounds[-1][k] for k in keys]
        chosen, spent = [], []
        for k in keys:
            for n, r in zip(counts, rounds):
                if r[k][0] or n == counts[-1]:
                    chosen.append(r[k])
                    spent.append(n)
                    break

        def cell(results):
            return "%d / %d (%d)" % (sum(c for _, c in results), sum(t for t, _ in results),
                                     sum(t and not c for t, c in results))
        print("| %s | %d | %s | %s | %.0f |" % (method, len(keys), cell(fixed), cell(chosen), np.mean(spent)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
