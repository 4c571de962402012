# SPDX-License-Identifier: BSD-3-Clause
"""Array layouts and dtypes, the errors (types and the library's messages), and memory over many calls."""

from __future__ import annotations

import numpy as np
import pytest

import spherenet

from conftest import ROOT, SOURCE


@pytest.fixture(scope="module")
def small(pair):
    """1500 points of the real source cloud: FPFH describes it in milliseconds."""
    source, _ = pair
    return source[np.random.default_rng(1).choice(len(source), 1500, replace=False)]


@pytest.fixture(scope="module")
def fpfh():
    return spherenet.Registrar(descriptor="fpfh", keypoints=50, threads=1)


def same_description(a, b) -> bool:
    return all(np.array_equal(x, y) for x, y in zip(a, b))


def test_describe_returns_keypoints_and_descriptors(fpfh, small):
    keypoints, descriptors = fpfh.describe(small)
    assert keypoints.shape == (50, 3) and keypoints.dtype == np.float64
    assert descriptors.shape == (50, 33) and descriptors.dtype == np.float32
    assert np.isfinite(descriptors).all() and (descriptors >= 0).all()  # FPFH: histograms
    # keypoints are points of the cloud's voxel copy, in the cloud's own frame
    assert np.all(keypoints.min(axis=0) >= small.min(axis=0) - 0.05)


def test_layouts_give_one_result(fpfh, small):
    expected = fpfh.describe(small)
    wide = np.zeros((len(small), 7))
    wide[:, 1:7:2] = small
    views = [np.asfortranarray(small), wide[:, 1:7:2], small[::-1][::-1], small.tolist()]
    for view in views:
        assert same_description(fpfh.describe(view), expected)


def test_float32_and_integer_dtypes(fpfh, small):
    single = small.astype(np.float32)
    assert same_description(fpfh.describe(single), fpfh.describe(single.astype(np.float64)))
    assert same_description(fpfh.describe(np.asfortranarray(single)), fpfh.describe(single))
    millimetres = np.round(small * 1000).astype(np.int32)
    assert same_description(fpfh.describe(millimetres), fpfh.describe(millimetres.astype(np.float64)))


def test_non_finite_rows_are_dropped(fpfh, small):
    holes = small.copy()
    holes[::10] = np.nan
    holes[5, 1] = np.inf
    kept = np.isfinite(holes).all(axis=1)
    assert same_description(fpfh.describe(holes), fpfh.describe(holes[kept]))


@pytest.mark.parametrize("shape", [(100, 2), (100,), (100, 3, 1), (3, 100), (100, 4)])
def test_bad_shapes(fpfh, shape):
    with pytest.raises(spherenet.InputError, match=r"points: expected an \(N, 3\) array of points, got shape") as e:
        fpfh.describe(np.zeros(shape))
    assert isinstance(e.value, ValueError)


def test_not_numbers(fpfh):
    for bad in (np.zeros((10, 3), dtype=complex), np.array([["a", "b", "c"]] * 10), "cloud.ply"):
        with pytest.raises(TypeError, match="expected an array of real numbers"):
            fpfh.describe(bad)


def test_nan_only_cloud(fpfh, pair):
    with pytest.raises(ValueError, match=r"^points: 0 finite points \(20 non-finite dropped\), need at least 1$"):
        fpfh.describe(np.full((20, 3), np.nan))
    with pytest.raises(ValueError, match=r"^target: 0 finite points \(5 non-finite dropped\)"):
        fpfh.register(pair[0], np.full((5, 3), np.inf))


def test_too_few_points(fpfh, small):
    with pytest.raises(spherenet.InputError, match=r"^cloud has 5 points, need at least 10$"):
        fpfh.register(small[:5], small)
    with pytest.raises(spherenet.InputError, match=r"^cloud has 9 points, need at least 10$"):
        fpfh.describe(small[:9])


def test_missing_file():
    missing = str(ROOT / "examples" / "no_such_cloud.ply")
    with pytest.raises(FileNotFoundError, match=r"^cannot load '.*no_such_cloud\.ply': no such file$") as e:
        spherenet.read_cloud(missing)
    assert isinstance(e.value, spherenet.InputError) and isinstance(e.value, spherenet.MissingFileError)


def test_bad_files(tmp_path):
    (tmp_path / "cloud.obj").write_text("v 0 0 0\n")
    with pytest.raises(spherenet.InputError, match=r"unknown extension '\.obj'"):
        spherenet.read_cloud(str(tmp_path / "cloud.obj"))
    (tmp_path / "two.xyz").write_text("0 0 0\n1 1 1\n")
    assert spherenet.read_cloud(str(tmp_path / "two.xyz")).shape == (2, 3)
    with pytest.raises(spherenet.InputError, match=r"2 finite points \(0 non-finite dropped\), need at least 10"):
        spherenet.read_cloud(str(tmp_path / "two.xyz"), min_points=10)
    with pytest.raises(spherenet.InputError, match="is a directory"):
        spherenet.read_cloud(str(tmp_path))


def test_reader_warnings_are_python_warnings(tmp_path):
    (tmp_path / "named.csv").write_text("x,y,z\n0,0,0\n1,2,3\n")
    with pytest.warns(UserWarning, match="named.csv: .*taken as a column header"):
        points = spherenet.read_cloud(str(tmp_path / "named.csv"))
    assert points.tolist() == [[0, 0, 0], [1, 2, 3]]


@pytest.mark.parametrize(
    "keywords, message",
    [
        ({"descriptor": "sift"}, "unknown descriptor 'sift' (expected scnn or fpfh)"),
        ({"estimator": "icp"}, "unknown estimator 'icp' (expected mac or ransac)"),
        ({"preset": "room"}, "unknown preset 'room' (expected object, indoor or outdoor)"),
        ({"preset": "indoor", "radius": 0.3}, "a radius and a preset exclude each other"),
        ({"radius": -1.0}, "the support radius must be a positive number (m)"),
        ({"threshold": 0.0}, "the inlier threshold must be positive"),
        ({"model": "/no/such/model.pt"}, "model file not found: /no/such/model.pt"),
    ],
)
def test_bad_options(keywords, message):
    with pytest.raises(spherenet.InputError) as e:
        spherenet.Registrar(**keywords)
    assert str(e.value) == message


def rss_bytes() -> int:
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * 4096


def test_no_leak_over_1000_calls(fpfh, small):
    tiny = small[:300]
    for _ in range(50):  # warm-up: allocator pools, first-use state
        fpfh.describe(tiny)
        spherenet.read_cloud(str(SOURCE))
    before = rss_bytes()
    for _ in range(1000):
        fpfh.describe(tiny)
        spherenet.read_cloud(str(SOURCE))  # 16k points: a leaked copy is 380 kB a call
    grown = rss_bytes() - before
    assert grown < 8 * 2**20, f"RSS grew {grown / 2**20:.1f} MiB over 1000 calls"
