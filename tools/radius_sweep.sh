#!/usr/bin/env bash
# SPDX-License-Identifier: BSD-3-Clause
# Radius sweep (the paper's support-radius ablation): spherenet_benchmark once per R with every distance scaled
# from it (--radius), one descriptor cache, then a table of FMR / IR / RR per method and R.
# usage: tools/radius_sweep.sh DATASET OUT_DIR [RADII=0.15,0.2,0.3,0.45,0.6] [extra benchmark flags...]
set -eu
root=$(cd "$(dirname "$0")/.." && pwd)
dataset=$1 out=$2 radii=${3:-0.15,0.2,0.3,0.45,0.6}
shift $(( $# >= 3 ? 3 : $# ))
bench=${SPHERENET_BUILD_DIR:-$root/build}/spherenet_benchmark
mkdir -p "$out"
for r in ${radii//,/ }; do
  "$bench" --dataset "$dataset" --methods "scnn:$root/models/spherenet_default.pt,fpfh" --radius "$r" --no-progress \
    --cache "$out/cache" --out "$out/R_$r" "$@" >"$out/R_$r.log"
done
/usr/bin/python3 - "$out" "$radii" <<'PY'
import json, sys
out, radii = sys.argv[1], sys.argv[2].split(",")
print("| R (m) | method | benchmark | FMR % | IR % | RR % (official) | registered % (all pairs) |")
print("|---|---|---|---|---|---|---|")
pct = lambda v: "-" if v is None else f"{100 * v:.1f}"
for r in radii:
    s = json.load(open(f"{out}/R_{r}/summary.json"))
    for run in s["runs"]:
        m = run["scene_mean"]
        print(f"| {r} | {run['method']} | {run['benchmark']} | {pct(m['fmr'])} | {pct(m['inlier_ratio'])} | "
              f"{pct(m['rr_official'])} | {pct(m['rr_all'])} |")
PY
