#!/usr/bin/python3
"""Feeds trg_planner_node a pose, goals and zone polygons, and checks what it publishes.

Run by tests/ros/node_test.sh against a real roscore, where trg_publish_cloud publishes the
map (--map, a GeoTIFF, at --resolution) on map_cloud. Publishes
  - odom (nav_msgs/Odometry): the robot at --start,
  - /move_base_simple/goal (geometry_msgs/PoseStamped): --goal, then --goal2,
  - avoid (geometry_msgs/PolygonStamped) in a frame with no transform (the node must refuse it),
    then keep_out: a square across the route to --goal2, then clear_zones (std_msgs/Empty),
and checks that a nav_msgs/Path on `path` ends within the goal tolerance of each goal, that
`path_smoothed` and `path_metrics` agree (per-segment values included), that `graph_markers`
holds the graph's edges, that `traversability` (nav_msgs/OccupancyGrid) covers the map with
steep ground higher than flat ground, that the zone files (--file-keep-out-cells,
--file-avoid-cells) are in force and that the next plan keeps the robot out of the keep-out
square, and that after clear_zones only the zone files are in force again. Exits 0 when
everything holds, 1 with a message otherwise.
"""
import argparse
import json
import math
import sys
import threading
import time

import numpy as np
import rospy
from geometry_msgs.msg import Point32, PolygonStamped, PoseStamped
from nav_msgs.msg import OccupancyGrid, Odometry, Path
from osgeo import gdal
from std_msgs.msg import Empty, String
from visualization_msgs.msg import MarkerArray


def fail(msg):
    print("FAIL: " + msg, flush=True)
    sys.exit(1)


def slope_deg(path, resolution):
    """The raster's slope [deg] on blocks of `resolution` (rows top down, as the GeoTIFF)."""
    ds = gdal.Open(path)
    if ds is None:
        fail("cannot open " + path)
    z = ds.GetRasterBand(1).ReadAsArray().astype(np.float64)
    gt = ds.GetGeoTransform()
    k = max(1, int(round(resolution / gt[1])))
    rows, cols = (z.shape[0] // k) * k, (z.shape[1] // k) * k
    blocks = z[:rows, :cols].reshape(rows // k, k, cols // k, k).mean(axis=(1, 3))
    gy, gx = np.gradient(blocks, k * gt[1])
    return np.degrees(np.arctan(np.hypot(gx, gy)))


def box_distance(x, y, box):
    x0, y0, x1, y1 = box
    return math.hypot(max(x0 - x, 0.0, x - x1), max(y0 - y, 0.0, y - y1))


def path_box_distance(poses, box):
    """Least distance from the polyline (sampled every 5 cm) to the box."""
    d = float("inf")
    pts = [(p.pose.position.x, p.pose.position.y) for p in poses]
    for (ax, ay), (bx, by) in zip(pts, pts[1:]):
        n = 1 + int(math.hypot(bx - ax, by - ay) / 0.05)
        for i in range(n + 1):
            t = i / n
            d = min(d, box_distance(ax + t * (bx - ax), ay + t * (by - ay), box))
    return d


def polygon(frame, box):
    m = PolygonStamped()
    m.header.frame_id = frame
    m.header.stamp = rospy.Time.now()
    x0, y0, x1, y1 = box
    m.polygon.points = [Point32(x0, y0, 0), Point32(x1, y0, 0), Point32(x1, y1, 0), Point32(x0, y1, 0)]
    return m


class Latest:
    """The latest message of a topic that satisfies a predicate, with a wait."""

    def __init__(self, topic, cls):
        self.cond = threading.Condition()
        self.msgs = []
        rospy.Subscriber(topic, cls, self._cb, queue_size=10)

    def _cb(self, m):
        with self.cond:
            self.msgs.append(m)
            self.cond.notify_all()

    def wait(self, pred, timeout):
        end = time.time() + timeout
        with self.cond:
            while True:
                for m in reversed(self.msgs):
                    if pred(m):
                        return m
                left = end - time.time()
                if left <= 0 or rospy.is_shutdown():
                    return None
                self.cond.wait(min(left, 0.5))


def wait_connected(pub, what, timeout=20.0):
    end = time.time() + timeout
    while pub.get_num_connections() == 0:
        if time.time() > end:
            fail("the node did not subscribe to " + what)
        time.sleep(0.05)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--map", required=True)
    ap.add_argument("--resolution", type=float, default=0.1)
    ap.add_argument("--start", default="5,25")
    ap.add_argument("--goal", default="45,5")
    ap.add_argument("--goal2", default="40,45")
    ap.add_argument("--frame", default="map")
    ap.add_argument("--timeout", type=float, default=60.0)
    ap.add_argument("--file-keep-out-cells", default="0,0", help="MIN,MAX keep-out cells of the zone files")
    ap.add_argument("--file-avoid-cells", default="0,0", help="MIN,MAX avoid cells of the zone files")
    a = ap.parse_args(rospy.myargv()[1:])
    start = [float(v) for v in a.start.split(",")]
    goals = [[float(v) for v in g.split(",")] for g in (a.goal, a.goal2)]

    rospy.init_node("trg_test_client", anonymous=True, disable_signals=True)
    t0 = time.time()
    paths = Latest("path", Path)
    smoothed = Latest("path_smoothed", Path)
    metrics = Latest("path_metrics", String)
    markers = Latest("graph_markers", MarkerArray)
    grids = Latest("traversability", OccupancyGrid)
    odom_pub = rospy.Publisher("odom", Odometry, queue_size=1, latch=True)
    goal_pub = rospy.Publisher("/move_base_simple/goal", PoseStamped, queue_size=1, latch=True)
    keep_out_pub = rospy.Publisher("keep_out", PolygonStamped, queue_size=1, latch=True)
    avoid_pub = rospy.Publisher("avoid", PolygonStamped, queue_size=1, latch=True)
    clear_pub = rospy.Publisher("clear_zones", Empty, queue_size=1)
    for pub, what in ((odom_pub, "odom"), (goal_pub, "/move_base_simple/goal"), (keep_out_pub, "keep_out"),
                      (avoid_pub, "avoid"), (clear_pub, "clear_zones")):
        wait_connected(pub, what)

    # the node starts with an empty path and its status
    first = metrics.wait(lambda m: True, a.timeout)
    if first is None:
        fail("no path_metrics from the node")
    print("node status before any input:", json.loads(first.data)["status"], flush=True)

    odom = Odometry()
    odom.header.frame_id = a.frame
    odom.header.stamp = rospy.Time.now()
    odom.pose.pose.position.x, odom.pose.pose.position.y = start
    odom.pose.pose.orientation.w = 1.0
    odom_pub.publish(odom)

    tol = rospy.get_param("/trg_planner/goal_tolerance", 0.5)
    for k, goal in enumerate(goals):
        g = PoseStamped()
        g.header.frame_id = a.frame
        g.header.stamp = rospy.Time.now()
        g.pose.position.x, g.pose.position.y = goal
        g.pose.orientation.w = 1.0
        goal_pub.publish(g)

        def at_goal(m):
            if not m.poses:
                return False
            p = m.poses[-1].pose.position
            return math.hypot(p.x - goal[0], p.y - goal[1]) <= tol

        p = paths.wait(at_goal, a.timeout)
        if p is None:
            last = metrics.msgs[-1].data if metrics.msgs else "none"
            fail("no nav_msgs/Path ending within %.2f m of the goal (%g, %g); last metrics: %s" % (tol, goal[0], goal[1], last))
        if p.header.frame_id != a.frame:
            fail("path in frame '%s', expected '%s'" % (p.header.frame_id, a.frame))
        s0 = p.poses[0].pose.position
        if math.hypot(s0.x - start[0], s0.y - start[1]) > 1.0:
            fail("path starts at (%.2f, %.2f), not at the robot (%g, %g)" % (s0.x, s0.y, start[0], start[1]))
        sm = smoothed.wait(at_goal, 5.0)
        if sm is None:
            fail("no path_smoothed ending at the goal")
        j = metrics.wait(lambda m: json.loads(m.data).get("status") == "found"
                         and json.loads(m.data).get("goal") == goal, 5.0)
        if j is None:
            fail("no path_metrics with status 'found' for goal %s" % goal)
        j = json.loads(j.data)
        end = p.poses[-1].pose.position
        print("goal %d (%g, %g): path of %d poses ends at (%.3f, %.3f), %.2f m, W = %.4f, reason '%s' (%.1f s)"
              % (k + 1, goal[0], goal[1], len(p.poses), end.x, end.y, j["length"], j["normalised_risk"], j["reason"],
                 time.time() - t0), flush=True)
        print("path_metrics:", json.dumps({k: v for k, v in j.items() if k not in ("segments", "node_margin")}),
              "segments[0]:", j["segments"][0], flush=True)
        if abs(j["waypoints"] - len(p.poses)) != 0:
            fail("metrics name %d waypoints, the path has %d" % (j["waypoints"], len(p.poses)))
        check_segments(j)
        last_path, last_metrics = p, j

    def has_edges(m):
        return any(mk.ns == "trg_edges" and len(mk.points) > 0 for mk in m.markers)

    mk = markers.wait(has_edges, a.timeout)
    if mk is None:
        fail("no graph_markers with edges")
    edges = next(m for m in mk.markers if m.ns == "trg_edges")
    nodes = next((m for m in mk.markers if m.ns == "trg_nodes"), None)
    if len(edges.points) % 2 or len(edges.colors) != len(edges.points):
        fail("edge LINE_LIST has %d points and %d colours" % (len(edges.points), len(edges.colors)))
    if any(not (0.0 <= c.g <= 1.0 and c.r == 1.0) for c in edges.colors):
        fail("edge colours are not white-to-red")
    graph = json.loads(metrics.msgs[-1].data).get("graph", {})
    if graph.get("edges") != len(edges.points) // 2:
        fail("%d edge segments, the graph has %s live edges" % (len(edges.points) // 2, graph.get("edges")))
    print("graph_markers: %d edges, %d nodes (%.1f s)" % (len(edges.points) // 2, len(nodes.points) if nodes else 0,
                                                          time.time() - t0), flush=True)

    check_grid(grids, a, t0)

    # the zone files are in force from the start
    zones = last_metrics.get("zones", {})
    for key, spec in (("keep_out_cells", a.file_keep_out_cells), ("avoid_cells", a.file_avoid_cells)):
        lo, hi = (int(v) for v in spec.split(","))
        if not lo <= zones.get(key, -1) <= hi:
            fail("zone files: %s = %s, expected in [%d, %d]" % (key, zones.get(key), lo, hi))
    print("zone files in force:", zones, flush=True)

    # a polygon in a frame with no transform to the map: refused (the node warns, nothing changes)
    avoid_pub.publish(polygon("nowhere", (0.5, 0.5, 49.5, 49.5)))
    # a self-intersecting (bow-tie) keep-out polygon: refused with an error, nothing changes
    bowtie = polygon(a.frame, (10.0, 10.0, 20.0, 20.0))
    bowtie.polygon.points[2], bowtie.polygon.points[3] = bowtie.polygon.points[3], bowtie.polygon.points[2]
    keep_out_pub.publish(bowtie)
    time.sleep(0.5)
    # a keep-out square across the route to goal 2: the next plan goes round it
    mid = last_path.poses[len(last_path.poses) // 2].pose.position
    box = (mid.x - 3.0, mid.y - 3.0, mid.x + 3.0, mid.y + 3.0)
    if path_box_distance(last_path.poses, box) != 0.0:
        fail("the keep-out square %s does not cross the route" % (box,))
    keep_out_pub.publish(polygon(a.frame, box))

    def replanned(m):
        j = json.loads(m.data)
        return j.get("reason") == "zones changed"

    zm = metrics.wait(replanned, a.timeout)
    if zm is None:
        fail("no path_metrics with reason 'zones changed' after the keep-out polygon")
    zj = json.loads(zm.data)
    if zj["status"] != "found":
        fail("no path round the keep-out square: %s: %s" % (zj["status"], zj["message"]))
    zp = paths.wait(lambda m: len(m.poses) == zj["waypoints"] and path_box_distance(m.poses, box) > 0.0, 5.0)
    if zp is None:
        fail("no path of %d poses off the keep-out square" % zj["waypoints"])
    r_robot = rospy.get_param("/trg_planner/r_robot", 0.3)
    clearance = path_box_distance(zp.poses, box)
    if clearance <= r_robot - 1e-6:
        fail("the path comes %.3f m from the keep-out square, less than r_robot = %.2f" % (clearance, r_robot))
    check_segments(zj)
    if any(s["zone"] != "none" for s in zj["segments"]):
        fail("a segment of the detour crosses a zone: %s" % [s["zone"] for s in zj["segments"]])
    added = zj["zones"]["keep_out_cells"] - zones["keep_out_cells"]
    if not 3600 <= added <= 62 * 62:
        fail("the 6 m keep-out square added %d cells, expected 3600-3844 at 0.1 m (the bow-tie none)" % added)
    if zj["zones"]["avoid_cells"] != zones["avoid_cells"]:
        fail("the avoid polygon in frame 'nowhere' was not refused: %d avoid cells, %d before"
             % (zj["zones"]["avoid_cells"], zones["avoid_cells"]))
    print("keep-out square %s: detour of %.2f m (was %.2f m), %.2f m clear of it, %d cells added (%.1f s)"
          % (tuple(round(v, 2) for v in box), zj["length"], last_metrics["length"], clearance, added, time.time() - t0),
          flush=True)

    # clear_zones: the run-time polygons go, the zone files stay, and the plan is made again
    clear_pub.publish(Empty())

    def cleared(m):
        j = json.loads(m.data)
        return j.get("reason") == "zones changed" and j.get("zones", {}).get("keep_out_cells") == zones["keep_out_cells"]

    cm = metrics.wait(cleared, a.timeout)
    if cm is None:
        fail("no path_metrics with the zone files' %d keep-out cells after clear_zones" % zones["keep_out_cells"])
    cj = json.loads(cm.data)
    if cj["status"] != "found":
        fail("no path after clear_zones: %s: %s" % (cj["status"], cj["message"]))
    if cj["zones"]["avoid_cells"] != zones["avoid_cells"]:
        fail("clear_zones changed the zone files' avoid cells: %d, %d before" % (cj["zones"]["avoid_cells"], zones["avoid_cells"]))
    print("clear_zones: back to the zone files' %d keep-out cells, path %.2f m (detour %.2f m, first %.2f m)"
          % (zones["keep_out_cells"], cj["length"], zj["length"], last_metrics["length"]), flush=True)
    print("OK", flush=True)
    rospy.signal_shutdown("done")


def check_segments(j):
    """Per raw segment R_lon, R_lat, w, slope_deg, avoid, zone; per point the stability margin."""
    segs, margins = j.get("segments"), j.get("node_margin")
    if segs is None or margins is None:
        fail("path_metrics has no segments / node_margin: %s" % sorted(j))
    if len(segs) != j["waypoints"] - 1 or len(margins) != j["waypoints"]:
        fail("%d segments and %d margins for %d waypoints" % (len(segs), len(margins), j["waypoints"]))
    for s in segs:
        if not (0.0 <= s["w"] <= 1.0 and 0.0 <= s["slope_deg"] < 90.0 and s["zone"] in ("none", "avoid", "forbidden")):
            fail("bad segment %s" % s)
    h_max = rospy.get_param("/trg_planner/h_max", 0.16)
    if any(m is not None and m > h_max + 1e-9 for m in margins):
        fail("a stability margin above h_max = %g: %s" % (h_max, margins))


def check_grid(grids, a, t0):
    """The traversability OccupancyGrid: the map's size, rows bottom up, steep ground higher."""
    g = grids.wait(lambda m: len(m.data) > 0, a.timeout)
    if g is None:
        fail("no nav_msgs/OccupancyGrid on traversability")
    slope = slope_deg(a.map, a.resolution)
    rows, cols = slope.shape
    if (g.info.width, g.info.height) != (cols, rows) or abs(g.info.resolution - a.resolution) > 1e-6:
        fail("traversability grid %d x %d at %g m, the map is %d x %d at %g m"
             % (g.info.width, g.info.height, g.info.resolution, cols, rows, a.resolution))
    if g.header.frame_id != a.frame or abs(g.info.origin.position.x) > 1e-3 or abs(g.info.origin.position.y) > 1e-3:
        fail("grid in frame '%s' at (%g, %g), expected '%s' at (0, 0)"
             % (g.header.frame_id, g.info.origin.position.x, g.info.origin.position.y, a.frame))
    v = np.array(g.data, dtype=np.int16).reshape(rows, cols)
    if v.min() < -1 or v.max() > 100:
        fail("grid values outside [-1, 100]")
    top_down = v[::-1, :]  # grid row 0 is the lowest y; the GeoTIFF's row 0 the highest
    steep, flat = (slope > 20.0) & (top_down >= 0), (slope < 5.0) & (top_down >= 0)
    if steep.sum() < 100 or flat.sum() < 100:
        fail("too few steep (%d) or flat (%d) cells with a value" % (steep.sum(), flat.sum()))
    hi, lo = top_down[steep].mean(), top_down[flat].mean()
    wrong = v[steep & (v >= 0)].mean()  # what a grid without the row flip would give
    if not hi > lo + 5:
        fail("steep ground (> 20 deg) averages %.1f, flat (< 5 deg) %.1f: not higher" % (hi, lo))
    if not hi > wrong:
        fail("the grid read without the row flip fits the slopes better (%.1f) than with it (%.1f)" % (wrong, hi))
    print("traversability: %d x %d at %.2f m, %.0f %% with a value; > 20 deg averages %.1f, < 5 deg %.1f "
          "(read top-down without the flip: %.1f) (%.1f s)" % (cols, rows, g.info.resolution, 100.0 * (v >= 0).mean(),
                                                             hi, lo, wrong, time.time() - t0), flush=True)


if __name__ == "__main__":
    main()
