# SPDX-License-Identifier: BSD-3-Clause
"""tools/fit_confidence.py on small made-up runs: the thresholds' rules (fitting precision, above every fitting
negative that meets the minimums, the looser corroboration threshold) and a reproducible refit."""
import csv
import json
import os
import subprocess
import sys
import tempfile
import unittest

import numpy as np

TOOLS = os.path.join(os.path.dirname(__file__), "..", "..", "tools")
sys.path.insert(0, TOOLS)
import fit_confidence as fc  # noqa: E402


def write_run(folder, rows):
    os.makedirs(folder, exist_ok=True)
    names = ["method", "benchmark", "scene", "i", "j", "overlap", "evaluated", "converged", "rre_deg", "rte"]
    names += ["cf_" + n for n in fc.EVIDENCE]
    with open(os.path.join(folder, "pairs.csv"), "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=names)
        w.writeheader()
        for r in rows:
            w.writerow(r)


def result(rng, method, scene, k, evidence, right, negative=False):
    """One result whose evidence grows with `evidence` (plus noise); every feature meets the minimums."""
    r = {"method": method, "benchmark": "3DMatch", "scene": "negatives" if negative else scene, "i": k, "j": k + 3,
         "overlap": -1 if negative else 0.5, "evaluated": 1, "converged": 1,
         "rre_deg": 1.0 if right else 90.0, "rte": 0.05 if right else 1.0}
    for n in fc.EVIDENCE:
        r["cf_" + n] = evidence + rng.normal(0.0, 0.6)
    r["cf_log_inliers"] = 3.0 + max(0.0, evidence) + abs(rng.normal(0.0, 0.5))
    r["cf_log_surface_spread"] = 1.5 + abs(rng.normal(0.0, 0.3))
    return r


class FitConfidence(unittest.TestCase):
    def make_runs(self, root):
        # Per set and descriptor 300 right results, 60 wrong ones that look a little right and 20 negative
        # pairs that look wrong, but for one of the first set with the strongest evidence of all: one wrong
        # result among 900 keeps the fitting precision (99.8%), so only the negatives rule keeps it out.
        rng = np.random.default_rng(3)
        runs = []
        for s in range(3):
            rows, negatives = [], []
            for m in ("scnn", "fpfh"):
                rows += [result(rng, m, "room-%d" % s, k, 1.0, right=True) for k in range(300)]
                rows += [result(rng, m, "room-%d" % s, 300 + k, 0.7, right=False) for k in range(60)]
                negatives += [result(rng, m, "", k, 3.0 if s == 0 and k == 0 else -1.0, right=False, negative=True)
                              for k in range(20)]
            runs.append(os.path.join(root, "set%d" % s, "clean"))
            write_run(runs[-1], rows)
            runs.append(os.path.join(root, "set%d" % s, "neg"))
            write_run(runs[-1], negatives)
        return runs

    def test_thresholds_and_a_reproducible_refit(self):
        with tempfile.TemporaryDirectory() as root:
            runs = self.make_runs(root)
            out_a, out_b = os.path.join(root, "a.json"), os.path.join(root, "b.json")
            for out in (out_a, out_b):
                subprocess.run([sys.executable, os.path.join(TOOLS, "fit_confidence.py"), "--fit", *runs, "--out", out,
                                "--cross-validate"], check=True, capture_output=True, text=True)
            with open(out_a) as f:
                model = json.load(f)
            with open(out_b) as f:
                self.assertEqual(model, json.load(f))
            rows = fc.read_runs(runs, 0.3)
            for key in ("scnn", "fpfh"):
                m = model[key]
                self.assertGreaterEqual(m["corroboration_threshold"], 0.5)
                self.assertLessEqual(m["corroboration_threshold"], m["threshold"])
                sub = [r for r in rows if fc.method_key(r["method"]) == key]
                p = fc.predict(m, fc.features(sub, m["features"]))
                negative = np.array([r["scene"] == "negatives" for r in sub])
                self.assertTrue(negative.any())
                self.assertLess(p[negative].max(), m["threshold"])  # no fitting negative reaches it
                right = np.array([r["correct"] for r in sub])
                for threshold, precision in ((m["threshold"], fc.FIT_PRECISION),
                                             (m["corroboration_threshold"], fc.TARGET_PRECISION)):
                    kept = p >= threshold
                    self.assertGreater(kept.sum(), 0)
                    self.assertGreaterEqual(right[kept].mean(), precision)
                # The corroboration threshold is the lowest at the target precision: a little lower loses it.
                looser = p >= np.max(p[p < m["corroboration_threshold"]])
                self.assertLess(right[looser].mean(), fc.TARGET_PRECISION)


if __name__ == "__main__":
    unittest.main()
