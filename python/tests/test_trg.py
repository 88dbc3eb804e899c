"""pytest tests of the Python module `trg` (run by `make test` through CTest)."""
import math
import os
import warnings

import numpy as np
import pytest

import trg

DATA = os.path.join(os.path.dirname(__file__), "..", "..", "data")
OLINDA = os.path.join(DATA, "olinda_50m.tif")


def plane(theta_deg=0.0, size=10.0, res=0.05):
    """A plane rising along +x by theta."""
    n = int(round(size / res))
    x = (np.arange(n) + 0.5) * res
    z = np.tile(x * math.tan(math.radians(theta_deg)), (n, 1)).astype(np.float32)
    return trg.ElevationMap(z, res)


def test_flat_plane_has_zero_risk_and_a_straight_path():
    m = plane(0.0)
    g = trg.build(m, (1, 5))
    assert g.node_count > 100
    assert np.all(g.weights == 0.0)
    r = trg.Planner(g, m).plan((1, 5), (9, 5))
    assert r.found and r.status == "found"
    assert r.normalised_risk == 0.0
    assert 8.0 <= r.length < 8.0 * 1.08  # through sampled nodes, so a little over the straight line
    assert r.path.shape[1] == 3 and np.allclose(r.path[-1, :2], (9, 5))


def test_tilted_plane_risk_follows_eq_4():
    theta, gamma = 10.0, 0.2
    m = plane(theta)
    g = trg.build(m, (5, 5), trg.Params(gamma=gamma))
    nodes, edges, w = g.nodes, g.edges, g.weights
    d = nodes[edges[:, 1], :2] - nodes[edges[:, 0], :2]
    cos_phi = np.abs(d[:, 0]) / np.hypot(d[:, 0], d[:, 1])  # angle to the fall line
    sin_phi = np.sqrt(1 - cos_phi**2)
    s = math.sin(math.radians(theta))
    # eq. 4 on a plane: longitudinal risk s |cos phi|, lateral s |sin phi|
    expected = s * (gamma * cos_phi + (1 - gamma) * sin_phi)
    assert len(w) > 1000
    assert np.median(np.abs(w - expected)) < 0.002
    assert np.percentile(np.abs(w - expected), 95) < 0.01


def test_heights_are_a_view_not_a_copy():
    m = plane(0.0, size=2.0)
    h = m.heights
    assert h.dtype == np.float32 and h.shape == (40, 40)
    h[0, 0] = 7.5  # row 0 is the north edge
    assert m.height_at(0.01, 1.99) == pytest.approx(7.5)
    assert m.heights[0, 0] == pytest.approx(7.5)


def test_real_terrain_plan_and_safety_trades_length_for_risk():
    m = trg.load_map(OLINDA)
    assert (m.rows, m.cols, m.resolution) == (1000, 1000, 0.05)
    g = trg.build(m, (5, 25))
    p = trg.Planner(g, m)
    r1, r10 = p.plan((5, 25), (45, 5), safety=1.0), p.plan((5, 25), (45, 5), safety=10.0)
    assert r1.found and r10.found
    assert r1.length < r10.length
    assert r1.normalised_risk > r10.normalised_risk
    one_call = trg.plan(m, (5, 25), (45, 5), safety=1.0)
    assert one_call.length == pytest.approx(r1.length)


def test_point_cloud_array_gives_back_the_terrain():
    m = trg.load_map(OLINDA)
    h = m.heights[200:400, 200:400]
    rows, cols = np.mgrid[200:400, 200:400]
    x = m.x_min + (cols + 0.5) * m.resolution
    y = m.y_max - (rows + 0.5) * m.resolution
    rng = np.random.default_rng(1)
    pts = [np.column_stack([x.ravel() + rng.uniform(-0.02, 0.02, x.size), y.ravel() + rng.uniform(-0.02, 0.02, x.size),
                            h.ravel() + rng.normal(0, 0.005, x.size)]) for _ in range(4)]
    cloud = np.vstack(pts)
    pc = trg.map_from_points(cloud, resolution=0.05)
    assert pc.rows == pytest.approx(200, abs=1) and pc.cols == pytest.approx(200, abs=1)
    sample = [(10.0 + 0.37 * k, 39.5 - 0.29 * k) for k in range(20)]
    err = [abs(pc.height_at(px, py) - m.height_at(px, py)) for px, py in sample]
    assert np.nanmedian(err) < 0.01
    with pytest.raises(ValueError):
        trg.map_from_points(np.zeros((5, 2)), resolution=0.1)


def test_graph_save_load_plans_the_same(tmp_path):
    m = trg.load_map(OLINDA)
    params = trg.Params(seed=3)
    g = trg.build(m, (5, 25), params)
    f = str(tmp_path / "g.trg")
    g.save(f, params, m)
    g2, p2 = trg.load_graph(f, m)
    assert p2.seed == 3
    assert g2.node_count == g.node_count and np.array_equal(g2.edges, g.edges)
    a, b = trg.Planner(g, m, params).plan((5, 25), (45, 5)), trg.Planner(g2, m, p2).plan((5, 25), (45, 5))
    assert np.array_equal(a.path, b.path)
    with open(f, "r+b") as fh:
        fh.seek(100)
        byte = fh.read(1)
        fh.seek(100)
        fh.write(bytes([byte[0] ^ 1]))
    with pytest.raises(trg.IoError, match="corrupt"):
        trg.load_graph(f)
    with pytest.raises(OSError):
        trg.load_graph(str(tmp_path / "missing.trg"))


def test_a_graph_from_another_map_is_refused_or_rechecked(tmp_path):
    # built on a flat map, used on one with a 1 m wall across x = 5 (a gap at y > 8)
    flat = plane(0.0)
    h = flat.heights.copy()
    n = h.shape[0]
    x = (np.arange(n) + 0.5) * 0.05
    y = 10.0 - (np.arange(n) + 0.5) * 0.05
    wall = (np.abs(x - 5.0) < 0.2)[None, :] & (y < 8.0)[:, None]
    h[wall] = 1.0
    walled = trg.ElevationMap(h, 0.05)
    params = trg.Params()
    g = trg.build(flat, (1, 2), params)
    f = str(tmp_path / "flat.trg")
    g.save(f, params, flat)
    with pytest.raises(trg.IoError, match="another map|built on"):
        trg.load_graph(f, walled)
    with warnings.catch_warnings(record=True) as w:
        warnings.simplefilter("always")
        g2, p2 = trg.load_graph(f, walled, allow_map_mismatch=True)
    assert any("dropped" in str(x.message) for x in w)
    assert g2.edge_count < g.edge_count
    r = trg.Planner(g2, walled, p2).plan((1, 2), (9, 2))
    assert r.found
    crosses = [(a, b) for a, b in zip(r.path[:-1], r.path[1:]) if (a[0] - 5.0) * (b[0] - 5.0) < 0]
    assert crosses and all(min(a[1], b[1]) > 7.5 for a, b in crosses)  # through the gap, not the wall


def test_errors_carry_the_cpp_message():
    with pytest.raises(trg.ParamError, match="gamma"):
        trg.Params(gamma=1.5)
    with pytest.raises(ValueError, match="r_exp"):
        trg.Params(r_robot=0.5, r_exp=0.4)
    with pytest.raises(TypeError, match="unknown parameter 'speed'"):
        trg.Params(speed=2)
    with pytest.raises(trg.IoError, match="no such file"):
        trg.load_map("/nonexistent/map.tif")
    with pytest.raises(ValueError, match="2D"):
        trg.ElevationMap(np.zeros(10, dtype=np.float32), 0.1)
    with pytest.raises(ValueError, match="resolution"):
        trg.ElevationMap(np.zeros((4, 4), dtype=np.float32), 0.0)
    m = plane(0.0)
    with pytest.raises(ValueError, match="cannot build"):
        trg.build(m, (50, 50))
    r = trg.Planner(trg.build(m, (5, 5)), m).plan((5, 5), (50, 5))
    assert not r.found and r.status == "goal_off_map"


def test_params_keywords_yaml_and_names(tmp_path):
    p = trg.Params(safety_factor=10, step_check=False)
    assert p.safety_factor == 10.0 and p.step_check is False
    p.h_max = 0.2
    assert p.to_dict()["h_max"] == 0.2
    assert "r_robot" in trg.Params.names()
    y = tmp_path / "p.yaml"
    y.write_text("r_robot: 0.25\nflying: true\n")
    with warnings.catch_warnings(record=True) as w:
        warnings.simplefilter("always")
        q = trg.Params.from_yaml(str(y))
    assert q.r_robot == 0.25
    assert any("flying" in str(x.message) for x in w)


def test_local_updates_grow_the_graph_from_nothing():
    truth = trg.load_map(OLINDA)
    unknown = trg.ElevationMap(np.full((truth.rows, truth.cols), np.nan, dtype=np.float32), truth.resolution)
    mgr = trg.GraphManager(unknown, trg.Params())
    assert mgr.graph.node_count == 0
    window = truth.heights[450:550, 50:150].copy()  # a 5 m window around (5, 25)
    local = trg.ElevationMap(window, truth.resolution, x_min=2.5, y_max=27.5)
    s = mgr.update(local, (5, 25))
    assert s.rooted and mgr.graph.node_count > 10
    assert s.frontier > 0 and len(mgr.frontier_nodes()) == s.frontier
    assert np.all(np.abs(mgr.graph.nodes[:, 0] - 5) <= 2.5 + 1e-9)


def test_docstrings_everywhere():
    for name in ("ElevationMap", "load_map", "map_from_points", "Params", "Graph", "build", "load_graph", "Planner", "plan",
                 "GraphManager", "PlanResult"):
        assert getattr(trg, name).__doc__, name
    assert trg.Planner.plan.__doc__ and trg.GraphManager.update.__doc__
