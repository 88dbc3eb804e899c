#include "sim/sim.hpp"

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>
#include <utility>

namespace trg::sim {

namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kTimeEps = 1e-9;  // slack when comparing simulated times (k * dt)

std::string num(double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%g", v);
  return buf;
}

void require(bool ok, const char* field, const char* what, double value) {
  if (!ok) throw std::invalid_argument(std::string("SimOptions.") + field + " " + what + ", got " + num(value));
}

bool finite(Point2 p) { return std::isfinite(p.x) && std::isfinite(p.y); }

double wrap_angle(double a) {
  a = std::fmod(a + kPi, 2.0 * kPi);
  if (a < 0) a += 2.0 * kPi;
  return a - kPi;
}

/// Integer cell index from a floating-point one, clamped so that the conversion is defined.
int to_index(double v) { return static_cast<int>(std::clamp(v, -1.0e9, 1.0e9)); }

double ms_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
}

/// Distance from p to the segment a-b (a point when a == b).
double segment_distance(Point2 p, Point2 a, Point2 b) {
  const double vx = b.x - a.x, vy = b.y - a.y;
  const double len2 = vx * vx + vy * vy;
  double u = 0.0;
  if (len2 > 0.0) u = std::clamp(((p.x - a.x) * vx + (p.y - a.y) * vy) / len2, 0.0, 1.0);
  return std::hypot(p.x - (a.x + u * vx), p.y - (a.y + u * vy));
}

bool same_points(const std::vector<Point3>& a, const std::vector<Point3>& b) {
  return std::equal(a.begin(), a.end(), b.begin(), b.end(),
                    [](const Point3& p, const Point3& q) { return p.x == q.x && p.y == q.y && p.z == q.z; });
}

bool same_geometry(const ElevationMap& a, const ElevationMap& b) {
  return a.rows() == b.rows() && a.cols() == b.cols() && a.resolution() == b.resolution() &&
         a.x_min() == b.x_min() && a.y_max() == b.y_max();
}

std::string geometry(const ElevationMap& m) {
  return std::to_string(m.cols()) + " x " + std::to_string(m.rows()) + " cells at " + num(m.resolution()) +
         " m from (" + num(m.x_min()) + ", " + num(m.y_max()) + ")";
}

/// Validates everything the simulator needs before the manager takes the prior.
ElevationMap checked_prior(const ElevationMap& truth, ElevationMap prior, const SimOptions& o) {
  o.validate();
  if (truth.empty()) throw std::invalid_argument("the true map is empty");
  if (!same_geometry(truth, prior))
    throw std::invalid_argument("the prior map (" + geometry(prior) + ") does not have the true map's geometry (" +
                                geometry(truth) + ")");
  const auto on_map = [&](Point2 p, const char* what) {
    if (!truth.contains(p))
      throw std::invalid_argument(std::string("SimOptions.") + what + " (" + num(p.x) + ", " + num(p.y) +
                                  ") is off the map");
  };
  on_map(o.start, "start");
  on_map(o.goal, "goal");
  return prior;
}

}  // namespace

void SimOptions::validate() const {
  if (!finite(start)) throw std::invalid_argument("SimOptions.start must be finite");
  if (!finite(goal)) throw std::invalid_argument("SimOptions.goal must be finite");
  require(std::isfinite(start_heading), "start_heading", "must be finite (rad)", start_heading);
  require(std::isfinite(sensor_radius) && sensor_radius > 0.0, "sensor_radius", "must be a positive length in metres",
          sensor_radius);
  require(std::isfinite(speed) && speed > 0.0, "speed", "must be positive (m/s)", speed);
  require(std::isfinite(lookahead) && lookahead > 0.0, "lookahead", "must be a positive length in metres", lookahead);
  require(std::isfinite(max_cut) && max_cut >= 0.0, "max_cut", "must be a non-negative length in metres", max_cut);
  require(std::isfinite(max_turn_rate) && max_turn_rate > 0.0, "max_turn_rate", "must be positive (rad/s)",
          max_turn_rate);
  require(std::isfinite(dt) && dt > 0.0, "dt", "must be a positive time in seconds", dt);
  require(std::isfinite(zones_at) && zones_at >= 0.0, "zones_at", "must be a time >= 0 in seconds", zones_at);
  require(!(speed * dt > lookahead), "speed",
          "must not carry the robot past the pursuit lookahead in one step (speed * dt <= lookahead)", speed);
  require(std::isfinite(update_period) && update_period > 0.0, "update_period", "must be a positive time in seconds",
          update_period);
  require(std::isfinite(plan_period) && plan_period > 0.0, "plan_period", "must be a positive time in seconds",
          plan_period);
  require(std::isfinite(time_limit) && time_limit > 0.0, "time_limit", "must be a positive time in seconds",
          time_limit);
  require(time_limit / dt <= 1e8, "time_limit", "must be at most 1e8 steps of dt", time_limit);
  require(std::isfinite(no_path_timeout) && no_path_timeout > 0.0, "no_path_timeout",
          "must be a positive time in seconds", no_path_timeout);
  require(std::isfinite(stuck_timeout) && stuck_timeout > 0.0, "stuck_timeout", "must be a positive time in seconds",
          stuck_timeout);
  require(std::isfinite(stuck_distance) && stuck_distance >= 0.0, "stuck_distance",
          "must be a non-negative length in metres", stuck_distance);
}

ElevationMap sensor_window(const ElevationMap& truth, Point2 robot, double radius, bool circular) {
  if (!(std::isfinite(radius) && radius > 0.0))
    throw std::invalid_argument("sensor_window: radius must be a positive length in metres, got " + num(radius));
  if (truth.empty() || !finite(robot)) return {};
  Box box = Box::around(robot, radius);
  if (box.x1 < truth.x_min() || box.x0 > truth.x_max() || box.y1 < truth.y_min() || box.y0 > truth.y_max()) return {};
  // clipped to the map first, so that a huge radius cannot overflow the cell indices of crop
  // (a radius of 1.08e8 m at 0.05 m saw nothing at all)
  box = {std::max(box.x0, truth.x_min()), std::max(box.y0, truth.y_min()), std::min(box.x1, truth.x_max()),
         std::min(box.y1, truth.y_max())};
  ElevationMap w;
  try {
    w = truth.crop(box);  // the cells whose centres lie in the square, on truth's grid
  } catch (const std::invalid_argument&) {
    return {};  // the square holds no cell centre of the map
  }
  if (circular) {
    const double r2 = radius * radius;
    for (int r = 0; r < w.rows(); ++r)
      for (int c = 0; c < w.cols(); ++c) {
        const Point2 p = w.center_of({r, c});
        const double dx = p.x - robot.x, dy = p.y - robot.y;
        if (dx * dx + dy * dy > r2) w.at(r, c) = std::numeric_limits<float>::quiet_NaN();
      }
  }
  return w;
}

int add_wall(ElevationMap& map, Point2 a, Point2 b, double height, double thickness) {
  if (!finite(a) || !finite(b)) throw std::invalid_argument("add_wall: the end points must be finite");
  if (!std::isfinite(height)) throw std::invalid_argument("add_wall: height must be finite, got " + num(height));
  if (!(std::isfinite(thickness) && thickness > 0.0))
    throw std::invalid_argument("add_wall: thickness must be a positive length in metres, got " + num(thickness));
  if (map.empty()) return 0;
  const double half = thickness / 2.0, res = map.resolution();
  const int c0 = std::max(0, to_index(std::floor((std::min(a.x, b.x) - half - map.x_min()) / res)));
  const int c1 = std::min(map.cols() - 1, to_index(std::floor((std::max(a.x, b.x) + half - map.x_min()) / res)));
  const int r0 = std::max(0, to_index(std::floor((map.y_max() - std::max(a.y, b.y) - half) / res)));
  const int r1 = std::min(map.rows() - 1, to_index(std::floor((map.y_max() - std::min(a.y, b.y) + half) / res)));
  int raised = 0;
  for (int r = r0; r <= r1; ++r)
    for (int c = c0; c <= c1; ++c) {
      float& h = map.at(r, c);
      if (std::isnan(h) || segment_distance(map.center_of({r, c}), a, b) > half) continue;
      h = static_cast<float>(h + height);
      ++raised;
    }
  return raised;
}

// ---- pure pursuit -------------------------------------------------------------------------------

std::optional<Point2> PurePursuit::target(const std::vector<Point3>& path, Point2 robot) {
  at_end_ = false;
  if (path.empty()) return std::nullopt;
  const std::size_t n = path.size();
  if (n == 1) {
    at_end_ = true;
    return Point2{path[0].x, path[0].y};
  }
  index_ = std::min(index_, n - 2);
  // closest point on the segments from index_ on, within lookahead + 3 m of path length; where
  // the path passes the robot more than once (a new path that joins a node just behind the
  // robot doubles back past it), the last passage within kDoubleBack of the closest distance
  constexpr double kDoubleBack = 0.1;
  const double search = lookahead_ + 3.0;
  near_.clear();
  double along = 0.0;  // path length from the start of segment index_ to the start of segment i
  double min_d = std::numeric_limits<double>::infinity();
  for (std::size_t i = index_; i + 1 < n && along <= search; ++i) {
    const Point2 a{path[i].x, path[i].y}, b{path[i + 1].x, path[i + 1].y};
    const double vx = b.x - a.x, vy = b.y - a.y, len = std::hypot(vx, vy);
    double u = 0.0;
    if (len > 0.0) u = std::clamp(((robot.x - a.x) * vx + (robot.y - a.y) * vy) / (len * len), 0.0, 1.0);
    const double d = std::hypot(robot.x - (a.x + u * vx), robot.y - (a.y + u * vy));
    near_.push_back({d, u * len});
    min_d = std::min(min_d, d);
    along += len;
  }
  // the last segment that close (on a single passage this moves the closest point at most
  // sqrt(kDoubleBack^2 + 2 kDoubleBack min_d) along the path)
  std::size_t k = near_.size() - 1;
  while (near_[k].first > min_d + kDoubleBack) --k;
  const std::size_t best = index_ + k;
  const double best_off = near_[k].second;  // offset into segment `best`
  index_ = best;
  // the first path point at least lookahead further along
  std::size_t j = best + 1;
  for (double s = 0.0;; ++j) {  // s: path length from the start of segment `best` to point j
    s += std::hypot(path[j].x - path[j - 1].x, path[j].y - path[j - 1].y);
    if (s - best_off >= lookahead_ || j == n - 1) break;
  }
  if (max_cut_ > 0.0) {
    // pull back while the chord from the closest point of the path to path[j] passes farther
    // than max_cut from a path point it skips (a property of the path, not of the robot's
    // offset from it, so that the pursuit point does not jump back and forth)
    const Point2 a{path[best].x, path[best].y}, b{path[best + 1].x, path[best + 1].y};
    const double len = std::hypot(b.x - a.x, b.y - a.y), u = len > 0.0 ? best_off / len : 0.0;
    const Point2 foot{a.x + u * (b.x - a.x), a.y + u * (b.y - a.y)};
    for (; j > best + 1; --j) {
      const Point2 c{path[j].x, path[j].y};
      bool ok = true;
      for (std::size_t k = best + 1; k < j && ok; ++k) ok = segment_distance({path[k].x, path[k].y}, foot, c) <= max_cut_;
      if (ok) break;
    }
  }
  at_end_ = j == n - 1;
  return Point2{path[j].x, path[j].y};
}

// ---- simulator ----------------------------------------------------------------------------------

Simulator::Simulator(const ElevationMap& truth, ElevationMap prior, const Params& params, const SimOptions& options)
    : truth_(&truth),
      options_(options),
      params_(params),
      manager_(checked_prior(truth, std::move(prior), options), params),
      navigator_(manager_, params) {}

const char* to_string(SimOutcome o) {
  switch (o) {
    case SimOutcome::None: return "";
    case SimOutcome::GoalReached: return "goal_reached";
    case SimOutcome::NoPath: return "no_path";
    case SimOutcome::TimeLimit: return "time_limit";
    case SimOutcome::Stuck: return "stuck";
  }
  return "?";
}

const char* to_string(SimEventKind k) {
  switch (k) {
    case SimEventKind::Replan: return "replan";
    case SimEventKind::Subgoal: return "subgoal";
    case SimEventKind::Build: return "build";
    case SimEventKind::GoalReached: return "goal_reached";
    case SimEventKind::NoPath: return "no_path";
    case SimEventKind::TimeLimit: return "time_limit";
    case SimEventKind::Stuck: return "stuck";
    case SimEventKind::Zones: return "zones";
  }
  return "?";
}

SimResult Simulator::run(const std::function<void(const SimFrame&)>& on_frame, double frame_period) {
  if (ran_) throw std::logic_error("Simulator::run: a simulator runs once");
  ran_ = true;
  if (on_frame && !(std::isfinite(frame_period) && frame_period > 0.0))
    throw std::invalid_argument("Simulator::run: frame_period must be a positive time in seconds, got " +
                                num(frame_period));
  const SimOptions& o = options_;
  SimResult res;
  Point2 robot = o.start;
  double heading = wrap_angle(o.start_heading);
  double z = truth_->height_at(robot);
  if (std::isnan(z)) z = 0.0;

  const auto event = [&](double t, SimEventKind kind, std::string detail) -> SimEvent& {
    SimEvent e;
    e.t = t;
    e.kind = kind;
    e.detail = std::move(detail);
    e.where = robot;
    res.events.push_back(std::move(e));
    return res.events.back();
  };

  const auto apply_zones = [&](double t) {
    const UpdateStats z = manager_.set_zones(o.zones);
    event(t, SimEventKind::Zones, "zones in force (" + std::to_string(o.zones.keep_out_cells()) + " keep-out, " +
                                      std::to_string(o.zones.allowed_cells()) + " allowed, " +
                                      std::to_string(o.zones.avoid_cells()) + " avoid cells): " +
                                      std::to_string(z.invalidated) + " nodes invalidated, " +
                                      std::to_string(z.edges_removed) + " edges removed");
  };
  bool zones_pending = !o.zones.empty();
  if (zones_pending && o.zones_at <= 0.0) {
    apply_zones(0.0);
    zones_pending = false;
  }
  // a prebuilt map: the global graph from the start before anything is sensed
  if (manager_.map().known(o.start)) {
    const BuildStatus b = manager_.build_from(o.start);
    event(0.0, SimEventKind::Build, std::string("graph built on the prior map from the start: ") + to_string(b) + ", " +
                            std::to_string(manager_.graph().node_count()) + " nodes");
  }
  navigator_.set_goal(o.goal);

  PurePursuit pursuit(o.lookahead, o.max_cut);
  std::vector<Point3> followed;  // the path pure pursuit follows (a copy, to notice changes)
  double next_update = 0.0, next_plan = 0.0, next_frame = 0.0;
  std::optional<double> no_path_since;
  Point2 anchor = robot;  // progress check
  double anchor_t = 0.0;
  int last_subgoal = -1;
  bool had_path = true;  // the navigator had a path after its last step (true: report the first failure)
  double update_sum = 0.0, plan_sum = 0.0;

  for (long k = 0;; ++k) {
    const double t = static_cast<double>(k) * o.dt;
    SimSample s;
    s.t = t;

    // zones that come into force now
    if (zones_pending && t + kTimeEps >= o.zones_at) {
      apply_zones(t);
      zones_pending = false;
    }

    // sense and update the graph
    if (t + kTimeEps >= next_update) {
      while (next_update <= t + kTimeEps) next_update += o.update_period;
      const ElevationMap window = sensor_window(*truth_, robot, o.sensor_radius, o.circular_sensor);
      if (!window.empty()) {
        const auto t0 = std::chrono::steady_clock::now();
        manager_.update(window, robot);
        s.update_ms = ms_since(t0);
        ++res.timing.updates;
        update_sum += s.update_ms;
        res.timing.update_ms_max = std::max(res.timing.update_ms_max, s.update_ms);
      }
    }

    // plan
    if (t + kTimeEps >= next_plan) {
      while (next_plan <= t + kTimeEps) next_plan += o.plan_period;
      const auto t0 = std::chrono::steady_clock::now();
      const std::optional<ReplanReason> reason = navigator_.step(robot);
      s.plan_ms = ms_since(t0);
      ++res.timing.plans;
      plan_sum += s.plan_ms;
      res.timing.plan_ms_max = std::max(res.timing.plan_ms_max, s.plan_ms);
      const NavPlan& cur = navigator_.current();
      // a NoPath retry that finds nothing again is not recorded (the navigator retries every step)
      const bool retry_failed = reason == ReplanReason::NoPath && !cur.plan.found() && !had_path;
      had_path = cur.plan.found();
      if (reason && !retry_failed) {
        SimEvent& e = event(t, SimEventKind::Replan, to_string(*reason));
        e.reason = *reason;
        if (!cur.plan.found()) e.detail += ": no path (" + cur.plan.message + ")";
        ++res.replans;
      }
      if (cur.plan.found() && cur.to_subgoal) {
        if (cur.subgoal_node != last_subgoal) {
          SimEvent& e = event(t, SimEventKind::Subgoal, "node " + std::to_string(cur.subgoal_node));
          e.node = cur.subgoal_node;
          const Graph& g = manager_.graph();
          e.was_frontier = cur.subgoal_node >= 0 && cur.subgoal_node < g.node_count() &&
                           g.node(cur.subgoal_node).state == NodeState::Frontier;
          if (!e.was_frontier) e.detail += " (not a frontier node)";
          last_subgoal = cur.subgoal_node;
        }
      } else {
        last_subgoal = -1;
      }
      if (cur.plan.found()) {
        no_path_since.reset();
        if (!same_points(cur.plan.smoothed, res.last_path)) res.last_path = cur.plan.smoothed;
      } else if (!no_path_since) {
        no_path_since = t;
      }
    }

    const NavPlan& cur = navigator_.current();
    const Graph& g = manager_.graph();
    s.pose = {robot.x, robot.y, z};
    s.heading = heading;
    s.nodes = g.node_count();
    s.edges = g.live_edge_count();
    s.frontier = static_cast<int>(manager_.frontier_nodes().size());
    s.has_path = cur.plan.found();
    res.trajectory.push_back(s);
    res.driven.push_back(s.pose);

    // end of the run?
    if (navigator_.goal_reached(robot)) {
      res.reached = true;
      res.outcome = SimOutcome::GoalReached;
      event(t, SimEventKind::GoalReached, "within " + num(params_.goal_tolerance) + " m of the goal");
    } else if (no_path_since && t - *no_path_since > o.no_path_timeout - kTimeEps) {
      res.outcome = SimOutcome::NoPath;
      event(t, SimEventKind::NoPath, "no path for " + num(t - *no_path_since) + " s: " + cur.plan.message);
    } else if (t + kTimeEps >= o.time_limit) {
      res.outcome = SimOutcome::TimeLimit;
      event(t, SimEventKind::TimeLimit, "time limit of " + num(o.time_limit) + " s");
    } else {
      if (std::hypot(robot.x - anchor.x, robot.y - anchor.y) > o.stuck_distance) {
        anchor = robot;
        anchor_t = t;
      } else if (t - anchor_t > o.stuck_timeout - kTimeEps) {
        res.outcome = SimOutcome::Stuck;
        event(t, SimEventKind::Stuck, "moved at most " + num(o.stuck_distance) + " m in " + num(t - anchor_t) + " s");
      }
    }
    const bool done = res.outcome != SimOutcome::None;

    if (on_frame && (done || t + kTimeEps >= next_frame)) {
      while (next_frame <= t + kTimeEps) next_frame += frame_period;
      on_frame(SimFrame{t, manager_, robot, heading, cur, res.driven, done});
    }
    if (done) {
      res.duration = t;
      break;
    }

    // follow the path (pure pursuit, unicycle)
    if (cur.plan.found()) {
      if (!same_points(cur.plan.smoothed, followed)) {
        followed = cur.plan.smoothed;
        pursuit.reset();
      }
      if (const std::optional<Point2> target = pursuit.target(followed, robot)) {
        const double dx = target->x - robot.x, dy = target->y - robot.y, dist = std::hypot(dx, dy);
        if (dist > 1e-6) {
          const double err = wrap_angle(std::atan2(dy, dx) - heading);
          const double max_turn = o.max_turn_rate * o.dt;
          const double turn = std::clamp(err, -max_turn, max_turn);
          heading = wrap_angle(heading + turn);
          // turn in place while the target is more than 90 degrees off
          double step = o.speed * o.dt * std::max(0.0, std::cos(err - turn));
          if (pursuit.at_end()) step = std::min(step, dist);
          robot.x += step * std::cos(heading);
          robot.y += step * std::sin(heading);
          res.distance_driven += step;
          const float h = truth_->height_at(robot);
          if (!std::isnan(h)) z = h;
        }
      }
    }
  }

  if (res.timing.updates > 0) res.timing.update_ms_mean = update_sum / res.timing.updates;
  if (res.timing.plans > 0) res.timing.plan_ms_mean = plan_sum / res.timing.plans;
  res.last_plan = navigator_.current();
  return res;
}

}  // namespace trg::sim
