"""Zones from Python (issue 16): load_zones, zones on build/plan/Planner, per-segment arrays."""
import json
import math
import os

import numpy as np
import pytest

import trg

OLINDA = os.path.join(os.path.dirname(__file__), "..", "..", "data", "olinda_50m.tif")


def square(path, x0, y0, x1, y1):
    ring = [[x0, y0], [x1, y0], [x1, y1], [x0, y1], [x0, y0]]
    with open(path, "w") as f:
        json.dump({"type": "Feature", "properties": {}, "geometry": {"type": "Polygon", "coordinates": [ring]}}, f)
    return str(path)


def distance_to_box(p, x0, y0, x1, y1):
    return math.hypot(max(x0 - p[0], 0.0, p[0] - x1), max(y0 - p[1], 0.0, p[1] - y1))


def test_a_keep_out_zone_forces_a_detour_and_each_segment_reports_its_risk(tmp_path):
    m = trg.load_map(OLINDA)
    z = trg.load_zones(m, keep_out=[square(tmp_path / "k.geojson", 22, 17, 28, 33)])
    assert z.keep_out_cells == 120 * 320 and z.signature != 0
    g = trg.build(m, (10, 25), zones=z)
    r = trg.Planner(g, m, zones=z).plan((10, 25), (40, 25))
    assert r.found
    assert min(distance_to_box(p, 22, 17, 28, 33) for p in r.path) > 0.3 - 0.05
    straight = trg.plan(m, (10, 25), (40, 25))
    assert r.length > straight.length + 2.0
    n = len(r.path) - 1
    for a in (r.segment_r_lon, r.segment_r_lat, r.segment_risk, r.segment_slope_deg, r.segment_avoid):
        assert a.shape == (n,)
    assert np.allclose(r.segment_risk, r.segment_w)
    assert np.allclose(r.segment_risk, 0.2 * r.segment_r_lon + 0.8 * r.segment_r_lat)
    assert r.segment_zone == ["none"] * n
    assert r.node_margin.shape == (n + 1,) and np.all(r.node_margin > 0) and np.all(r.node_margin <= 0.16)
    # a goal in the zone
    bad = trg.Planner(g, m, zones=z).plan((10, 25), (25, 25))
    assert not bad.found and bad.status == "goal_in_zone" and "keep-out" in bad.message


def test_avoid_zones_and_bad_zone_files(tmp_path):
    m = trg.load_map(OLINDA)
    f = square(tmp_path / "a.geojson", 22, 17, 28, 33)
    cheap = trg.plan(m, (10, 25), (40, 25), zones=trg.load_zones(m, avoid=[(f, 0.01)]))
    dear = trg.plan(m, (10, 25), (40, 25), zones=trg.load_zones(m, avoid=[(f, 10.0)]))
    assert cheap.found and dear.found
    assert cheap.segment_zone.count("avoid") > dear.segment_zone.count("avoid")
    assert dear.length > cheap.length + 1.0
    with pytest.raises(trg.IoError, match="avoid factor"):
        trg.load_zones(m, avoid=[(f, 0.0)])
    with pytest.raises(trg.IoError, match="wholly off the map"):
        trg.load_zones(m, keep_out=[square(tmp_path / "off.geojson", 100, 100, 110, 110)])
    with pytest.raises(ValueError, match="kind"):
        trg.ZoneMask(m).mark(0, 0, "nowhere")
    hand = trg.ZoneMask(m)
    hand.mark(3, 4, "keep_out")
    assert hand.forbidden(3, 4) and not hand.forbidden(3, 5) and hand.keep_out_cells == 1


def test_a_manager_takes_zones_at_run_time_and_gives_back_what_they_took(tmp_path):
    m = trg.load_map(OLINDA)
    mgr = trg.GraphManager(m, trg.Params())
    mgr.build_from((10, 25))
    before = mgr.graph
    z = trg.load_zones(m, keep_out=[square(tmp_path / "k.geojson", 22, 17, 28, 33)])
    st = mgr.set_zones(z)
    assert st.invalidated > 100 and st.edges_removed > 500
    with_zone = mgr.graph
    assert with_zone.edge_count == before.edge_count - st.edges_removed + st.edges_added
    back = mgr.set_zones(trg.ZoneMask(m))
    assert back.revalidated == st.invalidated
