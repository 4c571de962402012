# SPDX-License-Identifier: BSD-3-Clause
"""The trainer on tiny shards: a resumed run is bit-identical to an uninterrupted one, the checkpoint
exports through both CLIs (train.py --export, export_model.py --checkpoint), input normalisation."""
import contextlib
import io
import json
import os
import tempfile
import unittest

import torch

from . import helpers
import export_model
import model_io
import shards
import train as tr

TIMING_KEYS = ("pairs_per_s", "data_share", "val_s")


def run_quiet(fn, *args):
    with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(io.StringIO()) as err:
        rc = fn(*args)
    return rc, err.getvalue()


def logged(folder):
    """log.jsonl without the wall-clock fields."""
    with open(os.path.join(folder, "log.jsonl")) as f:
        return [{k: v for k, v in json.loads(line).items() if k not in TIMING_KEYS} for line in f]


class InputNormTest(unittest.TestCase):
    def test_scale_is_cells_per_point(self):
        self.assertEqual(model_io.norm_scale(helpers.PLAIN_GRID), 15 * 20 * 40 / 2048)
        self.assertEqual(model_io.norm_scale(helpers.MSF_GRID), 5 * 20 * 40 / 2048)

    def test_modes(self):
        x = torch.tensor([0.0, 1.0, 3.0])
        for mode, expected in (("log1p", torch.log1p(2 * x)), ("linear", 2 * x), ("none", x)):
            torch.testing.assert_close(model_io.InputNorm(torch.nn.Identity(), 2.0, mode)(x), expected)
        with self.assertRaises(ValueError):
            model_io.InputNorm(torch.nn.Identity(), 1.0, "sqrt")

    def test_model_must_match_grid(self):
        with self.assertRaisesRegex(model_io.InputError, "does not match the shards' grid"):
            model_io.build_model("scnn-w4", helpers.MSF_GRID, "log1p")
        self.assertEqual(model_io.build_model("scnn-w4-msf", helpers.MSF_GRID, "none").spec.name, "scnn-w4-msf")


class TrainResumeTest(unittest.TestCase):
    """2 epochs of 3 batches of 8 pairs (scnn-w4), warm-up over the first 2 steps, validation on 256
    pairs (the least for a top-1@256, hence best.pth) per epoch and after step 4: once uninterrupted,
    once stopped after 2 steps (mid-epoch) and after 3 (epoch end) and resumed twice."""

    @classmethod
    def setUpClass(cls):
        cls.tmp = tempfile.TemporaryDirectory()
        root = cls.tmp.name
        cls.train_dir, cls.val_dir = os.path.join(root, "train"), os.path.join(root, "val")
        helpers.write_shards(cls.train_dir, [14, 10], seed=1)
        helpers.write_shards(cls.val_dir, [256], seed=2)
        common = ["--train", cls.train_dir, "--val", cls.val_dir, "--model", "scnn-w4", "--epochs", "2",
                  "--batch-size", "8", "--warmup-steps", "2", "--val-every", "4", "--log-every", "1",
                  "--val-samples", "256", "--lr-step-steps", "3", "--threads", "1", "--seed", "3"]
        cls.full, cls.parts = os.path.join(root, "full"), os.path.join(root, "parts")
        cls.rc = [run_quiet(tr.main, common + ["--out", cls.full])[0],
                  run_quiet(tr.main, common + ["--out", cls.parts, "--max-steps", "2"])[0]]
        last = os.path.join(cls.parts, "last.pth")
        cls.mid = torch.load(last)
        cls.rc.append(run_quiet(tr.main, ["--resume", last, "--max-steps", "3", "--threads", "1"])[0])
        cls.rc.append(run_quiet(tr.main, ["--resume", last, "--threads", "1"])[0])

    @classmethod
    def tearDownClass(cls):
        cls.tmp.cleanup()

    def test_runs_succeed(self):
        self.assertEqual(self.rc, [0, 0, 0, 0])

    def test_stopped_position(self):
        self.assertEqual((self.mid["epoch"], self.mid["batch_in_epoch"], self.mid["step"]), (0, 2, 2))
        self.assertEqual(self.mid["batches_per_epoch"], 3)
        self.assertEqual(self.mid["epoch_train_loss"]["steps"], 2)

    def test_resumed_weights_and_optimizer_bit_identical(self):
        a = torch.load(os.path.join(self.full, "last.pth"))
        b = torch.load(os.path.join(self.parts, "last.pth"))
        self.assertEqual((a["epoch"], a["step"]), (2, 6))
        self.assertEqual(a["state_dict"].keys(), b["state_dict"].keys())
        for k in a["state_dict"]:
            self.assertTrue(torch.equal(a["state_dict"][k], b["state_dict"][k]), k)
        for i, state in a["optimizer"]["state"].items():
            for k, v in state.items():
                self.assertTrue(torch.equal(v, b["optimizer"]["state"][i][k]), (i, k))
        self.assertEqual(a["scheduler"], b["scheduler"])
        self.assertEqual(a["best"], b["best"])

    def test_resumed_log_identical(self):
        full, parts = logged(self.full), logged(self.parts)
        self.assertEqual(len(full), 6 + 1 + 1 + 2)  # progress lines, baseline, step-4 and epoch vals
        self.assertEqual(full, parts)
        losses = [r["train_loss"] for r in full if "train_loss" in r]
        self.assertEqual(len(losses), 6)
        self.assertTrue(all(0.0 < v < 2.0 for v in losses))
        epoch0 = [r for r in full if "train_loss_epoch" in r][0]
        self.assertAlmostEqual(epoch0["train_loss_epoch"], sum(losses[:3]) / 3, places=12)

    def test_learning_rate_steps(self):
        lrs = [r["lr"] for r in logged(self.full) if "lr" in r]  # validation records carry the lr
        self.assertEqual(lrs[0], 1e-3)
        self.assertEqual(lrs[-1], 1e-3 * 0.5 ** 2)  # halved every 3 steps, 6 steps

    def test_export_through_both_clis(self):
        ckpt = os.path.join(self.full, "best.pth")
        a, b = os.path.join(self.tmp.name, "a.pt"), os.path.join(self.tmp.name, "b.pt")
        self.assertEqual(run_quiet(tr.main, ["--export", ckpt, "--to", a, "--trained-on", "tiny"])[0], 0)
        self.assertEqual(run_quiet(export_model.main, ["--checkpoint", ckpt, "--out", b])[0], 0)
        meta_a, meta_b = model_io.read_meta(a), model_io.read_meta(b)
        self.assertEqual(meta_a["trained_on"], "tiny")
        self.assertEqual({k: v for k, v in meta_a.items() if k != "trained_on"},
                         {k: v for k, v in meta_b.items() if k != "trained_on"})
        self.assertEqual(meta_a["input_norm"], "log1p(x*5.85938)")
        self.assertEqual(meta_a["step"], torch.load(ckpt)["step"])
        # the exported file (raw grids in) scores like the checkpoint: what evaluate.py compares
        model, _ = model_io.load_checkpoint_model(ckpt)
        val = shards.ShardSet(self.val_dir)
        ids = val.fixed_sample(32)
        loss_args = tr.parser().parse_args([])
        ref = tr.evaluate(model, val, ids, 4, loss_args)
        got = tr.evaluate(torch.jit.load(a), val, ids, 4, loss_args)
        self.assertAlmostEqual(ref["val_loss"], got["val_loss"], places=5)
        self.assertEqual(ref["val_top1_pair"], got["val_top1_pair"])

    def test_input_errors_exit_2(self):
        rc, err = run_quiet(tr.main, ["--export", os.path.join(self.tmp.name, "none.pth"), "--to", "x.pt"])
        self.assertEqual(rc, 2)
        self.assertIn("error: cannot read checkpoint", err)
        rc, err = run_quiet(tr.main, ["--train", self.train_dir, "--out", os.path.join(self.tmp.name, "big")])
        self.assertEqual(rc, 2)
        self.assertIn("20 training samples < batch size 128", err)
        rc, err = run_quiet(tr.main, ["--train", self.train_dir, "--model", "scnn-w4-msf", "--batch-size", "4",
                                      "--out", os.path.join(self.tmp.name, "msf")])
        self.assertEqual(rc, 2)
        self.assertIn("does not match the shards' grid", err)


class StepRandomnessTest(unittest.TestCase):
    def test_augmentation_is_a_function_of_seed_and_step(self):
        batch = {"anchor": torch.rand(4, 1, 2, 3, 8).numpy(), "positive": torch.rand(4, 1, 2, 3, 8).numpy(),
                 "points": torch.rand(4, 3).numpy(), "pair": torch.zeros(4, dtype=torch.int64).numpy()}
        a1, p1, _, _ = tr.to_tensors(batch, tr.step_rng(1, 5))
        a2, p2, _, _ = tr.to_tensors(batch, tr.step_rng(1, 5))
        a3, _, _, _ = tr.to_tensors(batch, tr.step_rng(1, 6))
        self.assertTrue(torch.equal(a1, a2) and torch.equal(p1, p2))
        self.assertFalse(torch.equal(a1, a3))
        # a roll only permutes azimuth bins
        torch.testing.assert_close(a1.sum(dim=-1), torch.from_numpy(batch["anchor"]).sum(dim=-1))


if __name__ == "__main__":
    unittest.main()
