# SPDX-License-Identifier: BSD-3-Clause
"""The hardest-in-batch contrastive loss, its negative mask and the matching metrics, on hand-made
2D descriptors: unit vectors at angles, whose distance is |a - p| = 2 sin(|alpha - beta| / 2)."""
import math
import unittest

import torch

from . import helpers  # noqa: F401 (thread count)
import train as tr


def unit(*degrees) -> torch.Tensor:
    r = torch.tensor([math.radians(d) for d in degrees], dtype=torch.float64)
    return torch.stack([torch.cos(r), torch.sin(r)], dim=1)


def chord(degrees: float) -> float:
    return 2.0 * math.sin(math.radians(degrees) / 2.0)


# Anchors at 0, 90, 200 degrees, positives at 20, 90, 180 degrees. By hand:
#   d+        = chord(20), 0 (clamped to sqrt(1e-8) = 1e-4), chord(20)
#   row mins  = hardest positive per anchor: a0: p1 (90 deg), a1: p0 (70), a2: p1 (110)
#   col mins  = hardest anchor per positive: p0: a1 (70), p1: a0 (90), p2: a1 (90)
A, P = unit(0, 90, 200), unit(20, 90, 180)
D_POS = [chord(20), 1e-4, chord(20)]
ROW_MIN = [chord(90), chord(70), chord(110)]
COL_MIN = [chord(70), chord(90), chord(90)]
EYE = torch.eye(3, dtype=torch.bool)


def hinge_mean(margin, ds):
    """mean(relu(margin - d))"""
    return sum(max(0.0, margin - d) for d in ds) / len(ds)


POS_TERM = sum(max(0.0, d - 0.1) for d in D_POS) / 3  # mean(relu(d+ - 0.1)) = 0.164864


class ContrastiveLossTest(unittest.TestCase):
    def test_pair_distances(self):
        d = tr.pair_distances(A, P)
        self.assertAlmostEqual(float(d[1, 0]), chord(70), places=9)
        self.assertAlmostEqual(float(d[0, 2]), 2.0, places=9)
        self.assertAlmostEqual(float(d[1, 1]), 1e-4, places=9)  # clamped: finite gradient at 0

    def test_hardest_negative_value(self):
        loss, dp, dn = tr.contrastive_loss(A, P, EYE, 0.1, 1.5, symmetric=False)
        self.assertAlmostEqual(float(loss), POS_TERM + hinge_mean(1.5, ROW_MIN), places=6)
        self.assertAlmostEqual(float(loss), 0.311075, places=5)
        self.assertAlmostEqual(float(dp), sum(D_POS) / 3, places=6)
        self.assertAlmostEqual(float(dn), sum(ROW_MIN) / 3, places=6)

    def test_symmetric_averages_hardest_anchor(self):
        loss, _, dn = tr.contrastive_loss(A, P, EYE, 0.1, 1.5, symmetric=True)
        neg = 0.5 * (hinge_mean(1.5, ROW_MIN) + hinge_mean(1.5, COL_MIN))
        self.assertAlmostEqual(float(loss), POS_TERM + neg, places=6)
        self.assertAlmostEqual(float(loss), 0.325373, places=5)
        self.assertAlmostEqual(float(dn), sum(ROW_MIN) / 3, places=6)  # reported d- is per anchor

    def test_default_margins_ignore_far_negatives(self):
        # margin 1.4: only a1-p0 (chord 70 = 1.147) is closer than the margin
        loss, _, _ = tr.contrastive_loss(A, P, EYE, symmetric=False)
        self.assertAlmostEqual(float(loss), POS_TERM + (1.4 - chord(70)) / 3, places=5)

    def test_all_negatives_warmup_term(self):
        loss, _, _ = tr.contrastive_loss(A, P, EYE, 0.1, 1.5, all_negatives=True)
        off = [chord(90), 2.0, chord(70), chord(90), 2.0, chord(110)]  # every j != i
        self.assertAlmostEqual(float(loss), POS_TERM + hinge_mean(1.5, off), places=5)

    def test_masked_negative_is_skipped(self):
        mask = EYE.clone()
        mask[1, 0] = True  # a1-p0, the hardest negative of row 1 and column 0
        _, _, dn = tr.contrastive_loss(A, P, mask, 0.1, 1.5, symmetric=False)
        self.assertAlmostEqual(float(dn), (chord(90) + chord(90) + chord(110)) / 3, places=6)
        loss_sym, _, _ = tr.contrastive_loss(A, P, mask, 0.1, 1.5, symmetric=True)
        col = [2.0, chord(90), chord(90)]  # p0's hardest anchor is now a2 (180 deg)
        row = [chord(90), chord(90), chord(110)]
        self.assertAlmostEqual(float(loss_sym), POS_TERM + 0.5 * (hinge_mean(1.5, row) + hinge_mean(1.5, col)),
                               places=5)

    def test_gradient_is_finite_for_identical_pairs(self):
        a = unit(0, 90).float().requires_grad_()
        loss, _, _ = tr.contrastive_loss(a, a.detach().clone(), torch.eye(2, dtype=torch.bool))
        loss.backward()
        self.assertTrue(torch.isfinite(a.grad).all())


class NegativeMaskTest(unittest.TestCase):
    def test_same_pair_and_close_only(self):
        points = torch.tensor([[0.0, 0, 0], [0.05, 0, 0], [0.5, 0, 0], [0.0, 0, 0]])
        pair = torch.tensor([0, 0, 0, 1])
        m = tr.negative_mask(points, pair, 0.1)
        expected = torch.eye(4, dtype=torch.bool)
        expected[0, 1] = expected[1, 0] = True  # 5 cm apart in the same pair
        # sample 3 sits on sample 0 but belongs to another fragment pair: a valid negative
        self.assertTrue(torch.equal(m, expected))


class MetricsTest(unittest.TestCase):
    def test_top1(self):
        # one-hot anchors; odd positives point away from their anchor (distance 2, every other positive
        # is at sqrt(2)), so exactly the even half matches whatever the random groups are
        a = torch.eye(512)
        p = a * torch.tensor([1.0, -1.0]).repeat(256)[:, None]
        self.assertEqual(tr.top1(a, a, 256), 1.0)
        self.assertEqual(tr.top1(a, p, 256), 0.5)
        self.assertTrue(math.isnan(tr.top1(a[:100], a[:100], 256)))  # no complete group

    def test_top1_within_pair(self):
        a = unit(0, 90, 180, 270).float()
        p = unit(0, 270, 180, 90).float()  # pair 0: both own; pair 1: swapped
        self.assertEqual(tr.top1_within_pair(a, p, torch.tensor([0, 0, 1, 1])), 0.5)
        self.assertEqual(tr.top1_within_pair(a, p, torch.tensor([0, 0, 0, 0])), 0.5)


class RollAzimuthTest(unittest.TestCase):
    def test_per_sample_roll_matches_torch_roll(self):
        x = torch.arange(2 * 3 * 8, dtype=torch.float32).view(2, 1, 3, 8)
        out = tr.roll_azimuth(x, torch.tensor([1, 5]))
        self.assertTrue(torch.equal(out[0], torch.roll(x[0], 1, dims=-1)))
        self.assertTrue(torch.equal(out[1], torch.roll(x[1], 5, dims=-1)))


if __name__ == "__main__":
    unittest.main()
