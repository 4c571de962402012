# SPDX-License-Identifier: BSD-3-Clause
"""Registry nets: input/output shapes, the MSF shape rule, pinned sizes and costs."""
import unittest

import torch

from . import helpers  # noqa: F401 (thread count)
import grid_layout
import spherenet_models as sm

# count_params / count_flops of every registry net when the single spec builder was introduced; the
# state_dict of a checkpoint only loads into the same layer list, so these must not drift.
PINNED = {
    "scnn-paper": (2240976, 5766131200, 67),
    "scnn-paper-msf": (1951872, 3128678400, 72),
    "scnn-w4": (11236, 5686400, 32),
    "scnn-w8": (40296, 19897600, 32),
    "scnn-w12": (87212, 42633600, 32),
    "scnn-w4-msf": (10904, 5600000, 26),
    "scnn-w8-msf": (37904, 17651200, 26),
    "scnn-w12-msf": (81032, 36153600, 26),
}


class GridLayoutTest(unittest.TestCase):
    def test_plain_and_msf_patch_shapes(self):
        self.assertEqual(grid_layout.patch_shape(15, 20, 40, False), (1, 15, 20, 40))
        self.assertEqual(grid_layout.patch_shape(15, 20, 40, True), (3, 5, 20, 40))
        self.assertEqual(grid_layout.grid_patch_shape({"n_r": "9", "n_theta": 4, "n_phi": 8, "msf": True}),
                         (3, 3, 4, 8))
        self.assertEqual(grid_layout.cells_per_channel(helpers.MSF_GRID), 5 * 20 * 40)


class RegistryTest(unittest.TestCase):
    def test_registry_names_in_order(self):
        self.assertEqual(sm.MODELS, ("scnn-paper", "scnn-paper-msf", "scnn-w4", "scnn-w8", "scnn-w12",
                                     "scnn-w4-msf", "scnn-w8-msf", "scnn-w12-msf"))

    def test_input_shape_follows_msf_rule(self):
        for name in sm.MODELS:
            s = sm.spec(name)
            expected = (2, 3, 5, 20, 40) if name.endswith("-msf") else (2, 1, 15, 20, 40)
            self.assertEqual(s.input_shape(2), expected, name)
            self.assertEqual(s.msf, name.endswith("-msf"))

    def test_output_shape_and_unit_norm(self):
        for name in sm.MODELS:
            with self.subTest(name=name):
                torch.manual_seed(0)
                model = sm.build(name).eval()
                batch = 1 if "paper" in name else 3  # the paper nets cost ~3-6 GFLOP a patch
                x = torch.rand(*model.spec.input_shape(batch)) * 3.0
                with torch.no_grad():
                    y = model(x)
                dim = 64 if "paper" in name else 32
                self.assertEqual(tuple(y.shape), (batch, dim))
                self.assertEqual(model.spec.descriptor_dim, dim)
                torch.testing.assert_close(y.norm(dim=1), torch.ones(batch))

    def test_params_flops_and_state_dict_size_pinned(self):
        for name, (params, flops, n_keys) in PINNED.items():
            with self.subTest(name=name):
                model = sm.build(name)
                self.assertEqual(sm.count_params(model), params)
                self.assertEqual(sm.count_flops(model, model.spec.input_shape(1)), flops)
                self.assertEqual(len(model.state_dict()), n_keys)

    def test_layer_kinds(self):
        paper, w8 = sm.spec("scnn-paper"), sm.spec("scnn-w8")
        self.assertEqual(len(paper.conv3d), 7)
        self.assertEqual([l.cout for l in paper.conv2d], [256, 256, 128, 128, 64, 64, 64])
        self.assertFalse(paper.bn_affine)
        self.assertTrue(paper.conv_bias)
        self.assertEqual([(l.sr, l.st) for l in w8.conv3d], [(2, 2), (2, 2), (1, 1)])
        for s in (paper, w8):
            head = s.conv2d[-1]
            self.assertEqual((head.k, head.bn, head.relu), (2, False, False), s.name)  # linear last layer
            self.assertTrue(all(l.bn and l.relu for l in s.conv3d), s.name)

    def test_batch_norm_affine_only_in_compact_nets(self):
        keys = sm.build("scnn-w4").state_dict().keys()
        self.assertIn("conv3d.0.bn.weight", keys)
        self.assertNotIn("conv3d.0.conv.bias", keys)
        keys = sm.build("scnn-paper-msf").state_dict().keys()
        self.assertNotIn("conv3d.0.bn.weight", keys)
        self.assertIn("conv3d.0.conv.bias", keys)
        self.assertIn("conv3d.0.bn.running_mean", keys)

    def test_radial_depth_must_collapse_to_one(self):
        bad = sm.ScnnSpec("bad", False, [sm.L3(4)], [sm.L2(8, bn=False, relu=False)])
        with self.assertRaisesRegex(ValueError, "radial depth after Conv3d layers is 13"):
            sm.build(bad)

    def test_unknown_name(self):
        with self.assertRaises(KeyError):
            sm.spec("scnn-w5")


if __name__ == "__main__":
    unittest.main()
