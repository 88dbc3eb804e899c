"""Ground from point clouds in Python: trg.map_from_points and trg.load_map take the ground method
and the filter's options as the trg command does (--ground, --ground-quantile, ...)."""
import numpy as np
import pytest

import trg


def crown_cloud(seed=3):
    """8 m x 8 m of gently sloped ground at 0.1 m cells, one point per cell, and a crown 1 m across,
    3-5 m up, over cells with no ground return (x, y in [4, 5))."""
    rng = np.random.default_rng(seed)
    rows, cols = np.mgrid[0:80, 0:80]
    crown = (cols >= 40) & (cols < 50) & (rows >= 40) & (rows < 50)
    x = (cols[~crown] + rng.uniform(0.05, 0.95, (~crown).sum())) * 0.1
    y = (rows[~crown] + rng.uniform(0.05, 0.95, (~crown).sum())) * 0.1
    ground = np.column_stack([x, y, 0.02 * x])
    cx = (np.repeat(cols[crown], 6) + rng.uniform(0.05, 0.95, 6 * crown.sum())) * 0.1
    cy = (np.repeat(rows[crown], 6) + rng.uniform(0.05, 0.95, 6 * crown.sum())) * 0.1
    above = np.column_stack([cx, cy, 0.02 * cx + rng.uniform(3, 5, cx.size)])
    return np.vstack([ground, above])


def test_map_from_points_ground_methods():
    pts = crown_cloud()
    m = trg.map_from_points(pts, resolution=0.1)  # morphological, min_points from the density (1)
    assert m.known_count == 80 * 80 - 100
    assert np.isnan(m.height_at(4.5, 4.5))  # the crown is gone; nothing measured the ground there
    assert np.nanmax(m.heights) < 0.2
    q = trg.map_from_points(pts, resolution=0.1, ground="quantile")
    assert q.height_at(4.5, 4.5) > 3.0  # the per-cell quantile takes the crown for ground
    narrow = trg.map_from_points(pts, resolution=0.1, ground_window=0.5)  # narrower than the crown
    assert narrow.height_at(4.5, 4.5) > 3.0
    filled = trg.map_from_points(pts, resolution=0.1, fill_holes=10)
    assert filled.height_at(4.5, 4.5) == pytest.approx(0.09, abs=0.02)
    # the same options give the same map
    again = trg.map_from_points(pts, resolution=0.1)
    np.testing.assert_array_equal(np.isnan(m.heights), np.isnan(again.heights))
    np.testing.assert_array_equal(np.nan_to_num(m.heights), np.nan_to_num(again.heights))


@pytest.mark.parametrize("kwargs, field", [
    (dict(ground="lowest"), "ground method"),
    (dict(ground_quantile=1.5), "ground_quantile"),
    (dict(ground_window=0.0), "max_window"),
    (dict(ground_slope=-1.0), "slope"),
    (dict(ground_threshold=0.0), "initial_distance"),
    (dict(ground_threshold=0.3, ground_max_threshold=0.2), "max_distance"),
    (dict(min_points=-1), "min_points"),
])
def test_bad_ground_options_raise_naming_them(kwargs, field):
    with pytest.raises(trg.PointCloudOptionError, match=field):
        trg.map_from_points(crown_cloud(), resolution=0.1, **kwargs)
    assert issubclass(trg.PointCloudOptionError, ValueError)


def test_load_map_takes_the_ground_options(tmp_path):
    pts = crown_cloud()
    pcd = tmp_path / "crown.pcd"
    body = "\n".join(f"{x:.5f} {y:.5f} {z:.5f}" for x, y, z in pts)
    pcd.write_text("VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH %d\nHEIGHT 1\n"
                   "VIEWPOINT 0 0 0 1 0 0 0\nPOINTS %d\nDATA ascii\n%s\n" % (len(pts), len(pts), body))
    m = trg.load_map(str(pcd), resolution=0.1)
    assert np.isnan(m.height_at(4.5, 4.5)) and m.known_count == 80 * 80 - 100
    q = trg.load_map(str(pcd), resolution=0.1, ground="quantile", ground_quantile=0.0)
    assert q.height_at(4.5, 4.5) > 3.0
    # checked before the file is read: a missing file is not the error
    with pytest.raises(trg.PointCloudOptionError, match="max_distance"):
        trg.load_map(str(tmp_path / "missing.pcd"), resolution=0.1, ground_max_threshold=0.01)
    # no cell reaches min_points: says what to set it to
    with pytest.raises(trg.PointCloudOptionError, match="set min_points to 1"):
        trg.load_map(str(pcd), resolution=0.1, min_points=9)
