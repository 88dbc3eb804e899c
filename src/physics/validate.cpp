// A robot's validation envelope on synthetic terrains.
#include "physics/validate.hpp"

#include <time.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <mutex>

#include "physics/parallel.hpp"

namespace trg::physics {

namespace {
constexpr double kDeg = 3.14159265358979323846 / 180.0;

ElevationMap make_map(double size_x, double size_y, double res, double x0, double y0,
                      const std::function<double(double, double)>& f) {
  const int cols = static_cast<int>(std::lround(size_x / res)), rows = static_cast<int>(std::lround(size_y / res));
  ElevationMap m(rows, cols, res, x0, y0 + rows * res);
  for (int r = 0; r < rows; ++r)
    for (int c = 0; c < cols; ++c) {
      const Point2 p = m.center_of({r, c});
      m.at(r, c) = static_cast<float>(f(p.x, p.y));
    }
  return m;
}

std::uint64_t mix(std::uint64_t x) {
  x += 0x9E3779B97F4A7C15ull;
  x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ull;
  x = (x ^ (x >> 27)) * 0x94D049BB133111EBull;
  return x ^ (x >> 31);
}
double unit(std::uint64_t x) { return static_cast<double>(mix(x) >> 11) * 0x1.0p-53; }

struct TrialSetup {
  ElevationMap map;
  std::vector<Point3> path;
};

TrialSetup setup(Trial trial, double v) {
  TrialSetup s;
  switch (trial) {
    case Trial::Climb:
    case Trial::Descend:
      s.map = ramp_terrain(v);
      s.path = straight_path(s.map, {1.0, 1.5}, {8.0, 1.5});
      if (trial == Trial::Descend) std::reverse(s.path.begin(), s.path.end());
      break;
    case Trial::SideSlope:
      s.map = side_slope_terrain(v);
      s.path = straight_path(s.map, {1.0, 4.0}, {9.0, 4.0});
      break;
    case Trial::Step:
      s.map = step_terrain(v);
      s.path = straight_path(s.map, {1.0, 1.0}, {5.2, 1.0});
      break;
  }
  return s;
}
}  // namespace

double thread_cpu_seconds() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

ElevationMap ramp_terrain(double angle, double run_up, double ramp, double top, double width, double res) {
  const double t = std::tan(angle);
  return make_map(run_up + ramp + top, width, res, 0.0, 0.0, [=](double x, double) {
    return x < run_up ? 0.0 : x < run_up + ramp ? (x - run_up) * t : ramp * t;
  });
}

ElevationMap side_slope_terrain(double angle, double length, double width, double res) {
  const double t = std::tan(angle);
  return make_map(length, width, res, 0.0, 0.0, [=](double, double y) { return y * t; });
}

ElevationMap step_terrain(double height, double res) {
  return make_map(6.0, 2.0, res, 0.0, 0.0, [=](double x, double) { return x >= 3.0 ? height : 0.0; });
}

std::vector<Point3> straight_path(const ElevationMap& map, Point2 a, Point2 b, double spacing) {
  const double len = std::hypot(b.x - a.x, b.y - a.y);
  const int n = std::max(1, static_cast<int>(std::ceil(len / spacing)));
  std::vector<Point3> p;
  for (int i = 0; i <= n; ++i) {
    const double u = static_cast<double>(i) / n, x = a.x + u * (b.x - a.x), y = a.y + u * (b.y - a.y);
    const float z = map.height_at({x, y});
    p.push_back({x, y, std::isnan(z) ? 0.0 : z});
  }
  return p;
}

std::vector<Point3> flat_test_path(std::uint64_t seed, double length) {
  const double ds = 0.1;
  const int n = static_cast<int>(std::lround(length / ds));
  std::vector<Point3> p{{0, 0, 0}};
  double heading = 2 * 3.14159265358979323846 * unit(seed * 1000003ull), kappa = 0, x = 0, y = 0;
  for (int i = 1; i <= n; ++i) {
    const int piece = (i - 1) / 20;  // a new target curvature every 2 m
    const double target = 0.35 * (2 * unit(seed * 1000003ull + 1 + piece) - 1);
    kappa += 0.1 * (target - kappa);
    heading += kappa * ds;
    x += ds * std::cos(heading);
    y += ds * std::sin(heading);
    p.push_back({x, y, 0});
  }
  return p;
}

const char* to_string(Trial t) {
  switch (t) {
    case Trial::Climb: return "climb";
    case Trial::Descend: return "descend";
    case Trial::SideSlope: return "side slope";
    case Trial::Step: return "step";
  }
  return "?";
}

bool trial_passed(Trial trial, const TraverseResult& r, const RobotSpec& robot) {
  if (r.outcome != Outcome::Reached) return false;
  switch (trial) {
    case Trial::Climb:
    case Trial::Step: return true;
    case Trial::Descend: return r.cross_track_max <= 0.3 && r.peak_speed <= 2.0 * robot.speed;
    case Trial::SideSlope: return r.cross_track_max <= 0.3;
  }
  return false;
}

TrialRun run_trial(const RobotSpec& robot, Trial trial, double value, double friction) {
  const TrialSetup s = setup(trial, value);
  const World world(s.map, robot);
  TraverseOptions o;
  o.friction = friction;
  o.sample_period = 0;
  TrialRun run;
  run.trial = trial;
  run.value = value;
  run.friction = friction;
  run.result = traverse(world, s.path, o);
  run.passed = trial_passed(trial, run.result, robot);
  return run;
}

Limit find_limit(const RobotSpec& robot, Trial trial, double friction, double start, double coarse, double fine,
                 double max) {
  const bool step = trial == Trial::Step;
  if (start <= 0) start = step ? 0.01 : 2 * kDeg;
  if (coarse <= 0) coarse = step ? 0.02 : 4 * kDeg;
  if (fine <= 0) fine = step ? 0.005 : 1 * kDeg;
  if (max <= 0) max = step ? 0.40 : 60 * kDeg;
  Limit lim;
  lim.trial = trial;
  lim.friction = friction;
  lim.first_failure = std::numeric_limits<double>::quiet_NaN();
  const double c0 = thread_cpu_seconds();
  const auto attempt = [&](double v) {
    const TrialRun r = run_trial(robot, trial, v, friction);
    ++lim.runs;
    lim.sim_s += r.result.time + r.result.settle_time;
    if (!r.passed) {
      lim.first_failure = v;
      lim.failure = std::string(to_string(r.result.outcome)) + " (" + r.result.detail + ")";
      if (r.result.outcome == Outcome::Reached) {
        char buf[160];
        std::snprintf(buf, sizeof buf, "reached, but %.2f m off the path at most, peak speed %.2f m/s",
                      r.result.cross_track_max, r.result.peak_speed);
        lim.failure = buf;
      }
    }
    return r.passed;
  };
  // values as start + i * step (no accumulated rounding), rounded to 1e-9
  const auto value = [](double base, int i, double step) { return std::round((base + i * step) * 1e9) / 1e9; };
  double v = start, passed = 0;
  bool any_fail = false;
  for (int i = 0; (v = value(start, i, coarse)) <= max + 1e-12; ++i) {
    if (!attempt(v)) {
      any_fail = true;
      break;
    }
    passed = v;
  }
  if (any_fail && passed > 0) {
    const double fail_at = v, from = passed;  // first_failure stays the last value that failed
    for (int i = 1; value(from, i, fine) < fail_at - 1e-9; ++i) {
      const double w = value(from, i, fine);
      if (!attempt(w)) break;
      passed = w;
    }
  }
  lim.limit = passed;
  lim.cpu_s = thread_cpu_seconds() - c0;
  return lim;
}

namespace {
struct FlatRun {
  TraverseResult r;
  double cpu = 0;
};
FlatRun flat_run(const RobotSpec& robot, std::uint64_t seed) {
  const double c0 = thread_cpu_seconds();
  std::vector<Point3> path = flat_test_path(seed);
  double x0 = 1e9, y0 = 1e9, x1 = -1e9, y1 = -1e9;
  for (const Point3& p : path) {
    x0 = std::min(x0, p.x);
    y0 = std::min(y0, p.y);
    x1 = std::max(x1, p.x);
    y1 = std::max(y1, p.y);
  }
  const double margin = 3.0;
  const ElevationMap map = make_map(x1 - x0 + 2 * margin, y1 - y0 + 2 * margin, 0.05, x0 - margin, y0 - margin,
                                    [](double, double) { return 0.0; });
  const World world(map, robot);
  TraverseOptions o;
  o.seed = seed;
  o.sample_period = 0;
  FlatRun fr;
  fr.r = traverse(world, path, o);
  fr.cpu = thread_cpu_seconds() - c0;
  return fr;
}

void add_flat(FlatTracking& f, const FlatRun& run, std::uint64_t seed) {
  const TraverseResult& r = run.r;
  ++f.runs;
  if (r.outcome == Outcome::Reached) ++f.reached;
  else f.failures.push_back("seed " + std::to_string(seed) + ": " + to_string(r.outcome) + " (" + r.detail + ")");
  f.cross_track_mean += r.cross_track_mean;
  f.cross_track_max = std::max(f.cross_track_max, r.cross_track_max);
  f.speed_mean += r.speed_mean;
  f.slip_per_m += r.travelled > 0 ? r.slip / r.travelled : 0.0;
  f.sim_s += r.time + r.settle_time;
  f.cpu_s += run.cpu;
}
void finish_flat(FlatTracking& f) {
  if (f.runs == 0) return;
  f.cross_track_mean /= f.runs;
  f.speed_mean /= f.runs;
  f.slip_per_m /= f.runs;
}
}  // namespace

FlatTracking flat_tracking(const RobotSpec& robot, int runs, std::uint64_t seed0, int threads) {
  std::vector<FlatRun> out(std::max(0, runs));
  parallel_for(runs, threads, [&](int i) { out[i] = flat_run(robot, seed0 + i); });
  FlatTracking f;
  for (int i = 0; i < runs; ++i) add_flat(f, out[i], seed0 + i);
  finish_flat(f);
  return f;
}

Envelope measure_envelope(const RobotSpec& robot, const std::vector<double>& frictions, int flat_runs, int threads,
                          const std::function<void(int, int)>& progress) {
  static const Trial trials[4] = {Trial::Climb, Trial::Descend, Trial::SideSlope, Trial::Step};
  const int n_lim = static_cast<int>(frictions.size()) * 4, total = n_lim + std::max(0, flat_runs);
  Envelope env;
  env.robot = robot.name;
  env.limits.resize(n_lim);
  std::vector<FlatRun> flat(std::max(0, flat_runs));
  std::mutex mu;
  int done = 0;
  // the limit searches first: they are the longest jobs
  parallel_for(total, threads, [&](int i) {
    if (i < n_lim) env.limits[i] = find_limit(robot, trials[i % 4], frictions[i / 4]);
    else flat[i - n_lim] = flat_run(robot, 1 + static_cast<std::uint64_t>(i - n_lim));
    if (progress) {
      std::lock_guard<std::mutex> lock(mu);
      progress(++done, total);
    }
  });
  for (int i = 0; i < flat_runs; ++i) add_flat(env.flat, flat[i], 1 + static_cast<std::uint64_t>(i));
  finish_flat(env.flat);
  env.sim_s = env.flat.sim_s;
  env.cpu_s = env.flat.cpu_s;
  for (const Limit& l : env.limits) {
    env.sim_s += l.sim_s;
    env.cpu_s += l.cpu_s;
  }
  return env;
}

}  // namespace trg::physics
