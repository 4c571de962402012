# SPDX-License-Identifier: BSD-3-Clause
"""TorchScript export round trip: the file loads with torch.jit.load, gives the eager model's output
and carries the spherenet.json that src/features/scnn_model.cpp (parse_model_info) requires."""
import contextlib
import io
import json
import os
import subprocess
import sys
import tempfile
import unittest

import torch

from . import helpers
import export_model
import make_fixture_models
import model_io
import spherenet_models as sm

TRAINING_DIR = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def load_with_meta(path):
    """What the C++ loader does: torch::jit::load with the extra file, then parse the flat JSON."""
    extra = {model_io.METADATA_FILE: ""}
    module = torch.jit.load(path, map_location="cpu", _extra_files=extra)
    return module, extra[model_io.METADATA_FILE]


def tiny_model(msf: bool) -> torch.nn.Module:
    torch.manual_seed(5)
    model = sm.build(make_fixture_models.tiny_spec(msf))
    make_fixture_models.randomise_bn(model, torch.Generator().manual_seed(6))
    return model.eval()


class ExportRoundTripTest(unittest.TestCase):
    def setUp(self):
        self.tmp = tempfile.TemporaryDirectory()
        self.addCleanup(self.tmp.cleanup)

    def path(self, name):
        return os.path.join(self.tmp.name, name)

    def assert_cpp_valid(self, meta, model_out_dim):
        """The checks of parse_model_info."""
        for k in model_io.REQUIRED_KEYS:
            self.assertIn(k, meta)
        self.assertEqual(meta["format"], 1)
        self.assertIsInstance(meta["name"], str)
        self.assertIsInstance(meta["msf"], bool)
        self.assertGreater(meta["radius"], 0.0)
        for k in ("n_r", "n_theta", "n_phi", "points_per_patch", "descriptor_dim"):
            self.assertIsInstance(meta[k], int, k)
            self.assertGreaterEqual(meta[k], 1, k)
        if meta["msf"]:
            self.assertEqual(meta["n_r"] % 3, 0)
        self.assertEqual(meta["descriptor_dim"], model_out_dim)
        for k, v in meta.items():
            self.assertIsInstance(v, (bool, int, float, str), k)  # flat: no nesting, no null

    def test_round_trip_plain_and_msf(self):
        for msf in (False, True):
            with self.subTest(msf=msf):
                model = tiny_model(msf)
                export_model.export(model, {"trained_on": "unit test"}, self.path("m.pt"))
                scripted, text = load_with_meta(self.path("m.pt"))
                meta = json.loads(text)
                self.assert_cpp_valid(meta, 32)
                self.assertEqual((meta["name"], meta["msf"], meta["n_r"]), (model.spec.name, msf, 15))
                self.assertEqual((meta["radius"], meta["points_per_patch"]), (0.3, 2048))
                self.assertEqual(meta["trained_on"], "unit test")
                self.assertEqual(meta["params"], sm.count_params(model))
                self.assertEqual(meta, export_model.read_meta(self.path("m.pt")))
                gen = torch.Generator().manual_seed(7)
                x = make_fixture_models.random_grids(model_io.input_shape(meta, 4), gen)
                self.assertEqual(tuple(x.shape), (4, 3, 5, 20, 40) if msf else (4, 1, 15, 20, 40))
                with torch.no_grad():
                    torch.testing.assert_close(scripted(x), model(x), atol=1e-6, rtol=0)
                    torch.testing.assert_close(scripted(torch.roll(x, 11, dims=-1)), model(x), atol=1e-5, rtol=0)

    def test_input_norm_wrapper_metadata(self):
        grid = dict(helpers.PLAIN_GRID, radius=0.25, points_per_patch=1024)
        torch.manual_seed(0)
        model = model_io.build_model("scnn-w4", grid, "log1p").eval()
        meta = model_io.model_meta(model, grid)
        self.assertEqual(meta["input_norm"], "log1p(x*11.7188)")  # 15 * 20 * 40 / 1024
        export_model.export(model, meta, self.path("w.pt"))
        scripted, text = load_with_meta(self.path("w.pt"))
        got = json.loads(text)
        self.assert_cpp_valid(got, 32)
        self.assertEqual((got["radius"], got["points_per_patch"], got["name"]), (0.25, 1024, "scnn-w4"))
        x = torch.rand(2, 1, 15, 20, 40) * 5
        with torch.no_grad():
            torch.testing.assert_close(scripted(x), model(x), atol=1e-6, rtol=0)
            torch.testing.assert_close(scripted(x), model.net(torch.log1p(x * model.scale)), atol=1e-6, rtol=0)

    def test_default_meta_of_registry_net(self):
        meta = export_model.default_meta(sm.build("scnn-w8-msf"))
        self.assertEqual(meta, {"format": 1, "name": "scnn-w8-msf", "radius": 0.3, "n_r": 15, "n_theta": 20,
                                "n_phi": 40, "msf": True, "points_per_patch": 2048, "descriptor_dim": 32,
                                "flops_per_patch": 17651200, "params": 37904})

    def test_invalid_metadata_is_refused(self):
        model = tiny_model(False)
        with self.assertRaisesRegex(ValueError, "only numbers, strings and bools"):
            export_model.export(model, {"trained_on": {"nested": 1}}, self.path("x.pt"))
        with self.assertRaisesRegex(ValueError, r"model output \(1, 32\) != \(1, 16\)"):
            export_model.export(model, {"descriptor_dim": 16}, self.path("x.pt"))
        with self.assertRaisesRegex(ValueError, "lacks"):
            export_model.export(torch.nn.Identity(), {}, self.path("x.pt"))  # no spec, no defaults
        self.assertFalse(os.path.exists(self.path("x.pt")))

    def test_without_metadata(self):
        export_model.export(tiny_model(False), None, self.path("n.pt"), with_metadata=False)
        _, text = load_with_meta(self.path("n.pt"))
        self.assertFalse(text)


class ExportCliTest(unittest.TestCase):
    def setUp(self):
        self.tmp = tempfile.TemporaryDirectory()
        self.addCleanup(self.tmp.cleanup)

    def main(self, *argv):
        out, err = io.StringIO(), io.StringIO()
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            rc = export_model.main(list(argv))
        return rc, out.getvalue(), err.getvalue()

    def test_random(self):
        path = os.path.join(self.tmp.name, "r.pt")
        rc, out, _ = self.main("--random", "scnn-w4", "--seed", "3", "--out", path, "--radius", "0.2",
                               "--points-per-patch", "512")
        self.assertEqual(rc, 0)
        meta = json.loads(out)
        self.assertEqual((meta["radius"], meta["points_per_patch"]), (0.2, 512))
        self.assertEqual(meta["trained_on"], "untrained (random weights)")
        torch.manual_seed(3)
        ref = sm.build("scnn-w4").eval()
        x = torch.rand(2, 1, 15, 20, 40)
        with torch.no_grad():
            torch.testing.assert_close(torch.jit.load(path)(x), ref(x), atol=1e-6, rtol=0)

    def test_plain_checkpoint(self):
        torch.manual_seed(2)
        net = sm.build("scnn-w4-msf").eval()
        ckpt = os.path.join(self.tmp.name, "c.pth")
        torch.save({"format": 1, "model": "scnn-w4-msf", "state_dict": net.state_dict(),
                    "meta": {"trained_on": "plain", "radius": 0.4}}, ckpt)
        path = os.path.join(self.tmp.name, "c.pt")
        rc, out, _ = self.main("--checkpoint", ckpt, "--out", path)
        self.assertEqual(rc, 0)
        meta = json.loads(out)
        self.assertEqual((meta["name"], meta["radius"], meta["trained_on"], meta["msf"]),
                         ("scnn-w4-msf", 0.4, "plain", True))
        x = torch.rand(2, 3, 5, 20, 40)
        with torch.no_grad():
            torch.testing.assert_close(torch.jit.load(path)(x), net(x), atol=1e-6, rtol=0)

    def test_unreadable_checkpoints(self):
        rc, _, err = self.main("--checkpoint", os.path.join(self.tmp.name, "none.pth"), "--out", "x.pt")
        self.assertEqual(rc, 2)
        self.assertIn("error: cannot read checkpoint", err)
        bad = os.path.join(self.tmp.name, "bad.pth")
        torch.save({"format": 2}, bad)
        rc, _, err = self.main("--checkpoint", bad, "--out", "x.pt")
        self.assertEqual(rc, 2)
        self.assertIn("is not a format-1 spherenet checkpoint", err)


class ImportCycleTest(unittest.TestCase):
    def test_exporter_and_shared_module_do_not_import_the_trainer(self):
        code = ("import sys; import export_model, model_io, make_fixture_models; "
                "bad = [m for m in ('train', 'evaluate') if m in sys.modules]; "
                "sys.exit(f'imported {bad}' if bad else 0)")
        r = subprocess.run([sys.executable, "-c", code], cwd=TRAINING_DIR, capture_output=True, text=True)
        self.assertEqual(r.returncode, 0, r.stderr + r.stdout)


if __name__ == "__main__":
    unittest.main()
