# SPDX-License-Identifier: BSD-3-Clause
"""Measures ms/patch of every registered spherical CNN on this CPU (random weights, eval mode).

  /usr/bin/python3 training/bench_models.py [--batch 256] [--threads 2] [--models scnn-w4,scnn-w8]

Modes: fp32; fp32 with the 2D part in channels-last layout (cl); bf16 autocast (CPU autocast, fp32
weights); bf16 weights (module and input converted to bfloat16: what the C++ runtime's bf16 option does).
The paper-size nets run at batch --paper-batch (default 8) because one batch of 256 takes ~15 s;
ms/patch is per patch either way. GFLOP/s uses count_flops (conv multiply-add = 2 FLOP).
"""
import argparse
import time

import torch

import spherenet_models as sm


def prepare(name: str, mode: str):
    model = sm.build(name).eval()
    if "cl" in mode:
        model.channels_last = True
        model.conv2d.to(memory_format=torch.channels_last)
    if "bf16w" in mode:
        model = model.to(torch.bfloat16)
    return torch.jit.script(model)


def time_one(model, x, mode: str, reps: int) -> float:
    if "bf16w" in mode:
        x = x.to(torch.bfloat16)
    autocast = "bf16ac" in mode

    def run():
        with torch.inference_mode(), torch.autocast("cpu", dtype=torch.bfloat16, enabled=autocast):
            return model(x)

    for _ in range(2):  # warm-up (profiling executor specialises on the first runs)
        run()
    t0 = time.perf_counter()
    for _ in range(reps):
        out = run()
    dt = (time.perf_counter() - t0) / reps
    assert out.shape[0] == x.shape[0]
    return dt


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--batch", type=int, default=256)
    ap.add_argument("--paper-batch", type=int, default=8)
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--reps", type=int, default=5)
    ap.add_argument("--models", default=",".join(sm.MODELS))
    ap.add_argument("--modes", default="fp32,fp32-cl,bf16ac,bf16ac-cl,bf16w,bf16w-cl")
    args = ap.parse_args()
    torch.set_num_threads(args.threads)
    torch.manual_seed(0)
    modes = args.modes.split(",")
    print(f"torch {torch.__version__}, {torch.get_num_threads()} threads; ms/patch (GFLOP/s)")
    print(f"| model | input | desc | MFLOP/patch | params | batch | " + " | ".join(modes) + " |")
    print("|---|---|---|---|---|---|" + "---|" * len(modes))
    for name in args.models.split(","):
        s = sm.spec(name)
        paper = name.startswith("scnn-paper")
        batch = args.paper_batch if paper else args.batch
        reps = 2 if paper else args.reps
        flops = sm.count_flops(sm.build(name), s.input_shape(1))
        params = sm.count_params(sm.build(name))
        x = torch.rand(*s.input_shape(batch)) * 3.0
        cells = []
        for mode in modes:
            dt = time_one(prepare(name, mode), x, mode, reps)
            ms = dt * 1e3 / batch
            cells.append(f"{ms:.3f} ({flops * batch / dt / 1e9:.0f})")
        shape = "x".join(str(v) for v in s.input_shape(1)[1:])
        print(f"| {name} | {shape} | {s.descriptor_dim} | {flops / 1e6:.2f} | {params / 1e3:.1f}k | {batch} | "
              + " | ".join(cells) + " |", flush=True)


if __name__ == "__main__":
    main()
