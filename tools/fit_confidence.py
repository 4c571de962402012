#!/usr/bin/env python3
# SPDX-License-Identifier: BSD-3-Clause
"""Fits the confidence model (boosted regression trees per descriptor) on the cf_* columns of
spherenet_benchmark pairs.csv files from synthetic pairs (tools/confidence_data.sh), writes it as the
models/confidence.json the library embeds, and reports precision, recall and expected calibration error
(ECE) of `trusted = confidence >= threshold` on the fitting runs and on checking runs.

A result is correct when it converged with RRE < 15 deg and RTE < --radius (the support radius R, 0.3 m
indoors). Pairs of a "negatives" scene have no true transform: every result there is wrong.

usage: fit_confidence.py --fit RUN... [--check RUN...] [--out models/confidence.json]
       fit_confidence.py --model models/confidence.json --check RUN...   (check only)
  fit_confidence.py --as-run --check RUN...   (the runs' own trusted column, e.g. an older verdict)
  RUN: a folder with pairs.csv; --png FILE: reliability diagram of the checking runs; --cross-validate: the
  leave-one-scene-out check the features and minimums were chosen by."""
import argparse
import csv
import json
import math
import os
import struct
import sys
import zlib

import numpy as np

TARGET_PRECISION = 0.995
# The threshold is set where the fitting runs reach this precision, stricter than the target, so that the
# target still holds on data the model has not seen; and above every fitting negative pair's confidence.
FIT_PRECISION = 0.998
# Boosting: this many regression trees of this depth, each step shrunk by the learning rate; the L2 penalty on
# leaf values and the least hessian weight per leaf keep leaves of a few results from deciding alone (chosen by
# the leave-one-scene-out cross-validation; deeper trees trusted more wrong results there).
TREES, DEPTH, LEARNING_RATE = 100, 2, 0.1
LEAF_L2, MIN_LEAF_WEIGHT = 1.0, 2.0


def read_runs(folders, radius):
    rows = []
    for folder in folders:
        with open(os.path.join(folder, "pairs.csv")) as f:
            for r in csv.DictReader(f):
                if r["evaluated"] != "1":
                    continue
                r["run"] = "/".join(os.path.normpath(folder).split(os.sep)[-2:])
                r["negative"] = r["scene"] == "negatives"  # a pair of different scenes (no true transform)
                r["correct"] = (not r["negative"] and r["converged"] == "1" and 0 <= float(r["rre_deg"]) < 15.0
                                and 0 <= float(r["rte"]) < radius)
                rows.append(r)
    return rows


def features(rows, names):
    return np.array([[float(r["cf_" + n]) for n in names] for r in rows], dtype=np.float64)


# The evidence features of each descriptor's model (the library computes these and more:
# confidence_feature_names() in src/registration/confidence.cpp, each a cf_* column of pairs.csv).
EVIDENCE = ["log_inliers", "log_inlier_ratio", "log_spread", "flatness", "rival_margin", "free_space_share",
            "free_space_scored", "surface_on", "surface_tight", "surface_free_space", "surface_free_space_scored",
            "log_surface_constraint", "log_surface_spread"]
FEATURES = {"scnn": EVIDENCE, "fpfh": EVIDENCE}
# Nor is a result trusted below these minimums, whatever its confidence (the library applies the same rule):
# surfaces that agree over less than 2 trust distances (R / 3) in their thinnest direction (one wall, one
# floor, one thin object) do not fix a rigid motion; nor do fewer than 10 matches within the trust distance
# (held-out models trusted wrong poses on 4 to 8). The spread is the agreeing surface's, not the matches':
# at low overlap the matches cluster where the descriptors are distinctive, and the matches' spread held back
# most right results there (docs/results/confidence.md).
MINIMUMS = {key: {"log_surface_spread": math.log(2.0 + 1e-3), "log_inliers": math.log1p(10)}
            for key in ("scnn", "fpfh")}


def feature_names(rows, key):
    missing = [n for n in FEATURES[key] if "cf_" + n not in rows[0]]
    if missing:
        sys.exit("the runs lack the features %s (made by an older spherenet_benchmark?)" % missing)
    return FEATURES[key]


def model_features(model, key):
    """The features of a descriptor's model (its own list, else the file's)."""
    return model[key].get("features", model.get("features"))


def fit_tree(x, g, h, depth):
    """One regression tree on the loss's gradients g and hessians h (Newton boosting): the split of largest
    gain at each node, leaves -sum(g) / (sum(h) + LEAF_L2). Returns its nodes [feature, threshold, left,
    right, value] (feature -1: a leaf), root first, children after their parent."""
    nodes = []

    def grow(rows, d):
        k = len(nodes)
        nodes.append(None)
        G, H = g[rows].sum(), h[rows].sum()
        best = split(rows, G, H) if d > 0 else None
        if best is None:
            nodes[k] = [-1, 0.0, 0, 0, float(-G / (H + LEAF_L2))]
            return k
        j, t = best
        left = rows[x[rows, j] <= t]
        right = rows[x[rows, j] > t]
        nodes[k] = [j, t, grow(left, d - 1), 0, 0.0]
        nodes[k][3] = grow(right, d - 1)
        return k

    def split(rows, G, H):
        best, gain_best = None, 1e-9
        for j in range(x.shape[1]):
            order = rows[np.argsort(x[rows, j], kind="stable")]
            xs, cg, ch = x[order, j], np.cumsum(g[order]), np.cumsum(h[order])
            ok = np.flatnonzero((xs[:-1] < xs[1:]) & (ch[:-1] >= MIN_LEAF_WEIGHT) & (H - ch[:-1] >= MIN_LEAF_WEIGHT))
            if not len(ok):
                continue
            gl, hl = cg[ok], ch[ok]
            gain = gl ** 2 / (hl + LEAF_L2) + (G - gl) ** 2 / (H - hl + LEAF_L2) - G ** 2 / (H + LEAF_L2)
            i = int(np.argmax(gain))
            if gain[i] > gain_best:
                gain_best, best = gain[i], (j, float(0.5 * (xs[ok[i]] + xs[ok[i] + 1])))
        return best

    grow(np.arange(len(g)), depth)
    return nodes


def tree_value(nodes, x):
    out = np.empty(len(x))
    for i, row in enumerate(x):
        k = 0
        while nodes[k][0] >= 0:
            k = nodes[k][2] if row[nodes[k][0]] <= nodes[k][1] else nodes[k][3]
        out[i] = nodes[k][4]
    return out


def fit_boosted(x, y):
    """Gradient-boosted trees on the logistic loss; each tree's leaves already shrunk by the learning rate."""
    share = min(max(y.mean(), 1e-3), 1 - 1e-3)
    bias = math.log(share / (1 - share))
    z, trees = np.full(len(y), bias), []
    for _ in range(TREES):
        p = 1.0 / (1.0 + np.exp(-z))
        nodes = fit_tree(x, p - y, p * (1 - p), DEPTH)
        for n in nodes:
            n[4] *= LEARNING_RATE
        trees.append(nodes)
        z += tree_value(nodes, x)
    return {"trees": trees, "bias": bias}


def predict(model, x):
    z = np.full(len(x), model["bias"])
    for nodes in model["trees"]:
        z += tree_value(nodes, x)
    return 1.0 / (1.0 + np.exp(-z))


def minimums_ok(rows, minimums):
    """Whether each row meets every minimum (feature name -> lowest value) of the model."""
    return np.array([all(float(r["cf_" + n]) >= v - 1e-12 for n, v in minimums.items()) for r in rows], dtype=bool)


def choose_threshold(p, y, precision_wanted):
    """The lowest threshold whose trusted set keeps at least that precision (at least 0.5)."""
    order = np.argsort(-p)
    precision = np.cumsum(y[order]) / np.arange(1, len(p) + 1)
    ok = np.flatnonzero(precision >= precision_wanted)
    return max(0.5, float(p[order[ok.max()]])) if len(ok) else 1.0


def threshold_at(p, y, ok, precision_wanted):
    """The threshold at that precision with the minimums (ok) and without them: the stricter."""
    return max(choose_threshold(np.where(ok, p, 0.0), y, precision_wanted), choose_threshold(p, y, precision_wanted))


def ece(p, y, bins=10):
    total = 0.0
    for b in range(bins):
        lo, hi = b / bins, (b + 1) / bins
        m = (p >= lo) & ((p < hi) if b < bins - 1 else (p <= hi))
        if m.any():
            total += m.sum() / len(p) * abs(y[m].mean() - p[m].mean())
    return total


def scores(trusted, y):
    tp, fp = int((trusted & y).sum()), int((trusted & ~y).sum())
    precision = tp / (tp + fp) if tp + fp else float("nan")
    recall = tp / int(y.sum()) if y.sum() else float("nan")
    return tp, fp, int(y.sum()), precision, recall


def judge(rows, model, method, as_run):
    """Confidence and verdict of each row: the model's, or (as_run) the trusted column of the build that ran it."""
    if as_run:
        trusted = np.array([r["trusted"] == "1" for r in rows])
        return trusted.astype(float), trusted
    m = model[method_key(method)]
    p = predict(m, features(rows, model_features(model, method_key(method))))
    p[[r["converged"] != "1" for r in rows]] = 0.0
    return p, (p >= m["threshold"]) & minimums_ok(rows, m.get("minimums", {}))


def table(rows, model, title, as_run=False):
    print("\n%s\n\n| method | set | results | correct | trusted (wrong) | precision | recall | ECE |" % title)
    print("|---|---|---|---|---|---|---|---|")
    for method in sorted({r["method"] for r in rows}, reverse=True):
        for name, pick in subsets(rows):
            sub = [r for r in rows if r["method"] == method and pick(r)]
            if not sub:
                continue
            p, trusted = judge(sub, model, method, as_run)
            y = np.array([r["correct"] for r in sub])
            tp, fp, pos, precision, recall = scores(trusted, y)
            calibration = "-" if as_run else "%.3f" % ece(p, y)
            print("| %s | %s | %d | %d | %d (%d) | %s | %s | %s |" % (
                method, name, len(sub), pos, tp + fp, fp, pct(precision), pct(recall), calibration))


def subsets(rows):
    """All results, negatives, low and high overlap, and each run (condition) when there are several."""
    def overlap(r):
        return float(r["overlap"])
    out = [("all", lambda r: True),
           ("negatives", lambda r: r["negative"]),
           ("overlap 10-30%", lambda r: not r["negative"] and 0.1 <= overlap(r) < 0.3),
           ("overlap >= 30%", lambda r: not r["negative"] and overlap(r) >= 0.3)]
    out += [(b + " pairs", lambda r, b=b: not r["negative"] and r["benchmark"] == b)
            for b in ("3DMatch", "3DLoMatch")]
    runs = sorted({r["run"] for r in rows})
    if len(runs) > 1:
        out += [("run " + run, lambda r, run=run: r["run"] == run) for run in runs]
    return out


def pct(x):
    return "-" if math.isnan(x) else "%.1f%%" % (100 * x)


def method_key(method):
    return "fpfh" if method.startswith("fpfh") else "scnn"


def fit(rows):
    model = {"about": "spherenet confidence model: boosted regression trees per descriptor over the evidence "
                      "features (include/spherenet/registration/confidence.hpp), fitted by tools/fit_confidence.py "
                      "on synthetic pairs only",
             "target_precision": TARGET_PRECISION}
    for key in ("scnn", "fpfh"):
        names = feature_names(rows, key)
        sub = [r for r in rows if method_key(r["method"]) == key and r["converged"] == "1"]
        x, y = features(sub, names), np.array([r["correct"] for r in sub], dtype=np.float64)
        m = {"features": names}
        m.update(fit_boosted(x, y))
        m["minimums"] = MINIMUMS[key]
        # The threshold keeps the fitting precision with the minimums and without them (the stricter of the
        # two), so that neither part alone is what keeps a wrong result out; and no fitting negative that meets
        # the minimums reaches it (a pair of different rooms is the wrong answer a user can least afford).
        p, right, ok = predict(m, x), y.astype(bool), minimums_ok(sub, MINIMUMS[key])
        m["threshold"] = threshold_at(p, right, ok, FIT_PRECISION)
        negative = ok & np.array([r["negative"] for r in sub])
        if negative.any():
            m["threshold"] = max(m["threshold"], float(np.nextafter(p[negative].max(), 2.0)))
        # Where more evidence must confirm a result (cycles of a multiway scene), the target precision is bar
        # enough: the cycles, not the confidence, keep wrong and negative pairs out.
        m["corroboration_threshold"] = min(m["threshold"], threshold_at(p, right, ok, TARGET_PRECISION))
        m["fitted_on"] = "%d converged results, %d correct" % (len(sub), int(y.sum()))
        model[key] = m
    return model


def cross_validate(rows):
    """Leave one fitting scene out (negatives go with a scene of their own set, by their first fragment's index):
    each fold fits on the other scenes and judges the one left out; prints the pooled precision and recall per
    descriptor. A scene is named by its set (the folder above the run: spherenet_synth names the scenes of
    every set alike) and its name."""
    def dataset(r):
        return r["run"].split("/")[0]
    scenes = sorted({(dataset(r), r["scene"]) for r in rows if not r["negative"]})
    of_set = {}
    for scene in scenes:
        of_set.setdefault(scene[0], []).append(scene)

    def scene_of(r):
        if not r["negative"]:
            return dataset(r), r["scene"]
        own = of_set.get(dataset(r), [(dataset(r), "negatives")])
        return own[int(r["i"]) % len(own)]
    fold = {id(r): scene_of(r) for r in rows}
    folds = sorted(set(fold.values()))  # the scenes, and the negatives of a set without scenes as their own
    print("\nLeave-one-scene-out cross-validation over %d fitting scenes\n" % len(scenes))
    print("| method | results | correct | trusted (wrong) | precision | recall | overlap 10-30% recall | negatives trusted "
          "| ECE |")
    print("|---|---|---|---|---|---|---|---|---|")
    judged_by = {"scnn": [], "fpfh": []}
    for scene in folds:
        model = fit([r for r in rows if fold[id(r)] != scene])  # both descriptors' models, each judges its own
        for key, judged in judged_by.items():
            held = [r for r in rows if method_key(r["method"]) == key and fold[id(r)] == scene]
            judged += zip(held, *judge(held, model, key, False))
    for key, judged in judged_by.items():
        y = np.array([r["correct"] for r, _, _ in judged])
        p = np.array([q for _, q, _ in judged])
        trusted = np.array([t for _, _, t in judged])
        low = np.array([not r["negative"] and 0.1 <= float(r["overlap"]) < 0.3 for r, _, _ in judged])
        negative = np.array([r["negative"] for r, _, _ in judged])
        tp, fp, pos, precision, recall = scores(trusted, y)
        print("| %s | %d | %d | %d (%d) | %s | %s | %s | %d | %.3f |" % (
            key, len(y), pos, tp + fp, fp, pct(precision), pct(recall), pct(scores(trusted & low, y & low)[4]),
            int((trusted & negative).sum()), ece(p, y)))


def reliability_png(path, rows, model, bins=10):
    """Bars: the share of correct results per confidence bin (SCNN dark, FPFH light); line: the diagonal."""
    w, h, pad = 440, 440, 40
    img = [[(255, 255, 255)] * w for _ in range(h)]

    def rect(x0, y0, x1, y1, colour):
        for yy in range(max(0, int(y0)), min(h, int(y1))):
            for xx in range(max(0, int(x0)), min(w, int(x1))):
                img[yy][xx] = colour
    plot = w - 2 * pad
    for k, (key, colour) in enumerate((("scnn", (40, 80, 160)), ("fpfh", (230, 150, 60)))):
        sub = [r for r in rows if method_key(r["method"]) == key]
        if not sub:
            continue
        p = predict(model[key], features(sub, model_features(model, key)))
        p[[r["converged"] != "1" for r in sub]] = 0.0
        y = np.array([r["correct"] for r in sub])
        for b in range(bins):
            m = (p >= b / bins) & ((p < (b + 1) / bins) if b < bins - 1 else (p <= 1.0))
            if m.any():
                x0 = pad + plot * b / bins + k * plot / bins / 2
                rect(x0 + 1, h - pad - plot * y[m].mean(), x0 + plot / bins / 2 - 1, h - pad, colour)
    for t in range(plot):
        rect(pad + t, h - pad - t - 1, pad + t + 2, h - pad - t + 1, (0, 0, 0))
    rect(pad, h - pad, w - pad, h - pad + 2, (0, 0, 0))
    rect(pad - 2, pad, pad, h - pad, (0, 0, 0))
    raw = b"".join(b"\x00" + bytes(c for px in row for c in px) for row in img)
    chunk = lambda tag, data: struct.pack(">I", len(data)) + tag + data + struct.pack(">I", zlib.crc32(tag + data))
    with open(path, "wb") as f:
        f.write(b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, 8, 2, 0, 0, 0))
                + chunk(b"IDAT", zlib.compress(raw, 9)) + chunk(b"IEND", b""))


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--fit", nargs="*", default=[])
    ap.add_argument("--check", nargs="*", default=[])
    ap.add_argument("--model", help="check this model instead of fitting one")
    ap.add_argument("--out", default=os.path.join(os.path.dirname(__file__), "..", "models", "confidence.json"))
    ap.add_argument("--radius", type=float, default=0.3)
    ap.add_argument("--png")
    ap.add_argument("--cross-validate", action="store_true",
                    help="also judge each fitting scene by a model fitted on the others")
    ap.add_argument("--as-run", action="store_true",
                    help="judge the checking runs by their own trusted column (the verdict of the build that ran them)")
    a = ap.parse_args()
    if not a.fit and not a.model and not a.as_run:
        ap.error("--fit RUN... or --model FILE or --as-run")
    if a.as_run:
        model = None
    elif a.model:
        with open(a.model) as f:
            model = json.load(f)
    else:
        fit_rows = read_runs(a.fit, a.radius)
        model = fit(fit_rows)
        with open(a.out, "w") as f:
            json.dump(model, f, indent=1)
            f.write("\n")
        print("wrote %s (thresholds: SCNN %.3f, FPFH %.3f)" % (a.out, model["scnn"]["threshold"],
                                                              model["fpfh"]["threshold"]))
        table(fit_rows, model, "Fitting runs: " + " ".join(a.fit))
        if a.cross_validate:
            cross_validate(fit_rows)
    if a.check:
        check_rows = read_runs(a.check, a.radius)
        table(check_rows, model, "Checking runs: " + " ".join(a.check), a.as_run)
        if a.png and model:
            reliability_png(a.png, check_rows, model)
    return 0


if __name__ == "__main__":
    sys.exit(main())
