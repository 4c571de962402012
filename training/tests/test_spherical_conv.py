# SPDX-License-Identifier: BSD-3-Clause
"""SphericalConv: circular padding along azimuth (phi), zero padding along elevation (theta), no
padding along the radius, strides never along phi, and the resulting azimuth-roll invariance."""
import unittest

import torch

from . import helpers  # noqa: F401 (thread count)
import model_io
import spherenet_models as sm


def one_hot_conv2d(kernel: int, dilation: int, tap) -> sm.SphericalConv:
    """Single-channel linear 2D layer whose kernel is 1 at `tap` (row, col) and 0 elsewhere."""
    conv = sm.SphericalConv(2, 1, 1, kernel, dilation, bn=False, relu=False, bias=False)
    with torch.no_grad():
        conv.conv.weight.zero_()
        conv.conv.weight[0, 0, tap[0], tap[1]] = 1.0
    return conv


class PaddingTest(unittest.TestCase):
    def setUp(self):
        # x[t, k] = 100 t + k + 1: every cell identifiable, none zero
        t, k = torch.meshgrid(torch.arange(4.0), torch.arange(6.0), indexing="ij")
        self.x = (100 * t + k + 1)[None, None]

    def test_phi_wraps_around(self):
        # 3x3, tap (1, 0): out[t, k] = x[t, k - 1], and k - 1 = -1 is the last azimuth bin
        out = one_hot_conv2d(3, 1, (1, 0))(self.x)[0, 0]
        self.assertEqual(tuple(out.shape), (4, 6))
        self.assertEqual(out[2, 0].item(), self.x[0, 0, 2, 5].item())
        self.assertTrue(torch.equal(out, torch.roll(self.x[0, 0], 1, dims=1)))

    def test_theta_pads_zeros(self):
        # tap (0, 1): out[t, k] = x[t - 1, k]; the row above the first is zero, not wrapped
        out = one_hot_conv2d(3, 1, (0, 1))(self.x)[0, 0]
        self.assertTrue(torch.equal(out[0], torch.zeros(6)))
        self.assertTrue(torch.equal(out[1:], self.x[0, 0, :-1]))

    def test_odd_total_pads_after(self):
        # k=2, d=1: total padding 1 goes after: out[t, k] = x[t + 1, k + 1], wrapped in phi, zero in theta
        out = one_hot_conv2d(2, 1, (1, 1))(self.x)[0, 0]
        self.assertEqual(tuple(out.shape), (4, 6))
        expected = torch.roll(self.x[0, 0], -1, dims=1)
        expected = torch.cat([expected[1:], torch.zeros(1, 6)])
        self.assertTrue(torch.equal(out, expected))

    def test_dilated_even_total_is_symmetric(self):
        # k=2, d=2: total 2 = 1 before + 1 after; tap (0, 0) reads x[t - 1, k - 1]
        out = one_hot_conv2d(2, 2, (0, 0))(self.x)[0, 0]
        expected = torch.roll(self.x[0, 0], 1, dims=1)
        expected = torch.cat([torch.zeros(1, 6), expected[:-1]])
        self.assertTrue(torch.equal(out, expected))

    def test_sizes_kept_for_every_kernel_and_dilation(self):
        x = torch.rand(2, 3, 10, 16)
        for k, d in ((3, 1), (3, 2), (3, 4), (2, 1), (2, 4), (2, 8)):
            conv = sm.SphericalConv(2, 3, 5, k, d)
            self.assertEqual(tuple(conv(x).shape), (2, 5, 10, 16), (k, d))

    def test_conv3d_radius_unpadded_and_strides(self):
        x = torch.rand(1, 1, 15, 20, 40)
        self.assertEqual(tuple(sm.SphericalConv(3, 1, 2, 3)(x).shape), (1, 2, 13, 20, 40))
        strided = sm.SphericalConv(3, 1, 2, 3, stride_r=2, stride_theta=2)
        self.assertEqual(tuple(strided(x).shape), (1, 2, 7, 10, 40))  # phi is never strided


class AzimuthInvarianceTest(unittest.TestCase):
    def test_layer_is_roll_equivariant(self):
        torch.manual_seed(0)
        conv = sm.SphericalConv(3, 1, 4, 3, stride_r=2, stride_theta=2).eval()
        x = torch.rand(2, 1, 7, 8, 12)
        with torch.no_grad():
            torch.testing.assert_close(conv(torch.roll(x, 5, dims=-1)), torch.roll(conv(x), 5, dims=-1))

    def test_descriptors_invariant_to_azimuth_roll(self):
        for name in ("scnn-w4", "scnn-w8-msf"):
            for norm in ("log1p", "none"):
                with self.subTest(name=name, norm=norm):
                    torch.manual_seed(1)
                    grid = helpers.MSF_GRID if name.endswith("-msf") else helpers.PLAIN_GRID
                    model = model_io.build_model(name, grid, norm).eval()
                    x = torch.rand(*model.spec.input_shape(3)) * 4.0
                    with torch.no_grad():
                        y = model(x)
                        for shift in (1, 7, 39):
                            torch.testing.assert_close(model(torch.roll(x, shift, dims=-1)), y,
                                                       atol=1e-5, rtol=0)
                        # the check can fail: a roll along elevation does change the descriptor
                        self.assertGreater(float((model(torch.roll(x, 3, dims=-2)) - y).abs().max()), 1e-3)


if __name__ == "__main__":
    unittest.main()
