# SPDX-License-Identifier: BSD-3-Clause
"""ShardSet on a tiny spherenet_patches export written to a temporary folder."""
import json
import os
import tempfile
import unittest

import numpy as np

from .helpers import write_shards
import shards


class ShardSetTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.tmp = tempfile.TemporaryDirectory()
        cls.folder = os.path.join(cls.tmp.name, "plain")
        # 3 shards of 10, 6 and 8 samples, 4 samples a pair: pairs 0..5 (pair 2 spans shards 0 and 1)
        cls.src = write_shards(cls.folder, [10, 6, 8], seed=3)
        cls.data = shards.ShardSet(cls.folder)

    @classmethod
    def tearDownClass(cls):
        cls.tmp.cleanup()

    def test_index(self):
        self.assertEqual(len(self.data), 24)
        self.assertEqual(self.data.total, 24)
        self.assertEqual(list(self.data.offsets), [0, 10, 16, 24])
        self.assertEqual(self.data.grid_shape, (1, 15, 20, 40))
        self.assertEqual(list(np.unique(self.data.all_pair_ids())), [0, 1, 2, 3, 4, 5])

    def test_gather_across_shards_sorted_float32(self):
        b = self.data.gather(np.array([17, 3, 9, 10]))
        order = [3, 9, 10, 17]
        self.assertEqual(b["anchor"].dtype, np.float32)
        self.assertEqual(b["anchor"].shape, (4, 1, 15, 20, 40))
        np.testing.assert_array_equal(b["anchor"], self.src["anchor"][order].astype(np.float32))
        np.testing.assert_array_equal(b["positive"], self.src["positive"][order].astype(np.float32))
        np.testing.assert_array_equal(b["points"], self.src["points"][order])
        self.assertEqual(b["pair"].dtype, np.int64)
        self.assertEqual(list(b["pair"]), [0, 2, 2, 4])

    def test_epoch_order_is_a_pure_permutation(self):
        o = self.data.epoch_order(seed=1, epoch=0)
        self.assertEqual(sorted(o), list(range(24)))
        np.testing.assert_array_equal(o, self.data.epoch_order(seed=1, epoch=0))
        self.assertFalse(np.array_equal(o, self.data.epoch_order(seed=1, epoch=1)))
        self.assertFalse(np.array_equal(o, self.data.epoch_order(seed=2, epoch=0)))

    def test_batches_drop_the_tail_and_resume_at_start(self):
        all_b = list(self.data.batches(seed=1, epoch=0, batch_size=7))
        self.assertEqual([i for i, _ in all_b], [0, 1, 2])  # 24 // 7; the 3 left over are dropped
        order = self.data.epoch_order(1, 0)
        np.testing.assert_array_equal(all_b[1][1]["points"], self.src["points"][np.sort(order[7:14])])
        tail = list(self.data.batches(seed=1, epoch=0, batch_size=7, start=2))
        self.assertEqual(len(tail), 1)
        np.testing.assert_array_equal(tail[0][1]["anchor"], all_b[2][1]["anchor"])

    def test_split_by_pair_holds_out_the_last_pairs(self):
        tr, va = self.data.split_by_pair(0.34)  # round(6 * 0.34) = 2 pairs
        pid = self.data.all_pair_ids()
        self.assertEqual(sorted(set(pid[va.rows])), [4, 5])
        self.assertEqual(sorted(set(pid[tr.rows])), [0, 1, 2, 3])
        self.assertEqual(len(tr) + len(va), 24)
        self.assertEqual(len(va), 8)
        # a subset's epoch order and samples come from its own rows only
        self.assertTrue(set(va.epoch_order(1, 0)) <= set(va.rows))
        _, tiny = self.data.split_by_pair(0.01)
        self.assertEqual(sorted(set(pid[tiny.rows])), [5])  # never an empty validation set

    def test_fixed_sample(self):
        s = self.data.fixed_sample(10, seed=4)
        self.assertEqual(len(set(s)), 10)
        self.assertEqual(list(s), sorted(s))
        np.testing.assert_array_equal(s, self.data.fixed_sample(10, seed=4))
        self.assertEqual(len(self.data.fixed_sample(100)), 24)

    def test_describe(self):
        self.assertIn("24 samples in 3 shards, 6 pairs, grid (1, 15, 20, 40)", shards.describe(self.folder))


class ShardErrorsTest(unittest.TestCase):
    def test_msf_grid_shape(self):
        with tempfile.TemporaryDirectory() as tmp:
            write_shards(tmp, [4], msf=True)
            data = shards.ShardSet(tmp)
            self.assertEqual(data.grid_shape, (3, 5, 20, 40))
            self.assertEqual(data.gather(np.arange(4))["anchor"].shape, (4, 3, 5, 20, 40))

    def test_missing_index(self):
        with tempfile.TemporaryDirectory() as tmp:
            with self.assertRaises(FileNotFoundError):
                shards.ShardSet(tmp)

    def test_count_mismatch(self):
        with tempfile.TemporaryDirectory() as tmp:
            write_shards(tmp, [4])
            self.edit_index(tmp, lambda ix: ix["shards"][0].update(count=5))
            with self.assertRaisesRegex(ValueError, "do not match count 5"):
                shards.ShardSet(tmp)

    def test_grid_mismatch(self):
        with tempfile.TemporaryDirectory() as tmp:
            write_shards(tmp, [4])  # plain arrays, index claims MSF
            self.edit_index(tmp, lambda ix: ix["grid"].update(msf=True, channels=3))
            with self.assertRaisesRegex(ValueError, "index.json grid"):
                shards.ShardSet(tmp)
            self.edit_index(tmp, lambda ix: ix["grid"].update(channels=1))
            with self.assertRaisesRegex(ValueError, "channels"):
                shards.ShardSet(tmp)

    @staticmethod
    def edit_index(folder, change):
        path = os.path.join(folder, "index.json")
        with open(path) as f:
            index = json.load(f)
        change(index)
        with open(path, "w") as f:
            json.dump(index, f)


if __name__ == "__main__":
    unittest.main()
