"""The module from several Python threads: shared Planner, shared GraphManager, Ctrl-C in a build."""
import os
import signal
import threading
import time
from concurrent.futures import ThreadPoolExecutor

import numpy as np
import pytest

import trg

OLINDA = os.path.join(os.path.dirname(__file__), "..", "..", "data", "olinda_50m.tif")


def test_one_planner_shared_by_four_threads_gives_the_serial_answers():
    m = trg.load_map(OLINDA)
    g = trg.build(m, (25, 25))
    p = trg.Planner(g, m)
    rng = np.random.default_rng(5)
    queries = [(tuple(rng.uniform(2, 48, 2)), tuple(rng.uniform(2, 48, 2)), float(rng.choice([1.0, 3.0, 10.0])))
               for _ in range(40)]
    serial = [p.plan(s, t, safety=gm) for s, t, gm in queries]
    assert sum(r.found for r in serial) > 20

    def run(offset):
        out = []
        for k in range(3 * len(queries)):
            s, t, gm = queries[(k + offset) % len(queries)]
            out.append(((k + offset) % len(queries), p.plan(s, t, safety=gm)))
        return out

    with ThreadPoolExecutor(4) as pool:
        results = list(pool.map(run, [0, 10, 20, 30]))
    for per_thread in results:
        for k, r in per_thread:
            assert r.status == serial[k].status
            assert r.expanded == serial[k].expanded
            assert np.array_equal(r.path, serial[k].path)


def test_a_manager_updated_in_one_thread_while_others_read_and_plan():
    truth = trg.load_map(OLINDA)
    unknown = trg.ElevationMap(np.full((truth.rows, truth.cols), np.nan, dtype=np.float32), truth.resolution)
    mgr = trg.GraphManager(unknown, trg.Params())
    positions = [(5.0 + 0.5 * k, 25.0) for k in range(30)]

    def window(x, y):
        c0, r0 = int(round((x - 2.5) / 0.05)), int(round((50 - y - 2.5) / 0.05))
        return trg.ElevationMap(truth.heights[r0:r0 + 100, c0:c0 + 100].copy(), 0.05, x_min=c0 * 0.05, y_max=50 - r0 * 0.05)

    stop = threading.Event()
    seen = []

    def reader():
        while not stop.is_set():
            snap, known = mgr.graph, mgr.map  # copies: no later update changes them
            n = snap.node_count
            e = snap.edges
            assert e.size == 0 or (e.min() >= 0 and e.max() < n)
            if n > 0:
                r = trg.Planner(snap, known).plan((5, 25), tuple(snap.nodes[-1, :2]))
                assert r.status in ("found", "no_path", "goal_not_on_graph", "goal_not_standable", "goal_unknown")
            seen.append(n)

    threads = [threading.Thread(target=reader) for _ in range(2)]
    for t in threads:
        t.start()
    try:
        for x, y in positions:
            mgr.update(window(x, y), (x, y))
    finally:
        stop.set()
        for t in threads:
            t.join()
    assert len(seen) > 0 and max(seen) <= mgr.graph.node_count

    # the same updates in one thread give the same graph (the readers changed nothing)
    alone = trg.GraphManager(unknown, trg.Params())
    for x, y in positions:
        alone.update(window(x, y), (x, y))
    assert alone.graph.node_count == mgr.graph.node_count
    assert np.array_equal(alone.graph.nodes, mgr.graph.nodes)


def test_ctrl_c_stops_a_long_build_long_before_it_would_end():
    small = trg.ElevationMap(np.zeros((2000, 2000), np.float32), 0.05)  # 100 m x 100 m
    t0 = time.perf_counter()
    trg.build(small, (50, 50))
    full_small = time.perf_counter() - t0
    big = trg.ElevationMap(np.zeros((4000, 4000), np.float32), 0.05)  # 4x the area: ~4x the time
    timer = threading.Timer(0.1, lambda: os.kill(os.getpid(), signal.SIGINT))
    t0 = time.perf_counter()
    timer.start()
    with pytest.raises(KeyboardInterrupt):
        trg.build(big, (100, 100))
    stopped_after = time.perf_counter() - t0
    timer.join()
    print(f"full build of 100 m: {full_small:.2f} s; 200 m interrupted after {stopped_after:.2f} s")
    # the 200 m build would take about 4 x full_small; it stopped within a check period of the signal
    assert stopped_after < full_small
    # the manager's build too, leaving its graph as it was (empty)
    mgr = trg.GraphManager(big, trg.Params())
    timer = threading.Timer(0.1, lambda: os.kill(os.getpid(), signal.SIGINT))
    timer.start()
    with pytest.raises(KeyboardInterrupt):
        mgr.build_from((100, 100))
    timer.join()
    assert mgr.graph.node_count == 0


def test_the_build_on_several_threads_gives_the_one_thread_graph():
    m = trg.load_map(OLINDA)
    one, two = trg.build(m, (25, 25), threads=1), trg.build(m, (25, 25), threads=2)
    assert one.node_count == two.node_count > 10000
    assert np.array_equal(one.nodes, two.nodes) and np.array_equal(one.edges, two.edges)
    assert np.array_equal(one.weights, two.weights)
    with pytest.raises(ValueError, match="threads"):
        trg.build(m, (25, 25), threads=-1)
