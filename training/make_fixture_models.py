# SPDX-License-Identifier: BSD-3-Clause
"""Random-weight TorchScript fixtures for the C++ runtime tests (seconds to make; not real models).

  /usr/bin/python3 training/make_fixture_models.py --out build/fixtures

Writes (all from one seed, through export_model.export, i.e. the code path real models take):
  tiny_scnn.pt            plain grid 1 x 15 x 20 x 40, descriptor 32
  tiny_scnn_msf.pt        MSF grid 3 x 5 x 20 x 40, descriptor 32
  tiny_scnn_r2.pt         tiny_scnn.pt with radius 2.0 (an "outdoor" model for choosing bundled models by scale)
  tiny_scnn_nometa.pt     valid TorchScript without spherenet.json
  tiny_scnn_baddim.pt     metadata says descriptor_dim 16, the network gives 32
  tiny_scnn_badbins.pt    metadata says n_r 9: the radial axis does not collapse to 1 -> forward fails
  tiny_scnn_badjson.pt    spherenet.json is not valid JSON
  tiny_scnn_badvalue.pt   spherenet.json has n_phi 0 and a negative radius
  tiny_scnn_torchonly.pt  tiny_scnn.pt without its native form (runs on libtorch only)
  tiny_scnn_badnative.pt  tiny_scnn.pt with its native form cut short by 10 bytes
  tiny_scnn_log1p.pt, tiny_scnn_linear.pt
                          tiny_scnn.pt inside model_io.InputNorm (log1p(x * 12000 / 2048), x * 2), the
                          wrapper trained models carry
  tiny_scnn_parity.bin, tiny_scnn_msf_parity.bin
      parity data: int32 little-endian [num_patches, grid_size, descriptor_dim], then float32
      grids [num_patches][grid_size], then float32 descriptors [num_patches][descriptor_dim] computed
      by PyTorch from the saved TorchScript file (the C++ runtime must reproduce them to 1e-5).
"""
import argparse
import json
import os
import struct
import sys

import torch

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import export_model as ex  # noqa: E402
import inference_form  # noqa: E402
import model_io  # noqa: E402
import native_form  # noqa: E402
import spherenet_models as sm  # noqa: E402

L2, L3 = sm.L2, sm.L3


def tiny_spec(msf: bool) -> sm.ScnnSpec:
    if msf:
        c3 = [L3(4, st=2), L3(8)]
    else:
        c3 = [L3(2, sr=2, st=2), L3(4, sr=2), L3(8)]
    # k=2, d=1 exercises the odd (asymmetric) padding path; the head is linear like the real nets.
    c2 = [L2(8, k=2, d=1), L2(8, d=2), L2(32, k=2, d=4, bn=False, relu=False)]
    return sm.ScnnSpec("tiny-scnn-msf" if msf else "tiny-scnn", msf, c3, c2)


def randomise_bn(model: torch.nn.Module, gen: torch.Generator) -> None:
    """Non-trivial BatchNorm statistics so that eval-mode BN is really exercised."""
    for m in model.modules():
        if isinstance(m, (torch.nn.BatchNorm2d, torch.nn.BatchNorm3d)):
            m.running_mean.copy_(torch.randn(m.num_features, generator=gen) * 0.1)
            m.running_var.copy_(torch.rand(m.num_features, generator=gen) + 0.5)
            if m.affine:
                m.weight.data.copy_(torch.rand(m.num_features, generator=gen) + 0.5)
                m.bias.data.copy_(torch.randn(m.num_features, generator=gen) * 0.1)


def random_grids(shape, gen: torch.Generator) -> torch.Tensor:
    """Sparse non-negative vote sums, roughly like real spherical voxel grids."""
    return torch.rand(*shape, generator=gen) * (torch.rand(*shape, generator=gen) < 0.3) * 4.0


def write_parity(path_pt: str, path_bin: str, shape, gen: torch.Generator, n: int = 5) -> None:
    grids = random_grids((n,) + tuple(shape[1:]), gen)
    with torch.no_grad():
        desc = torch.jit.load(path_pt).eval()(grids)
    with open(path_bin, "wb") as f:
        f.write(struct.pack("<3i", n, grids[0].numel(), desc.shape[1]))
        f.write(grids.contiguous().numpy().astype("<f4").tobytes())
        f.write(desc.contiguous().numpy().astype("<f4").tobytes())


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", required=True)
    args = ap.parse_args()
    os.makedirs(args.out, exist_ok=True)
    torch.set_num_threads(1)
    torch.manual_seed(1234)
    gen = torch.Generator().manual_seed(1234)
    out = lambda n: os.path.join(args.out, n)  # noqa: E731
    meta_common = {"trained_on": "fixture (random weights)"}

    for msf in (False, True):
        model = sm.build(tiny_spec(msf))
        randomise_bn(model, gen)
        stem = "tiny_scnn_msf" if msf else "tiny_scnn"
        ex.export(model, dict(meta_common), out(stem + ".pt"))
        write_parity(out(stem + ".pt"), out(stem + "_parity.bin"), model.spec.input_shape(1), gen)
        if msf:
            continue
        for mode, scale in (("log1p", 12000.0 / 2048.0), ("linear", 2.0)):
            wrapped = model_io.InputNorm(model, scale, mode)
            wrapped.spec = model.spec
            ex.export(wrapped, dict(meta_common), out(f"tiny_scnn_{mode}.pt"))
        ex.export(model, dict(meta_common, radius=2.0), out("tiny_scnn_r2.pt"))
        ex.export(model, dict(meta_common), out("tiny_scnn_nometa.pt"), with_metadata=False)
        ex.export(model, dict(meta_common), out("tiny_scnn_torchonly.pt"), native=False)
        # A native record cut short: the loader must refuse it, naming the file.
        meta = ex.default_meta(model)
        meta.update(meta_common)
        torch.jit.save(torch.jit.script(inference_form.to_inference_form(model)), out("tiny_scnn_badnative.pt"),
                       _extra_files={ex.METADATA_FILE: json.dumps(meta, sort_keys=True),
                                     native_form.RECORD: native_form.native_blob(model)[:-10]})
        ex.export(model, dict(meta_common, descriptor_dim=16), out("tiny_scnn_baddim.pt"), validate=False)
        ex.export(model, dict(meta_common, n_r=9), out("tiny_scnn_badbins.pt"), validate=False)
        ex.export(model, dict(meta_common, n_phi=0, radius=-1.0), out("tiny_scnn_badvalue.pt"), validate=False)
        # Invalid JSON: save directly (export() always writes valid JSON).
        torch.jit.save(torch.jit.script(model.eval()), out("tiny_scnn_badjson.pt"),
                       _extra_files={ex.METADATA_FILE: '{"format": 1, "name": "tiny", "radius": '})


if __name__ == "__main__":
    main()
