# SPDX-License-Identifier: BSD-3-Clause
"""The native form (the record spherenet's own kernels run) computes the model's function, and files in
the inference form give back their training-form weights."""
import json
import os
import tempfile
import unittest

import torch

from . import helpers  # noqa: F401  (thread count)
import export_model
import model_io
import native_form
from .test_inference_form import randomised


def sparse_grids(meta, n: int, seed: int) -> torch.Tensor:
    g = torch.Generator().manual_seed(seed)
    x = torch.rand(*model_io.input_shape(meta, n), generator=g) * 4.0
    x[x < 2.0] = 0.0
    return x


class NativeFormTest(unittest.TestCase):
    def test_record_computes_the_model_for_every_compact_net(self):
        for name in ("scnn-w4", "scnn-w8", "scnn-w8-msf"):
            model = model_io.InputNorm(randomised(name, 5), 12000.0 / 2048.0, "log1p").eval()
            meta = export_model.default_meta(model.net)
            x = sparse_grids(meta, 6, 1)
            with torch.no_grad():
                diff = (native_form.reference_forward(native_form.native_blob(model), x) - model(x)).abs().max()
            self.assertLess(float(diff), 1e-5, name)

    def test_export_writes_the_record_and_add_record_rebuilds_it_from_the_inference_form(self):
        model = randomised("scnn-w8", 7)
        with tempfile.TemporaryDirectory() as d:
            path = os.path.join(d, "m.pt")
            export_model.export(model, {}, path)
            extra = {native_form.RECORD: "", model_io.METADATA_FILE: ""}
            torch.jit.load(path, _extra_files=extra)
            written = extra[native_form.RECORD]
            self.assertEqual(written[:8], native_form.MAGIC)
            self.assertEqual(json.loads(extra[model_io.METADATA_FILE])["inference_form"], "flat2d-cl")
            # Rebuilt from the file's folded weights alone, the record must compute the same function.
            out = os.path.join(d, "again.pt")
            self.assertLess(native_form.add_record(path, out), 1e-5)
            again = {native_form.RECORD: ""}
            torch.jit.load(out, _extra_files=again)
            x = sparse_grids(export_model.default_meta(model), 4, 2)
            a = native_form.reference_forward(written, x)
            b = native_form.reference_forward(again[native_form.RECORD], x)
            self.assertLess(float((a - b).abs().max()), 1e-6)


if __name__ == "__main__":
    unittest.main()
