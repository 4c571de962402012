# SPDX-License-Identifier: BSD-3-Clause
"""The inference form (Conv2d-only, channels-last) computes the training form's function."""
import os
import tempfile
import unittest

import torch

from . import helpers  # noqa: F401  (thread count)
import export_model
import inference_form
import make_fixture_models
import model_io
import spherenet_models as sm


def randomised(name_or_spec, seed: int) -> torch.nn.Module:
    torch.manual_seed(seed)
    model = sm.build(name_or_spec)
    make_fixture_models.randomise_bn(model, torch.Generator().manual_seed(seed + 1))
    return model.eval()


class InferenceFormTest(unittest.TestCase):
    def test_same_function_for_every_compact_net(self):
        for name in ("scnn-w4", "scnn-w8", "scnn-w8-msf", "scnn-w12-msf"):
            model = randomised(name, 3)
            flat = inference_form.to_inference_form(model)
            self.assertIsInstance(flat, inference_form.FlatSCNN)
            self.assertFalse(any(isinstance(m, torch.nn.Conv3d) for m in flat.modules()))
            x = torch.rand(*model.spec.input_shape(5), generator=torch.Generator().manual_seed(1)) * 3.0
            with torch.no_grad():
                ref, got = model(x), flat(x)
                rolled = flat(torch.roll(x, shifts=9, dims=-1))
            self.assertLess(float((ref - got).abs().max()), 1e-5, name)
            self.assertLess(float((got - rolled).abs().max()), 1e-4, name)  # still azimuth invariant

    def test_a_wrong_weight_layout_would_be_seen(self):
        # The MSF input's channels are (channel, radial bin) pairs: swapping two input channels of the
        # first folded layer must change the output (the test above can fail).
        model = randomised("scnn-w8-msf", 4)
        flat = inference_form.to_inference_form(model)
        with torch.no_grad():
            w = flat.layers[0].conv.weight
            w[:, [0, 5]] = w[:, [5, 0]]
        x = torch.rand(*model.spec.input_shape(3), generator=torch.Generator().manual_seed(2))
        with torch.no_grad():
            self.assertGreater(float((model(x) - flat(x)).abs().max()), 1e-3)

    def test_wrapper_and_file_round_trip(self):
        net = randomised("scnn-w4", 6)
        wrapped = model_io.InputNorm(net, 2.5, "log1p")
        wrapped.spec = net.spec
        with tempfile.TemporaryDirectory() as tmp:
            training_form = os.path.join(tmp, "train_form.pt")
            export_model.export(wrapped, {"radius": 0.3}, training_form, fast_form=False)
            self.assertNotIn("inference_form", export_model.read_meta(training_form))
            model, meta = export_model.model_from_file(training_form)
            out = os.path.join(tmp, "flat.pt")
            export_model.export(model, meta, out)
            export_model.check_export(wrapped, meta, out)  # raises if it differs
            flat_meta = export_model.read_meta(out)
            self.assertEqual(flat_meta["inference_form"], inference_form.FORM)
            self.assertEqual(flat_meta["flops_per_patch"], meta["flops_per_patch"])
            self.assertGreaterEqual(flat_meta["inference_flops_per_patch"], meta["flops_per_patch"])
            with self.assertRaises(model_io.InputError):  # already converted
                export_model.model_from_file(out)


if __name__ == "__main__":
    unittest.main()
