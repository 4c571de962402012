# SPDX-License-Identifier: BSD-3-Clause
"""Data-parallel training: 2 local processes under torchrun (gloo, CPU) against one process at the same
global batch and seed, on tiny shards (scnn-w4, batch 8, 10 steps, validation and best.pth on the way).

What "identical" means here (measured on this machine, torch 1.13):
* the 2-process run equals the 1-process run to float tolerance, not bitwise: BatchNorm statistics and
  weight gradients are sums over the batch, and 2 x 4 rows summed in another order than 8 rows round
  differently. After 10 Adam steps the largest weight/buffer difference was 3.1e-7 (losses within 5e-7);
  the test allows ATOL = 1e-5. For scale: with per-rank BatchNorm instead of GlobalBatchNorm the
  difference was 1.8e-2, and the first loss already differs by 3.7e-4.
  Longer runs drift further, like any two runs that sum in another order (scnn-w8, batch 32, 20 steps:
  6.0e-4 for 2 processes vs 1, 6.1e-4 for one process at 2 threads vs 1; training/README.md), so the test
  stops at 10 steps of a small net, where the difference is still pure rounding.
* a 2-process run stopped after 3 steps and resumed by 2 processes is bitwise identical to the
  uninterrupted 2-process run; resumed by 1 process it equals the 1-process run to ATOL.
* only rank 0 writes: the run folder holds last.pth, best.pth and one log.jsonl with the records of one
  process.
"""
import contextlib
import io
import json
import math
import os
import shutil
import socket
import subprocess
import sys
import tempfile
import unittest

import torch

from . import helpers
import train as tr

ATOL = 1e-5
TRAIN_PY = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "train.py")
TIMING_KEYS = ("pairs_per_s", "data_share", "val_s")


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def torchrun(args, log_dir, nproc=2):
    """train.py under torch.distributed.run (torchrun) with nproc local processes. --redirects 1 --tee 1:
    with Python 3.11, torch 1.13's launcher cannot parse its default "0" (an IntFlag change), see
    training/README.md; the launcher's log files go to log_dir."""
    cmd = [sys.executable, "-m", "torch.distributed.run", "--nproc_per_node", str(nproc), "--master_addr",
           "127.0.0.1", "--master_port", str(free_port()), "--redirects", "1", "--tee", "1", "--log_dir", log_dir,
           TRAIN_PY] + args
    env = dict(os.environ, OMP_NUM_THREADS="1")
    r = subprocess.run(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, env=env, timeout=300)
    return r.returncode, r.stdout.decode(errors="replace")


def in_process(args):
    with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(io.StringIO()):
        return tr.main(args)


def logged(folder):
    with open(os.path.join(folder, "log.jsonl")) as f:
        return [{k: v for k, v in json.loads(line).items() if k not in TIMING_KEYS} for line in f]


def max_state_diff(a, b):
    """Largest |a - b| over the floating-point tensors of two state dicts (same keys); integer tensors
    (num_batches_tracked) must be equal."""
    assert a.keys() == b.keys()
    worst = 0.0
    for k in a:
        if a[k].dtype.is_floating_point:
            worst = max(worst, float((a[k] - b[k]).abs().max()))
        elif not torch.equal(a[k], b[k]):
            return float("inf")
    return worst


class DistributedTrainTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.tmp = tempfile.TemporaryDirectory()
        root = cls.tmp.name
        train_dir, val_dir = os.path.join(root, "train"), os.path.join(root, "val")
        helpers.write_shards(train_dir, [24, 16], seed=1)
        helpers.write_shards(val_dir, [256], seed=2)
        common = ["--train", train_dir, "--val", val_dir, "--model", "scnn-w4", "--epochs", "2", "--batch-size", "8",
                  "--warmup-steps", "2", "--val-every", "4", "--log-every", "1", "--val-samples", "256",
                  "--lr-step-steps", "3", "--threads", "1", "--seed", "3", "--device", "cpu"]
        cls.one, cls.two, cls.parts = (os.path.join(root, n) for n in ("one", "two", "parts"))
        cls.mixed = os.path.join(root, "mixed")
        cls.rc, cls.out = {}, {}
        cls.rc["one"] = in_process(common + ["--out", cls.one])
        logs = os.path.join(root, "torchrun_logs")
        cls.rc["two"], cls.out["two"] = torchrun(common + ["--out", cls.two], logs)
        cls.rc["parts"], cls.out["parts"] = torchrun(common + ["--out", cls.parts, "--max-steps", "3"], logs)
        shutil.copytree(cls.parts, cls.mixed)
        last = os.path.join(cls.parts, "last.pth")
        cls.rc["parts resumed"], cls.out["parts resumed"] = torchrun(["--resume", last, "--threads", "1",
                                                                      "--device", "cpu"], logs)
        cls.rc["mixed resumed"] = in_process(["--resume", os.path.join(cls.mixed, "last.pth"), "--out", cls.mixed,
                                              "--threads", "1", "--device", "cpu"])

    @classmethod
    def tearDownClass(cls):
        cls.tmp.cleanup()

    def test_runs_succeed(self):
        for name, rc in self.rc.items():
            self.assertEqual(rc, 0, f"{name}:\n{self.out.get(name, '')[-3000:]}")

    def test_two_processes_equal_one_to_tolerance(self):
        a, b = torch.load(os.path.join(self.one, "last.pth")), torch.load(os.path.join(self.two, "last.pth"))
        self.assertEqual((a["epoch"], a["step"]), (2, 10))
        self.assertEqual((b["epoch"], b["step"], b["world_size"]), (2, 10, 2))
        self.assertLessEqual(max_state_diff(a["state_dict"], b["state_dict"]), ATOL)
        self.assertGreater(max_state_diff(a["state_dict"], torch.load(os.path.join(self.one, "best.pth"))
                                          ["state_dict"]), 10 * ATOL)  # the tolerance is far below a step
        self.assertEqual(a["best"]["epoch"], b["best"]["epoch"])
        la, lb = logged(self.one), logged(self.two)
        self.assertEqual(len(la), len(lb))  # one process's records: rank 1 writes none
        for ra, rb in zip(la, lb):
            self.assertEqual(ra.keys(), rb.keys())
            for k in ra:
                if isinstance(ra[k], float) and math.isnan(ra[k]):
                    self.assertTrue(math.isnan(rb[k]), k)  # top-1@1024 of 256 samples
                elif isinstance(ra[k], float):
                    self.assertAlmostEqual(ra[k], rb[k], delta=ATOL, msg=k)
                else:
                    self.assertEqual(ra[k], rb[k], k)

    def test_only_rank0_writes(self):
        self.assertEqual(sorted(os.listdir(self.two)), ["best.pth", "last.pth", "log.jsonl"])
        self.assertIn("data parallel: 2 processes (gloo, cpu), 4 of every 8 samples each", self.out["two"])
        self.assertNotIn("[default1]:model", self.out["two"])

    def test_resume_under_ddp_bitwise(self):
        a, b = torch.load(os.path.join(self.two, "last.pth")), torch.load(os.path.join(self.parts, "last.pth"))
        self.assertEqual(b["step"], 10)
        for k in a["state_dict"]:
            self.assertTrue(torch.equal(a["state_dict"][k], b["state_dict"][k]), k)
        for i, state in a["optimizer"]["state"].items():
            for k, v in state.items():
                self.assertTrue(torch.equal(v, b["optimizer"]["state"][i][k]), (i, k))
        self.assertEqual(logged(self.two), logged(self.parts))

    def test_resume_with_another_process_count(self):
        a, b = torch.load(os.path.join(self.one, "last.pth")), torch.load(os.path.join(self.mixed, "last.pth"))
        self.assertEqual(b["step"], 10)
        self.assertLessEqual(max_state_diff(a["state_dict"], b["state_dict"]), ATOL)


class LauncherRulesTest(unittest.TestCase):
    def test_export_and_smoke_refuse_torchrun(self):
        old = os.environ.get("WORLD_SIZE")
        os.environ["WORLD_SIZE"] = "2"
        try:
            for args in (["--export", "x.pth", "--to", "x.pt"], ["--smoke", "--train", "x"]):
                err = io.StringIO()
                with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(err):
                    self.assertEqual(tr.main(args), 2)
                self.assertIn("start them without torchrun", err.getvalue())
        finally:
            if old is None:
                del os.environ["WORLD_SIZE"]
            else:
                os.environ["WORLD_SIZE"] = old


class GlobalBatchNormTest(unittest.TestCase):
    """Single process (world 1 gloo group): GlobalBatchNorm == nn.BatchNorm in value, gradient, running
    statistics and eval mode."""

    def test_matches_batchnorm_in_one_process(self):
        import torch.distributed as dist
        import distributed as dd
        if dist.is_initialized():
            self.skipTest("a process group exists already")
        with tempfile.TemporaryDirectory() as tmp:
            dist.init_process_group("gloo", init_method="file://" + os.path.join(tmp, "pg"), rank=0, world_size=1)
            try:
                torch.manual_seed(0)
                ref = torch.nn.BatchNorm3d(4)
                ref.weight.data.uniform_(0.5, 1.5)
                ref.bias.data.uniform_(-0.5, 0.5)
                glob = dd.GlobalBatchNorm(torch.nn.BatchNorm3d(4))
                glob.load_state_dict(ref.state_dict())
                self.assertEqual(list(glob.state_dict().keys()), list(ref.state_dict().keys()))
                x = torch.randn(6, 4, 3, 5, 7) * 3 + 1
                xa, xb = x.clone().requires_grad_(), x.clone().requires_grad_()
                w = torch.randn(6, 4, 3, 5, 7)
                ya, yb = ref(xa), glob(xb)
                (ya * w).sum().backward()
                (yb * w).sum().backward()
                torch.testing.assert_close(yb, ya, atol=1e-5, rtol=1e-5)
                torch.testing.assert_close(xb.grad, xa.grad, atol=1e-5, rtol=1e-5)
                torch.testing.assert_close(glob.weight.grad, ref.weight.grad, atol=1e-4, rtol=1e-5)
                for k in ("running_mean", "running_var"):
                    torch.testing.assert_close(glob.state_dict()[k], ref.state_dict()[k], atol=1e-6, rtol=1e-6)
                self.assertEqual(int(glob.num_batches_tracked), 1)
                ref.eval()
                glob.eval()
                torch.testing.assert_close(glob(x), ref(x))
            finally:
                dist.destroy_process_group()


if __name__ == "__main__":
    unittest.main()
