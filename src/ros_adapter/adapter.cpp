// trg ROS adapter: the node's logic without ROS (see adapter.hpp).
#include "ros_adapter/adapter.hpp"

#include <algorithm>
#include <bit>
#include <chrono>
#include <cmath>
#include <cstring>
#include <limits>
#include <sstream>
#include <stdexcept>

#include <nlohmann/json.hpp>

#include "trg/pointcloud.hpp"
#include "trg/standing.hpp"
#include "json_text.hpp"
#include "path_risk_json.hpp"

namespace trg::ros_adapter {

const char* to_string(AdapterState s) {
  switch (s) {
    case AdapterState::WaitingForMap: return "waiting_for_map";
    case AdapterState::WaitingForPose: return "waiting_for_pose";
    case AdapterState::WaitingForGoal: return "waiting_for_goal";
    case AdapterState::BuildFailed: return "build_failed";
    case AdapterState::Planned: return "planned";
    case AdapterState::GoalReached: return "goal_reached";
  }
  return "?";
}

namespace {

std::string num(double v) {
  std::ostringstream s;
  s.precision(6);
  s << v;
  return s.str();
}

std::string xy(Point2 p) { return "(" + num(p.x) + ", " + num(p.y) + ")"; }

double point_segment_distance(Point2 p, const Point3& a, const Point3& b) {
  const double dx = b.x - a.x, dy = b.y - a.y, l2 = dx * dx + dy * dy;
  double t = l2 > 0.0 ? ((p.x - a.x) * dx + (p.y - a.y) * dy) / l2 : 0.0;
  t = std::clamp(t, 0.0, 1.0);
  return std::hypot(p.x - (a.x + t * dx), p.y - (a.y + t * dy));
}

template <class T>
T read_value(const std::uint8_t* p, bool swap) {
  std::uint8_t b[sizeof(T)];
  std::memcpy(b, p, sizeof(T));
  if (swap) std::reverse(b, b + sizeof(T));
  T v;
  std::memcpy(&v, b, sizeof(T));
  return v;
}

}  // namespace

// --- options ------------------------------------------------------------------------------------

void AdapterOptions::validate(const Params& params) const {
  const auto bad = [](const std::string& what) { throw std::invalid_argument(what); };
  if (frame_id.empty()) bad("frame_id must not be empty");
  if (!(std::isfinite(map_resolution) && map_resolution > 0.0))
    bad("map_resolution must be a positive number of metres, got " + num(map_resolution));
  try {  // the point-cloud options, by their ROS parameter names
    io::check_point_cloud_options(cloud_options());
  } catch (const io::PointCloudOptionError& e) {
    const std::string& f = e.field();
    const std::string name = f == "resolution" ? "map_resolution" : f == "ground_method" ? "ground"
                             : f == "morphological.max_window" ? "ground_window" : f == "morphological.slope" ? "ground_slope"
                             : f == "morphological.initial_distance" ? "ground_threshold"
                             : f == "morphological.max_distance" ? "ground_max_threshold" : f;
    std::string msg = e.what();
    const std::string prefix = "point cloud: ";
    if (msg.rfind(prefix, 0) == 0) msg = msg.substr(prefix.size());
    bad(name + ": " + msg);
  }
  if (!(max_map_cells >= 1.0)) bad("max_map_cells must be >= 1, got " + std::to_string(max_map_cells));
  if (map_bounds) {
    const Box& b = *map_bounds;
    if (!(std::isfinite(b.x0) && std::isfinite(b.y0) && std::isfinite(b.x1) && std::isfinite(b.y1) && b.x1 > b.x0 &&
          b.y1 > b.y0))
      bad("map_bounds must be [x_min, y_min, x_max, y_max] with x_max > x_min and y_max > y_min");
  }
  if (!(std::isfinite(local_map_size) && local_map_size > 0.0))
    bad("local_map_size must be a positive number of metres, got " + num(local_map_size));
  const double join = params.r_exp + params.r_robot;
  if (!(std::isfinite(replan_distance) && (replan_distance == 0.0 || replan_distance > join)))
    bad("replan_distance must be 0 (off) or more than r_exp + r_robot = " + num(join) + " m, got " +
        num(replan_distance));
}

// --- colours, transforms, clouds ----------------------------------------------------------------

std::array<float, 3> risk_colour(double w) {
  const double c = std::isfinite(w) ? std::clamp(w, 0.0, 1.0) : 1.0;
  return {1.0f, static_cast<float>(1.0 - c), static_cast<float>(1.0 - c)};
}

std::array<float, 3> state_colour(NodeState s) {
  switch (s) {
    case NodeState::Valid: return {0.1f, 0.75f, 0.2f};
    case NodeState::Frontier: return {0.1f, 0.45f, 1.0f};
    case NodeState::Invalid: return {0.5f, 0.5f, 0.5f};
  }
  return {1.0f, 1.0f, 1.0f};
}

Point3 Rigid::apply(const Point3& v) const {
  // v' = v + w t + q x t with t = 2 q x v (q the vector part)
  const double tx = 2.0 * (qy * v.z - qz * v.y), ty = 2.0 * (qz * v.x - qx * v.z), tz = 2.0 * (qx * v.y - qy * v.x);
  return {v.x + qw * tx + (qy * tz - qz * ty) + t.x, v.y + qw * ty + (qz * tx - qx * tz) + t.y,
          v.z + qw * tz + (qx * ty - qy * tx) + t.z};
}

Rigid Rigid::compose(const Rigid& o) const {
  Rigid r;
  r.qw = qw * o.qw - qx * o.qx - qy * o.qy - qz * o.qz;
  r.qx = qw * o.qx + qx * o.qw + qy * o.qz - qz * o.qy;
  r.qy = qw * o.qy - qx * o.qz + qy * o.qw + qz * o.qx;
  r.qz = qw * o.qz + qx * o.qy - qy * o.qx + qz * o.qw;
  r.t = apply(o.t);
  return r;
}

double yaw_of(double qx, double qy, double qz, double qw) {
  return std::atan2(2.0 * (qw * qz + qx * qy), 1.0 - 2.0 * (qy * qy + qz * qz));
}

std::vector<double> points_from_cloud(const std::uint8_t* data, std::size_t size, const CloudLayout& l,
                                      const Rigid* tf) {
  static const char* names[3] = {"x", "y", "z"};
  for (int k = 0; k < 3; ++k) {
    if (l.datatype[k] != 7 && l.datatype[k] != 8)
      throw std::invalid_argument(std::string("point cloud field ") + names[k] + " has datatype " +
                                  std::to_string(l.datatype[k]) + "; only FLOAT32 (7) and FLOAT64 (8) are supported");
    const std::uint32_t bytes = l.datatype[k] == 7 ? 4 : 8;
    if (static_cast<std::uint64_t>(l.offset[k]) + bytes > l.point_step)
      throw std::invalid_argument(std::string("point cloud field ") + names[k] + " at offset " +
                                  std::to_string(l.offset[k]) + " does not fit in point_step " +
                                  std::to_string(l.point_step));
  }
  if (l.width == 0 || l.height == 0) return {};
  if (static_cast<std::uint64_t>(l.width) * l.point_step > l.row_step)
    throw std::invalid_argument("point cloud row_step " + std::to_string(l.row_step) + " is less than width x point_step");
  const std::uint64_t need = static_cast<std::uint64_t>(l.height - 1) * l.row_step +
                             static_cast<std::uint64_t>(l.width) * l.point_step;
  if (data == nullptr || need > size)
    throw std::invalid_argument("point cloud data has " + std::to_string(size) + " bytes, its layout needs " +
                                std::to_string(need));
  const bool swap = l.big_endian != (std::endian::native == std::endian::big);
  std::vector<double> out;
  out.reserve(static_cast<std::size_t>(l.width) * l.height * 3);
  for (std::uint32_t r = 0; r < l.height; ++r)
    for (std::uint32_t c = 0; c < l.width; ++c) {
      const std::uint8_t* p = data + static_cast<std::size_t>(r) * l.row_step + static_cast<std::size_t>(c) * l.point_step;
      double v[3];
      for (int k = 0; k < 3; ++k)
        v[k] = l.datatype[k] == 7 ? read_value<float>(p + l.offset[k], swap) : read_value<double>(p + l.offset[k], swap);
      if (!(std::isfinite(v[0]) && std::isfinite(v[1]) && std::isfinite(v[2]))) continue;
      Point3 q{v[0], v[1], v[2]};
      if (tf) q = tf->apply(q);
      out.push_back(q.x);
      out.push_back(q.y);
      out.push_back(q.z);
    }
  return out;
}

std::vector<std::uint8_t> cloud_of_map(const ElevationMap& map, bool float64, CloudLayout* layout) {
  const std::uint32_t bytes = float64 ? 8 : 4;
  CloudLayout l;
  l.point_step = 3 * bytes;
  l.big_endian = std::endian::native == std::endian::big;
  for (int k = 0; k < 3; ++k) {
    l.offset[k] = k * bytes;
    l.datatype[k] = float64 ? 8 : 7;
  }
  const std::size_t known = map.known_count();
  std::vector<std::uint8_t> out(known * l.point_step);
  std::uint8_t* p = out.data();
  const auto put = [&](double v) {
    if (float64) {
      std::memcpy(p, &v, 8);
    } else {
      const float f = static_cast<float>(v);
      std::memcpy(p, &f, 4);
    }
    p += bytes;
  };
  for (int r = 0; r < map.rows(); ++r)
    for (int c = 0; c < map.cols(); ++c) {
      const float h = map.at(r, c);
      if (std::isnan(h)) continue;
      const Point2 q = map.center_of({r, c});
      put(q.x);
      put(q.y);
      put(h);
    }
  l.width = static_cast<std::uint32_t>(known);
  l.row_step = l.width * l.point_step;
  if (layout) *layout = l;
  return out;
}

// --- traversability grid, zone polygons ---------------------------------------------------------

std::int8_t occupancy_value(float v) {
  if (std::isnan(v) || v == kNotReached) return kGridUnknown;
  if (v == kNotStandable || !(v >= 0.0f)) return kGridNotStandable;  // other negatives: not standable either
  const long o = std::lround(100.0 * std::min(v, 1.0f));
  return static_cast<std::int8_t>(std::min(o, 99L));
}

OccupancyGridData occupancy_grid(const ElevationMap& map, const std::vector<float>& values) {
  const std::size_t cells = static_cast<std::size_t>(map.rows()) * map.cols();
  if (values.size() != cells)
    throw std::invalid_argument("traversability has " + std::to_string(values.size()) + " values, the map " +
                                std::to_string(cells) + " cells");
  OccupancyGridData g;
  g.width = map.cols();
  g.height = map.rows();
  g.resolution = map.resolution();
  g.origin_x = map.x_min();
  g.origin_y = map.y_min();
  g.data.resize(cells);
  for (int i = 0; i < g.height; ++i) {  // grid row i (from the lowest y) = map row rows - 1 - i
    const std::size_t src = static_cast<std::size_t>(map.rows() - 1 - i) * map.cols();
    const std::size_t dst = static_cast<std::size_t>(i) * map.cols();
    for (int c = 0; c < g.width; ++c) g.data[dst + c] = occupancy_value(values[src + c]);
  }
  return g;
}

std::string polygon_geojson(const std::vector<Point2>& ring) {
  std::vector<Point2> pts;
  for (const Point2& p : ring) {
    if (!(std::isfinite(p.x) && std::isfinite(p.y)))
      throw std::invalid_argument("polygon vertex " + std::to_string(pts.size()) + " is not finite");
    if (pts.empty() || p.x != pts.back().x || p.y != pts.back().y) pts.push_back(p);
  }
  if (pts.size() > 1 && pts.front().x == pts.back().x && pts.front().y == pts.back().y) pts.pop_back();
  if (pts.size() < 3)
    throw std::invalid_argument("a polygon needs 3 or more distinct vertices, got " + std::to_string(pts.size()));
  nlohmann::json coords = nlohmann::json::array();
  for (const Point2& p : pts) coords.push_back({p.x, p.y});
  coords.push_back({pts.front().x, pts.front().y});
  const nlohmann::json j = {{"type", "Polygon"}, {"coordinates", nlohmann::json::array({coords})}};
  return j.dump();
}

// --- the adapter --------------------------------------------------------------------------------

PlannerAdapter::PlannerAdapter(const Params& params, const AdapterOptions& options)
    : params_(params), options_(options) {
  params_.validate();
  options_.validate(params_);
  set_waiting_status();
}

io::PointCloudOptions AdapterOptions::cloud_options() const {
  io::PointCloudOptions o;
  o.resolution = map_resolution;
  o.min_points = min_points;
  o.ground_quantile = ground_quantile;
  o.fill_holes = fill_holes;
  o.ground_method = ground_method;
  o.morphological = morphological;
  o.max_cells = max_map_cells;
  return o;
}

PlannerAdapter::~PlannerAdapter() = default;

Update PlannerAdapter::set_map(const std::vector<Point3>& points) {
  return set_map(reinterpret_cast<const double*>(points.data()), points.size());
}

Update PlannerAdapter::set_map(const double* xyz, std::size_t n) {
  if (options_.map_is_local) return integrate_local(xyz, n);
  const io::PointCloudOptions o = options_.cloud_options();
  ElevationMap map = io::elevation_from_points(xyz, n, o);  // throws IoError before anything changes
  return install_map(std::move(map), "map of " + std::to_string(n) + " points");
}

Update PlannerAdapter::set_map(ElevationMap map, const std::string& what) {
  if (options_.map_is_local)
    throw std::invalid_argument("a whole map (" + what + ") needs map_is_local = false: local mode integrates clouds");
  if (map.empty() || map.known_count() == 0) throw std::invalid_argument(what + ": no height is known");
  return install_map(std::move(map), what);
}

Update PlannerAdapter::install_map(ElevationMap map, const std::string& what) {
  ZoneMask zones = zone_drawer_ ? zone_drawer_(map) : ZoneMask();  // throws before anything changes
  navigator_.reset();  // refers to the old manager
  manager_ = std::make_unique<GraphManager>(std::move(map), params_);
  if (!zones.empty()) manager_->set_zones(std::move(zones));  // no graph yet: nothing to re-check
  built_ = false;
  build_message_.clear();
  const int replans = path_.replans;
  path_ = PathOutput{};
  path_.replans = replans;
  Update u;
  u.path_changed = u.graph_changed = true;
  const ElevationMap& m = manager_->map();
  u.note = what + ": " + std::to_string(m.cols()) + " x " + std::to_string(m.rows()) +
           " cells at " + num(m.resolution()) + " m, x [" + num(m.x_min()) + ", " + num(m.x_max()) + "] y [" +
           num(m.y_min()) + ", " + num(m.y_max()) + "]";
  const ZoneMask& z = manager_->zones();
  if (!z.empty())
    u.note += "; zones: " + std::to_string(z.keep_out_cells()) + " keep-out, " + std::to_string(z.allowed_cells()) +
              " allowed, " + std::to_string(z.avoid_cells()) + " avoid cells";
  const Update b = build_pending();
  if (!b.note.empty()) u.note += "\n" + b.note;
  if (!navigator_) set_waiting_status();
  return u;
}

Update PlannerAdapter::build_pending() {
  Update u;
  if (options_.map_is_local || !manager_ || built_ || !pose_) return u;
  const auto t0 = std::chrono::steady_clock::now();
  const BuildStatus st = manager_->build_from(*pose_);
  const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  u.graph_changed = u.path_changed = true;
  if (st != BuildStatus::Ok) {
    build_message_ = std::string("graph not built from the robot's pose ") + xy(*pose_) + ": " + to_string(st);
    u.note = build_message_;
    set_waiting_status();
    return u;
  }
  built_ = true;
  build_message_.clear();
  u.note = "graph built from " + xy(*pose_) + ": " + std::to_string(manager_->graph().node_count()) + " nodes, " +
           std::to_string(manager_->graph().live_edge_count()) + " edges in " + num(s) + " s";
  navigator_ = std::make_unique<Navigator>(*manager_, params_);
  const Update n = navigate("new map");
  if (!n.note.empty()) u.note += "\n" + n.note;
  if (!navigator_ || !goal_) set_waiting_status();
  return u;
}

Update PlannerAdapter::integrate_local(const double* xyz, std::size_t n) {
  Update u;
  if (!pose_) {
    u.note = "local cloud dropped: no robot pose yet";
    return u;
  }
  const double res = options_.map_resolution;
  if (!manager_) {  // the known map: fixed extent on the grid of multiples of the resolution
    Box b = options_.map_bounds ? *options_.map_bounds : Box::around(*pose_, options_.local_map_size / 2.0);
    const double x0 = std::floor(b.x0 / res) * res, y0 = std::floor(b.y0 / res) * res;
    const int cols = static_cast<int>(std::ceil((b.x1 - x0) / res - 1e-9));
    const int rows = static_cast<int>(std::ceil((b.y1 - y0) / res - 1e-9));
    if (static_cast<double>(rows) * cols > io::kMaxPointCloudCells)
      throw std::invalid_argument("known map of " + std::to_string(cols) + " x " + std::to_string(rows) +
                                  " cells is too large; use a smaller map_bounds or local_map_size");
    ElevationMap known(rows, cols, res, x0, y0 + rows * res);
    ZoneMask zones = zone_drawer_ ? zone_drawer_(known) : ZoneMask();
    manager_ = std::make_unique<GraphManager>(std::move(known), params_);
    if (!zones.empty()) manager_->set_zones(std::move(zones));
    navigator_ = std::make_unique<Navigator>(*manager_, params_);
    if (goal_) navigator_->set_goal(*goal_);
    u.note = "known map " + std::to_string(cols) + " x " + std::to_string(rows) + " cells at " + num(res) + " m from (" +
             num(x0) + ", " + num(y0) + ")";
  }
  const ElevationMap& m = manager_->map();
  std::vector<double> inside;
  inside.reserve(n * 3);
  for (std::size_t i = 0; i < n; ++i) {
    const double x = xyz[3 * i], y = xyz[3 * i + 1], z = xyz[3 * i + 2];
    if (!(std::isfinite(x) && std::isfinite(y) && std::isfinite(z))) continue;
    if (x < m.x_min() || x >= m.x_max() || y <= m.y_min() || y > m.y_max()) continue;
    inside.push_back(x);
    inside.push_back(y);
    inside.push_back(z);
  }
  if (inside.empty()) {
    u.note += std::string(u.note.empty() ? "" : "; ") + "local cloud has no point on the known map";
    return u;
  }
  io::PointCloudOptions o = options_.cloud_options();
  o.resolution = res;
  o.max_cells = io::kMaxPointCloudCells;  // the local window bounds the map already
  const ElevationMap local = io::elevation_from_points(inside.data(), inside.size() / 3, o);
  const UpdateStats st = manager_->update(local, *pose_);
  u.graph_changed = true;
  const Update nav = navigate(nullptr);
  u.path_changed = nav.path_changed;
  const std::string line = "update: " + std::to_string(st.local_nodes) + " local nodes, +" +
                           std::to_string(st.nodes_added) + " nodes, -" + std::to_string(st.edges_removed) + " edges, " +
                           std::to_string(st.frontier) + " frontier" + (nav.note.empty() ? "" : "; " + nav.note);
  u.note += (u.note.empty() ? "" : "; ") + line;
  return u;
}

Update PlannerAdapter::set_pose(double x, double y, double yaw) {
  if (!(std::isfinite(x) && std::isfinite(y))) throw std::invalid_argument("robot pose must be finite");
  Update u;
  const bool first = !pose_;
  const std::optional<Point2> before = pose_;
  pose_ = Point2{x, y};
  yaw_ = std::isfinite(yaw) ? yaw : 0.0;
  // a prebuilt map waiting for the pose (first pose, or retry after the robot moved from where
  // the build failed)
  if (!options_.map_is_local && manager_ && !built_ &&
      (first || build_message_.empty() || std::hypot(before->x - x, before->y - y) > params_.r_robot)) {
    u = build_pending();
  } else if (first) {
    set_waiting_status();
    u.path_changed = true;
  }
  if (navigator_ && path_.found) {
    const bool reached = navigator_->goal_reached(*pose_);
    if (reached != (path_.state == AdapterState::GoalReached)) {
      path_.state = reached ? AdapterState::GoalReached : AdapterState::Planned;
      u.path_changed = true;
    }
  }
  return u;
}

Update PlannerAdapter::set_goal(double x, double y) {
  if (!(std::isfinite(x) && std::isfinite(y))) throw std::invalid_argument("goal must be finite");
  goal_ = Point2{x, y};
  if (navigator_) return navigate("new goal");
  set_waiting_status();
  Update u;
  u.path_changed = true;
  return u;
}

Update PlannerAdapter::tick() {
  if (!navigator_ || !goal_ || !pose_) return {};
  if (path_.found && options_.replan_distance > 0.0 && distance_to_path(*pose_) > options_.replan_distance)
    return navigate("off path");
  return navigate(nullptr);
}

double PlannerAdapter::distance_to_path(Point2 p) const {
  const std::vector<Point3>& pts = path_.smoothed.size() >= 2 ? path_.smoothed : path_.raw;
  if (pts.empty()) return std::numeric_limits<double>::infinity();
  if (pts.size() == 1) return std::hypot(p.x - pts[0].x, p.y - pts[0].y);
  double d = std::numeric_limits<double>::infinity();
  for (std::size_t i = 0; i + 1 < pts.size(); ++i) d = std::min(d, point_segment_distance(p, pts[i], pts[i + 1]));
  return d;
}

Update PlannerAdapter::navigate(const char* force) {
  Update u;
  if (!navigator_ || !goal_ || !pose_) {
    set_waiting_status();
    u.path_changed = true;
    return u;
  }
  if (force) navigator_->set_goal(*goal_);  // Navigator plans on its next step
  const auto t0 = std::chrono::steady_clock::now();
  const std::optional<ReplanReason> why = navigator_->step(*pose_);
  const double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  if (!why) return u;
  const NavPlan& cur = navigator_->current();
  const PlanResult& r = cur.plan;
  PathOutput next;
  next.found = r.found();
  next.state = AdapterState::Planned;
  next.plan_status = r.status;
  next.message = r.found() ? (cur.to_subgoal ? "heading for a sub-goal on the frontier at " + xy(cur.target) +
                                                   " (the goal is not on the graph yet)"
                                             : "path to the goal " + xy(*goal_))
                           : r.message;
  next.raw = r.path.points;
  next.smoothed = r.smoothed;
  next.metrics = r.metrics;
  next.risk = r.risk;
  next.cost = r.cost;
  next.expanded = r.expanded;
  next.to_subgoal = cur.to_subgoal;
  next.target = cur.target;
  next.reason = force ? force : to_string(*why);
  next.replans = path_.replans + 1;
  next.plan_ms = ms;
  if (next.found && navigator_->goal_reached(*pose_) && !next.to_subgoal) next.state = AdapterState::GoalReached;
  // the Navigator retries every step while there is no path: report a failure once
  u.path_changed = next.found != path_.found || next.status() != path_.status() || next.raw.size() != path_.raw.size() ||
                   !std::equal(next.raw.begin(), next.raw.end(), path_.raw.begin(), [](const Point3& a, const Point3& b) {
                     return a.x == b.x && a.y == b.y && a.z == b.z;
                   });
  if (u.path_changed || force)
    u.note = "planned (" + next.reason + "): " + next.status() +
             (next.found ? ", " + num(next.metrics.length) + " m, W = " + num(next.metrics.normalised_risk)
                         : ": " + next.message) +
             " in " + num(ms) + " ms";
  u.path_changed = u.path_changed || force != nullptr;
  path_ = std::move(next);
  return u;
}

Update PlannerAdapter::set_zones(ZoneMask zones) {
  if (!manager_) throw std::invalid_argument("zones need a map: none received yet");
  const ElevationMap& m = manager_->map();
  if (zones.rows() > 0 && !zones.fits(m))
    throw std::invalid_argument("the zone mask (" + std::to_string(zones.cols()) + " x " + std::to_string(zones.rows()) +
                                " cells) is not on the map's grid (" + std::to_string(m.cols()) + " x " +
                                std::to_string(m.rows()) + ")");
  const auto t0 = std::chrono::steady_clock::now();
  const UpdateStats st = manager_->set_zones(std::move(zones));
  const double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  const ZoneMask& z = manager_->zones();
  Update u;
  u.graph_changed = true;
  u.note = "zones: " + std::to_string(z.keep_out_cells()) + " keep-out, " + std::to_string(z.allowed_cells()) +
           " allowed, " + std::to_string(z.avoid_cells()) + " avoid cells; " + std::to_string(st.local_nodes) +
           " nodes re-checked, " + std::to_string(st.invalidated) + " invalidated, " + std::to_string(st.revalidated) +
           " valid again, -" + std::to_string(st.edges_removed) + " +" + std::to_string(st.edges_added) + " edges in " +
           num(ms) + " ms";
  if (navigator_ && goal_ && pose_) {
    const Update n = navigate("zones changed");
    u.path_changed = true;
    if (!n.note.empty()) u.note += "\n" + n.note;
  }
  return u;
}

std::optional<OccupancyGridData> PlannerAdapter::traversability_grid() const {
  if (!manager_) return std::nullopt;
  const RiskModel risk(manager_->map(), params_, &manager_->zones());
  return occupancy_grid(manager_->map(), traversability(risk, manager_->graph()));
}

void PlannerAdapter::set_waiting_status() {
  PathOutput w;
  w.replans = path_.replans;
  w.reason = path_.reason;
  if (!manager_) {
    w.state = AdapterState::WaitingForMap;
    w.message = "no map received yet";
  } else if (!pose_) {
    w.state = AdapterState::WaitingForPose;
    w.message = "no robot pose received yet";
  } else if (!navigator_) {
    w.state = AdapterState::BuildFailed;
    w.message = build_message_;
  } else if (!goal_) {
    w.state = AdapterState::WaitingForGoal;
    w.message = "no goal received yet";
  } else {
    return;  // planning decides
  }
  path_ = std::move(w);
}

GraphMarkers PlannerAdapter::graph_markers() const {
  GraphMarkers m;
  if (!manager_) return m;
  const Graph& g = manager_->graph();
  m.nodes.reserve(g.node_count());
  for (const Node& n : g.nodes()) m.nodes.push_back({n.p, n.state});
  m.edges.reserve(g.live_edge_count());
  for (const Edge& e : g.edges()) {
    if (!e.alive) continue;
    m.edges.push_back({g.node(e.a).p, g.node(e.b).p, std::isfinite(e.w) ? std::clamp(e.w, 0.0, 1.0) : 1.0});
  }
  return m;
}

std::string PlannerAdapter::metrics_json() const {
  const PathOutput& p = path_;
  nlohmann::json j;
  j["frame_id"] = options_.frame_id;
  j["status"] = p.status();
  j["message"] = p.message;
  j["found"] = p.found;
  j["goal_reached"] = p.state == AdapterState::GoalReached;
  j["to_subgoal"] = p.to_subgoal;
  if (goal_) j["goal"] = {goal_->x, goal_->y};
  if (pose_) j["robot"] = {pose_->x, pose_->y, yaw_};
  if (p.found) j["target"] = {p.target.x, p.target.y};
  j["length"] = p.metrics.length;
  j["risk_sum"] = p.metrics.risk_sum;
  j["normalised_risk"] = p.metrics.normalised_risk;
  j["direct_distance"] = p.metrics.direct_distance;
  j["waypoints"] = p.raw.size();
  j["smoothed_waypoints"] = p.smoothed.size();
  j["cost"] = p.cost;
  j["expanded"] = p.expanded;
  j["safety_factor"] = params_.safety_factor;
  j["reason"] = p.reason;
  j["replans"] = p.replans;
  j["plan_ms"] = p.plan_ms;
  // per raw segment its risk and the zone it crosses, per point the stability margin (issue 16)
  j["segments"] = segments_json(p.risk);
  j["node_margin"] = margins_json(p.risk);
  if (manager_) {
    const ZoneMask& z = manager_->zones();
    j["zones"] = {{"keep_out_cells", z.keep_out_cells()}, {"allowed_cells", z.allowed_cells()},
                  {"avoid_cells", z.avoid_cells()}};
    const Graph& g = manager_->graph();
    j["graph"] = {{"nodes", g.node_count()},
                  {"edges", g.live_edge_count()},
                  {"frontier", manager_->frontier_nodes().size()},
                  {"revision", g.revision()}};
  }
  return trg::json_text(j);
}

}  // namespace trg::ros_adapter
