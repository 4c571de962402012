# SPDX-License-Identifier: BSD-3-Clause
"""spherenet.Registrar against spherenet_register on the bundled real pair, and from several threads."""

from __future__ import annotations

import re
import threading
import time

import numpy as np
import pytest

import spherenet

from conftest import SOURCE, TARGET


def test_read_cloud_reads_what_the_cli_reads(pair, cli_run):
    _, stdout = cli_run("--descriptor", "fpfh")
    counts = [int(n) for n in re.findall(r"^(?:source|target): .* \((\d+) points", stdout, re.M)]
    source, target = pair
    assert counts == [len(source), len(target)]
    assert source.dtype == np.float64 and source.shape[1] == 3 and source.flags.c_contiguous


def assert_same_result(result, cli: dict) -> None:
    assert result.converged and cli["converged"]
    assert np.abs(result.T_target_source - np.array(cli["T_target_source"])).max() < 1e-6
    assert result.trusted == cli["trusted"]
    assert result.confidence == pytest.approx(cli["confidence"], abs=1e-12) and 0.0 <= result.confidence <= 1.0
    assert (result.inliers, result.correspondences) == (cli["num_inliers"], cli["num_correspondences"])
    assert result.diagnostics == cli["diagnostics"]
    assert result.radius == pytest.approx(cli["radius_m"]) and result.scale_reason == cli["scale_reason"]
    assert result.inlier_threshold == pytest.approx(cli["inlier_threshold_m"])
    assert set(result.timings) == set(cli["times_s"]) | {"total"}


@pytest.mark.parametrize("descriptor", ["scnn", "fpfh"])
def test_register_gives_the_cli_result(pair, cli_start, descriptor):
    # One thread each, side by side: results do not depend on the thread count, and the test takes half as long.
    cli = cli_start("--descriptor", descriptor, "--threads", "1")
    result = spherenet.Registrar(descriptor=descriptor, threads=1).register(*pair)
    assert_same_result(result, cli.result()[0])


def test_keywords_are_the_cli_flags(pair, cli_run):
    flags = ("--descriptor", "fpfh", "--preset", "indoor", "--keypoints", "2000", "--seed", "7", "--threshold", "0.06")
    cli, _ = cli_run(*flags, "--estimator", "ransac", "--icp")
    keywords = {"descriptor": "fpfh", "preset": "indoor", "keypoints": 2000, "seed": 7, "threshold": 0.06}
    registrar = spherenet.Registrar(**keywords, estimator="ransac", icp=True)
    result = registrar.register(*pair)
    assert_same_result(result, cli)
    assert result.icp_refined and result.diagnostics["estimator"] == "ransac"
    assert (registrar.descriptor, registrar.keypoints, registrar.seed) == ("fpfh", 2000, 7)


def test_result_fields(pair):
    # 5000 keypoints: the default rounds may stop at 1000, where the free-space re-ranking does not run
    result = spherenet.Registrar(descriptor="fpfh", keypoints=5000).register(*pair)
    assert result.T_target_source.shape == (4, 4) and result.T_target_source.dtype == np.float64
    assert result.trusted and result.inliers >= 30 and 0.0 < result.inlier_ratio <= 1.0
    assert result.overlap is None  # the overlap verification runs at street scale only
    assert result.diagnostics["verification"]["method"] == "free_space"
    assert result.timings["total"] == pytest.approx(sum(v for k, v in result.timings.items() if k != "total"))
    with pytest.raises(AttributeError):
        result.trusted = False


def test_one_registrar_from_several_threads(pair):
    registrar = spherenet.Registrar(keypoints=300, threads=1)  # SCNN: the shared model and its lock
    expected = registrar.register(*pair)
    results: list = [None] * 3

    def work(i: int) -> None:
        results[i] = registrar.register(*pair)

    threads = [threading.Thread(target=work, args=(i,)) for i in range(len(results))]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    for r in results:
        assert np.array_equal(r.T_target_source, expected.T_target_source)
        assert (r.trusted, r.inliers, r.diagnostics) == (expected.trusted, expected.inliers, expected.diagnostics)


def test_the_gil_is_released_while_registering(pair):
    registrar = spherenet.Registrar(descriptor="fpfh", threads=1)
    worker = threading.Thread(target=registrar.register, args=pair)
    ticks = []
    worker.start()
    while worker.is_alive():
        ticks.append(time.perf_counter())
        time.sleep(0.002)  # leaves the cores to the registration
    worker.join()
    assert len(ticks) > 10
    # Held, the GIL would stop this loop for the whole registration (about a second).
    assert np.diff(ticks).max() < 0.25 * (ticks[-1] - ticks[0])


def test_float32_pair_registers(pair):
    source, target = (np.asarray(c, dtype=np.float32) for c in pair)
    result = spherenet.Registrar(descriptor="fpfh").register(source, target)
    again = spherenet.Registrar(descriptor="fpfh").register(source.astype(np.float64), target.astype(np.float64))
    assert np.array_equal(result.T_target_source, again.T_target_source)


def test_file_paths_are_not_arrays():
    with pytest.raises(TypeError):
        spherenet.Registrar(descriptor="fpfh").register(str(SOURCE), str(TARGET))


def test_keypoints_adapt_unless_given(pair):
    adaptive = spherenet.Registrar(descriptor="fpfh", threads=1).register(*pair)
    assert adaptive.diagnostics["keypoint_rounds"] >= 1
    rounds = adaptive.diagnostics["keypoint_rounds"]
    assert adaptive.diagnostics["num_source_keypoints"] <= (500, 1000, 2500, 5000)[rounds - 1]
    fixed = spherenet.Registrar(descriptor="fpfh", keypoints=1200, threads=1).register(*pair)
    assert fixed.diagnostics["keypoint_rounds"] == 1 and fixed.diagnostics["num_source_keypoints"] == 1200
