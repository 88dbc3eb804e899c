// `trg traverse` and `trg bench envelope`: physics traversal from the command line.
#include "traverse.hpp"

#include <fmt/core.h>
#include <fmt/format.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "physics/traverse.hpp"
#include "physics/validate.hpp"
#include "trg/atomic_file.hpp"
#include "trg/io.hpp"
#include "trg/path.hpp"
#include "trg/render.hpp"
#include "json_text.hpp"

namespace trg::cli {

namespace fs = std::filesystem;
using nlohmann::json;

namespace {
constexpr double kRad2Deg = 180.0 / 3.14159265358979323846;
constexpr std::uintmax_t kMaxPathBytes = 64u << 20;
constexpr std::size_t kMaxPathPoints = 2'000'000;

using Clock = std::chrono::steady_clock;
double seconds_since(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }

/// Writes a file atomically (trg/atomic_file.hpp): the whole text or nothing.
void write_text(const fs::path& p, const std::string& text) {
  io::write_file_atomically(p.string(), [&](std::ostream& out) { out << text; });
}

std::string lower(std::string s) {
  for (char& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

std::string trim(const std::string& s) {
  const auto a = s.find_first_not_of(" \t\r"), b = s.find_last_not_of(" \t\r");
  return a == std::string::npos ? std::string() : s.substr(a, b - a + 1);
}

std::vector<std::string> split_csv(const std::string& line) {
  std::vector<std::string> out;
  std::string cell;
  std::istringstream in(line);
  while (std::getline(in, cell, ',')) out.push_back(trim(cell));
  if (!line.empty() && line.back() == ',') out.emplace_back();
  return out;
}

bool parse_double(const std::string& s, double& v) {
  if (s.empty()) return false;
  char* end = nullptr;
  v = std::strtod(s.c_str(), &end);
  return end == s.c_str() + s.size() && std::isfinite(v);
}

/// FNV-1a over a file's bytes: tells whether a robot file changed since its envelope was measured.
std::string file_fingerprint(const std::string& file) {
  std::ifstream in(file, std::ios::binary);
  std::uint64_t h = 1469598103934665603ull;
  char buf[4096];
  while (in.read(buf, sizeof buf) || in.gcount() > 0) {
    for (std::streamsize i = 0; i < in.gcount(); ++i) {
      h ^= static_cast<unsigned char>(buf[i]);
      h *= 1099511628211ull;
    }
  }
  return fmt::format("{:016x}", h);
}

std::vector<Point3> read_csv_path(const std::string& file) {
  std::ifstream in(file);
  if (!in) throw io::IoError("cannot read path '" + file + "'");
  std::string line;
  int line_no = 0;
  std::vector<Point3> pts;
  int zcol = -1;
  bool header_seen = false;
  while (std::getline(in, line)) {
    ++line_no;
    if (trim(line).empty()) continue;
    const std::vector<std::string> cells = split_csv(line);
    if (!header_seen) {
      header_seen = true;
      const std::string c0 = cells.empty() ? "" : lower(cells[0]);
      if (c0 == "lon" || c0 == "longitude")
        throw io::IoError("path '" + file + "': longitude/latitude paths cannot be travelled; write the path in the map's "
                          "frame (trg plan --out without --lonlat)");
      if (cells.size() < 2 || c0 != "x" || lower(cells[1]) != "y")
        throw io::IoError("path '" + file + "' line 1: expected a header starting with x,y (as trg plan --out writes)");
      for (std::size_t k = 2; k < cells.size(); ++k)
        if (lower(cells[k]) == "z") zcol = static_cast<int>(k);
      continue;
    }
    double x = 0, y = 0, z = 0;
    if (cells.size() < 2 || !parse_double(cells[0], x) || !parse_double(cells[1], y) ||
        (zcol >= 0 && (static_cast<int>(cells.size()) <= zcol || !parse_double(cells[zcol], z))))
      throw io::IoError(fmt::format("path '{}' line {}: expected finite numbers x,y{}", file, line_no, zcol >= 0 ? ",...,z" : ""));
    if (pts.size() >= kMaxPathPoints) throw io::IoError(fmt::format("path '{}': more than {} points", file, kMaxPathPoints));
    pts.push_back({x, y, zcol >= 0 ? z : std::nan("")});
  }
  if (!header_seen) throw io::IoError("path '" + file + "' is empty");
  return pts;
}

std::vector<Point3> json_points(const json& a, const std::string& file, const char* key) {
  if (!a.is_array()) throw io::IoError(fmt::format("path '{}': \"{}\" is not an array", file, key));
  if (a.size() > kMaxPathPoints) throw io::IoError(fmt::format("path '{}': more than {} points", file, kMaxPathPoints));
  std::vector<Point3> pts;
  pts.reserve(a.size());
  for (std::size_t i = 0; i < a.size(); ++i) {
    const json& p = a[i];
    const bool ok = p.is_array() && (p.size() == 2 || p.size() == 3) &&
                    std::all_of(p.begin(), p.end(), [](const json& v) { return v.is_number(); });
    if (!ok) throw io::IoError(fmt::format("path '{}': \"{}\"[{}] is not [x, y] or [x, y, z]", file, key, i));
    Point3 q{p[0].get<double>(), p[1].get<double>(), p.size() == 3 ? p[2].get<double>() : std::nan("")};
    if (!std::isfinite(q.x) || !std::isfinite(q.y))
      throw io::IoError(fmt::format("path '{}': \"{}\"[{}] is not finite", file, key, i));
    pts.push_back(q);
  }
  return pts;
}

/// The colour bins of the travelled track.
struct Bin {
  double upper;
  render::Colour colour;
  std::string label;
};
std::vector<Bin> colour_bins(const std::string& by) {
  if (by == "tilt")
    return {{10, {0.15, 0.35, 0.95}, "tilt < 10 deg"},
            {20, {0.1, 0.75, 0.2}, "tilt 10-20 deg"},
            {30, {1.0, 0.6, 0.0}, "tilt 20-30 deg"},
            {1e9, {0.9, 0.1, 0.1}, "tilt > 30 deg"}};
  return {{0.05, {0.15, 0.35, 0.95}, "slip < 0.05 m/s"},
          {0.2, {0.1, 0.75, 0.2}, "slip 0.05-0.2 m/s"},
          {0.5, {1.0, 0.6, 0.0}, "slip 0.2-0.5 m/s"},
          {1e9, {0.9, 0.1, 0.1}, "slip > 0.5 m/s"}};
}

json limit_json(const physics::Limit& l) {
  const bool step = l.trial == physics::Trial::Step;
  const double k = step ? 1.0 : kRad2Deg;
  const auto round6 = [](double v) { return std::round(v * 1e6) / 1e6; };
  return {{"trial", physics::to_string(l.trial)},
          {"friction", l.friction},
          {"unit", step ? "m" : "deg"},
          {"limit", round6(l.limit * k)},
          {"first_failure", std::isfinite(l.first_failure) ? json(round6(l.first_failure * k)) : json(nullptr)},
          {"failure", l.failure},
          {"runs", l.runs}};
}
}  // namespace

std::vector<Point3> read_path_file(const std::string& file, bool prefer_smoothed, bool* smoothed) {
  std::error_code ec;
  const auto size = fs::file_size(file, ec);
  if (ec) throw io::IoError("cannot read path '" + file + "': " + ec.message());
  if (size > kMaxPathBytes) throw io::IoError(fmt::format("path '{}': {} bytes is over the limit of {} MB", file, size, kMaxPathBytes >> 20));
  const std::string ext = lower(fs::path(file).extension().string());
  if (smoothed) *smoothed = false;
  if (ext == ".csv") return read_csv_path(file);
  if (ext != ".json")
    throw io::IoError("path '" + file + "': unknown format (use the .csv or .json that trg plan --out writes)");
  std::ifstream in(file);
  if (!in) throw io::IoError("cannot read path '" + file + "'");
  json j;
  try {
    j = json::parse(in);
  } catch (const json::exception& e) {
    throw io::IoError("path '" + file + "': not valid JSON: " + e.what());
  }
  if (!j.is_object()) throw io::IoError("path '" + file + "': expected a JSON object (trg plan's plan JSON)");
  if (j.contains("crs") && j["crs"].is_object() && j["crs"].value("epsg", json()).is_number() && j["crs"]["epsg"] == 4326)
    throw io::IoError("path '" + file + "': longitude/latitude paths cannot be travelled; write the path in the map's frame "
                      "(trg plan --out without --lonlat)");
  if (prefer_smoothed && j.contains("smoothed") && j["smoothed"].is_array() && j["smoothed"].size() >= 2) {
    if (smoothed) *smoothed = true;
    return json_points(j["smoothed"], file, "smoothed");
  }
  if (!j.contains("path")) throw io::IoError("path '" + file + "': no \"path\" (nor \"smoothed\") array");
  return json_points(j["path"], file, "path");
}

CLI::App* add_traverse_command(CLI::App& app, TraverseCliOptions& o) {
  CLI::App* c = app.add_subcommand(
      "traverse", "physics simulation (MuJoCo): a robot follows a planned path on the map; did it make it?");
  c->footer("The map becomes a MuJoCo height field; the robot (data/robots/ROBOT.xml) follows the path with pure pursuit "
            "and its own controller. Outcomes come from physics alone: reached, fell, stuck, left map, timeout, "
            "unstable. A .json path's smoothed points are used as they are; a .csv (raw) path is smoothed first "
            "with the moving average of --config (else the robot's profile config/robots/ROBOT.yaml). --seed fixes "
            "the friction draw (uniform 0.5-1.0) unless --friction is given. Writes run.json, trajectory.csv and "
            "traverse.png to --out. Exit code 0 when the goal is reached, 3 otherwise. docs/physics.md.");
  c->add_option("--path", o.path, "the path: .csv or .json written by trg plan --out")->required()->check(CLI::ExistingFile);
  c->add_option("--robot", o.robot, "rover | quadruped | an MJCF file with trg's <custom> fields (default rover)");
  c->add_option("--friction", o.friction, "sliding friction of the run (default: drawn from 0.5-1.0 with --seed)")
      ->check(CLI::Range(0.01, 5.0));
  c->add_option("--time-limit", o.time_limit, "simulated seconds (default 3 L_path / speed + 30 s)")->check(CLI::Range(0.1, 1e6));
  c->add_option("--goal-tolerance", o.goal_tolerance, "reached within this distance of the last point [m] (default 0.3)")
      ->check(CLI::Range(0.01, 100.0));
  c->add_flag("--no-smooth", o.no_smooth, "travel the file's points as they are (no moving average)");
  c->add_option("--colour", o.colour, "colour the travelled track by slip (default) or tilt")
      ->check(CLI::IsMember({"slip", "tilt"}));
  c->add_option("--out", o.out, "output directory (default out/traverse)");
  return c;
}

int run_traverse(const ElevationMap& map, const std::string& map_file, const std::string& config,
                 std::optional<std::uint64_t> seed, const TraverseCliOptions& o) {
  const physics::RobotSpec robot = physics::load_robot(o.robot);
  bool was_smoothed = false;
  std::vector<Point3> path = read_path_file(o.path, !o.no_smooth, &was_smoothed);
  if (path.size() < 2) throw io::IoError("path '" + o.path + "': fewer than two points");
  for (Point3& p : path)
    if (!std::isfinite(p.z)) {
      const float h = map.height_at({p.x, p.y});
      p.z = std::isnan(h) ? 0.0 : h;
    }
  if (!map.contains(Point2{path.front().x, path.front().y})) {  // a start off the map: no path (exit code 3), as trg plan
    fmt::print(stderr, "error: no path: path '{}' starts at ({:.2f}, {:.2f}), off the map (x [{:.2f}, {:.2f}], y [{:.2f}, {:.2f}])\n",
               o.path, path.front().x, path.front().y, map.x_min(), map.x_max(), map.y_min(), map.y_max());
    return 3;
  }
  std::string smoothing = was_smoothed ? "the file's smoothed path" : "as given (--no-smooth)";
  if (!was_smoothed && !o.no_smooth) {
    Params params;
    std::string from = "defaults";
    const std::string profile = config.empty() ? physics::robot_profile(robot.name) : config;
    if (!profile.empty()) {
      std::vector<std::string> warnings;
      params = io::load_params_yaml(profile, &warnings);
      for (const auto& w : warnings) fmt::print(stderr, "warning: {}\n", w);
      from = profile;
    }
    path = smooth_moving_average(path, params.smoothing_step, params.smoothing_window);
    smoothing = fmt::format("moving average, window {}, step {} m ({})", params.smoothing_window, params.smoothing_step, from);
  }

  std::error_code ec;
  fs::create_directories(o.out, ec);
  if (ec) throw io::IoError("cannot create '" + o.out + "': " + ec.message());

  const auto t0 = Clock::now();
  const physics::World world(map, robot);
  const double build_s = seconds_since(t0);
  const physics::HeightField& hf = world.terrain();
  fmt::print("robot     {} ({}): {:.1f} kg, controller {}, cruise {:.2f} m/s, timestep {} s\n", robot.name, robot.file, robot.mass,
             robot.controller, robot.speed, robot.timestep);
  fmt::print("terrain   {}: height field {} x {} at {} m (border {} cells), {} unknown cells filled, built in {:.2f} s\n", map_file,
             hf.ncol, hf.nrow, hf.resolution, hf.border, hf.unknown_cells, build_s);
  fmt::print("path      {}: {} points, {:.2f} m, {}\n", o.path, path.size(), polyline_length(path), smoothing);

  physics::TraverseOptions topt;
  if (o.friction) topt.friction = *o.friction;
  topt.seed = seed.value_or(1);
  topt.time_limit = o.time_limit;
  topt.goal_tolerance = o.goal_tolerance;
  const bool tty = isatty(fileno(stderr));
  auto last_print = Clock::now();
  bool printed = false;
  topt.progress = [&](const physics::TraverseProgress& p) {
    if (!tty || std::chrono::duration<double>(Clock::now() - last_print).count() < 0.5) return;
    last_print = Clock::now();
    printed = true;
    fmt::print(stderr, "\rtraverse  t = {:6.1f} s, {:6.1f} of {:.1f} m, {:.1f} s wall", p.t, p.s, p.path_length, seconds_since(t0));
  };
  const auto t1 = Clock::now();
  const double c1 = physics::thread_cpu_seconds();
  const physics::TraverseResult r = physics::traverse(world, path, topt);
  const double cpu_s = physics::thread_cpu_seconds() - c1, wall_s = seconds_since(t1);
  if (printed) fmt::print(stderr, "\n");
  const double sim_s = r.time + r.settle_time;

  fmt::print("outcome   {} ({}) at t = {:.1f} s, friction {:.3f}\n", physics::to_string(r.outcome), r.detail, r.time, r.friction);
  fmt::print("travel    L_trav {:.2f} m of L_path {:.2f} m, T = {:.3f} (T_stop = {:.3f} against the {:.2f} m of path up to "
             "where it stopped), {:.2f} m from the goal, cross-track mean {:.3f} m max {:.3f} m\n",
             r.travelled, r.path_length, r.T, r.T_stop, r.path_length_to_stop, r.goal_distance, r.cross_track_mean,
             r.cross_track_max);
  fmt::print("physics   slip {:.2f} m, peak roll {:.1f} deg, pitch {:.1f} deg, energy {:.0f} J, cost of transport {:.3f}, "
             "body contact {:.1f} s, on unknown cells {:.1f} s\n",
             r.slip, r.peak_roll * kRad2Deg, r.peak_pitch * kRad2Deg, r.energy, r.cot, r.body_contact_time, r.filled_contact_time);
  fmt::print("speed     {:.1f} s simulated in {:.2f} s CPU ({:.1f}x real time), {:.2f} s wall\n", sim_s, cpu_s,
             cpu_s > 0 ? sim_s / cpu_s : 0.0, wall_s);

  const fs::path out(o.out);
  // trajectory.csv
  io::write_file_atomically((out / "trajectory.csv").string(), [&](std::ostream& f) {
    f << "t,x,y,z,roll_deg,pitch_deg,yaw_deg,speed,slip_rate,s,cross_track";
    for (const auto& name : r.feet) f << "," << name << "_x," << name << "_y," << name << "_z," << name << "_contact";
    f << "\n";
    for (const auto& s : r.trajectory) {
      f << fmt::format("{:.3f},{:.4f},{:.4f},{:.4f},{:.3f},{:.3f},{:.3f},{:.4f},{:.4f},{:.4f},{:.4f}", s.t, s.trunk.x, s.trunk.y,
                       s.trunk.z, s.roll * kRad2Deg, s.pitch * kRad2Deg, s.yaw * kRad2Deg, s.speed, s.slip_rate, s.s,
                       s.cross_track);
      for (std::size_t k = 0; k < s.feet.size(); ++k)
        f << fmt::format(",{:.4f},{:.4f},{:.4f},{}", s.feet[k].x, s.feet[k].y, s.feet[k].z, (s.contacts >> k) & 1u);
      f << "\n";
    }
  });
  // run.json
  bool stale = false;
  const json envelope = load_envelope(robot.name, &stale);
  {
    json pts = json::array();
    for (const Point3& p : path) pts.push_back({p.x, p.y, p.z});
    json j = {{"robot",
               {{"name", robot.name}, {"file", robot.file}, {"controller", robot.controller}, {"mass_kg", robot.mass},
                {"cruise_speed", robot.speed}, {"lookahead_m", robot.lookahead}, {"timestep_s", robot.timestep}}},
              {"map", map_file},
              {"terrain", {{"nrow", hf.nrow}, {"ncol", hf.ncol}, {"resolution", hf.resolution}, {"border_cells", hf.border},
                           {"unknown_cells_filled", hf.unknown_cells}, {"fill", "nearest known cell"}}},
              {"path_file", o.path},
              {"smoothing", smoothing},
              {"seed", topt.seed},
              {"friction", r.friction},
              {"friction_given", o.friction.has_value()},
              {"outcome", physics::to_string(r.outcome)},
              {"detail", r.detail},
              {"reached", r.outcome == physics::Outcome::Reached},
              {"time_s", r.time},
              {"settle_time_s", r.settle_time},
              {"L_path_m", r.path_length},
              {"L_trav_m", r.travelled},
              {"T", r.T},
              {"L_path_to_stop_m", r.path_length_to_stop},
              {"T_stop", r.T_stop},
              {"progress_m", r.progress},
              {"goal_distance_m", r.goal_distance},
              {"goal_tolerance_m", o.goal_tolerance},
              {"cross_track_mean_m", r.cross_track_mean},
              {"cross_track_max_m", r.cross_track_max},
              {"slip_m", r.slip},
              {"peak_roll_deg", r.peak_roll * kRad2Deg},
              {"peak_pitch_deg", r.peak_pitch * kRad2Deg},
              {"peak_tilt_deg", r.peak_tilt * kRad2Deg},
              {"peak_speed_mps", r.peak_speed},
              {"mean_speed_mps", r.speed_mean},
              {"energy_J", r.energy},
              {"cost_of_transport", r.cot},
              {"body_contact_s", r.body_contact_time},
              {"unknown_contact_s", r.filled_contact_time},
              {"contact_overflows", r.contact_overflows},
              {"physics_steps", r.steps},
              {"cpu_s", cpu_s},
              {"wall_s", wall_s},
              {"real_time_factor_cpu", cpu_s > 0 ? sim_s / cpu_s : 0.0},
              {"path", pts},
              {"envelope", envelope},
              {"envelope_stale", stale}};
    write_text(out / "run.json", trg::json_text(j, 1) + "\n");
  }
  // traverse.png: the path and the track over the terrain around them
  {
    double x0 = 1e300, y0 = 1e300, x1 = -1e300, y1 = -1e300;
    const auto grow = [&](double x, double y) {
      x0 = std::min(x0, x);
      y0 = std::min(y0, y);
      x1 = std::max(x1, x);
      y1 = std::max(y1, y);
    };
    for (const Point3& p : path) grow(p.x, p.y);
    for (const auto& s : r.trajectory) grow(s.trunk.x, s.trunk.y);
    const double margin = 2.0;
    const Box box{std::max(x0 - margin, map.x_min()), std::max(y0 - margin, map.y_min()), std::min(x1 + margin, map.x_max()),
                  std::min(y1 + margin, map.y_max())};
    const ElevationMap view = map.crop(box);
    std::vector<render::PathLayer> layers;
    render::PathLayer planned;
    planned.points = path;
    planned.colour = {1.0, 1.0, 1.0};
    planned.width_px = 5.0;
    planned.label = fmt::format("path (smoothed), L_path = {:.1f} m", r.path_length);
    layers.push_back(planned);
    const std::vector<Bin> bins = colour_bins(o.colour);
    const auto bin_of = [&](const physics::TrajectorySample& s) {
      const double v = o.colour == "tilt" ? std::acos(std::clamp(std::cos(s.roll) * std::cos(s.pitch), -1.0, 1.0)) * kRad2Deg
                                          : s.slip_rate;
      std::size_t b = 0;
      while (b + 1 < bins.size() && v >= bins[b].upper) ++b;
      return b;
    };
    std::size_t k = 0;
    while (k < r.trajectory.size()) {
      if (r.trajectory[k].t < 0) {
        ++k;
        continue;
      }
      const std::size_t b = bin_of(r.trajectory[k]);
      render::PathLayer seg;
      seg.colour = bins[b].colour;
      seg.width_px = 3.0;
      seg.points.push_back(r.trajectory[k].trunk);
      std::size_t j = k + 1;
      while (j < r.trajectory.size() && bin_of(r.trajectory[j]) == b) seg.points.push_back(r.trajectory[j++].trunk);
      if (j < r.trajectory.size()) seg.points.push_back(r.trajectory[j].trunk);  // joined to the next piece
      layers.push_back(std::move(seg));
      k = j;
    }
    for (const Bin& b : bins) {
      render::PathLayer legend;
      legend.colour = b.colour;
      legend.label = "track: " + b.label;
      layers.push_back(legend);
    }
    render::RenderOptions ro;
    ro.draw_edges = false;
    ro.start = r.start;
    ro.goal = r.goal;
    ro.title = fmt::format("{}: {} at t = {:.1f} s, T = {:.3f}, slip {:.1f} m, mu = {:.2f}", robot.name,
                           physics::to_string(r.outcome), r.time, r.T, r.slip, r.friction);
    render::render_png((out / "traverse.png").string(), view, nullptr, layers, ro);
  }
  fmt::print("wrote     {0}/run.json, {0}/trajectory.csv, {0}/traverse.png\n", o.out);
  if (!envelope.is_null())
    fmt::print("envelope  {} is validated for: {}{}\n", robot.name, envelope.value("summary", std::string("see run.json")),
               stale ? " (STALE: the robot file changed since; rerun trg bench envelope)" : "");
  if (r.outcome != physics::Outcome::Reached) {
    std::fflush(stdout);
    fmt::print(stderr, "error: goal not reached: {} ({})\n", physics::to_string(r.outcome), r.detail);
    return 3;
  }
  return 0;
}

// ---- the envelope -----------------------------------------------------------------------------

CLI::App* add_envelope_command(CLI::App& bench, EnvelopeCliOptions& o) {
  CLI::App* c = bench.add_subcommand("envelope", "a robot's validation envelope in physics (slopes, side slopes, steps, flat tracking)");
  c->footer("Measures, with the robot's own controller through the physics evaluator: the steepest ramp it climbs and "
            "descends, the steepest side slope it holds, the highest step it climbs (each at every --friction), and "
            "--flat-runs seeded 20 m curves on flat ground. Writes ROBOT.envelope.json and ROBOT.envelope.md to --out; "
            "--save also puts the JSON next to the robot file, where trg bench paper and trg traverse report it. "
            "docs/physics.md.");
  c->add_option("--robot", o.robot, "rover | quadruped | an MJCF file (default rover)");
  c->add_option("--friction", o.frictions, "frictions to measure the limits at (default 0.5 1.0)")
      ->expected(1, 8)
      ->check(CLI::Range(0.05, 5.0));
  c->add_option("--flat-runs", o.flat_runs, "seeded flat-ground runs (default 100)")->check(CLI::Range(0, 100000));
  c->add_option("--threads", o.threads, "threads (default 0: all cores)")->check(CLI::Range(0, 1024));
  c->add_option("--out", o.out, "output directory (default out/envelope)");
  c->add_flag("--save", o.save, "also write the JSON next to the robot file (data/robots/ROBOT.envelope.json)");
  return c;
}

int run_envelope(const EnvelopeCliOptions& o) {
  const physics::RobotSpec robot = physics::load_robot(o.robot);
  std::error_code ec;
  fs::create_directories(o.out, ec);
  if (ec) throw io::IoError("cannot create '" + o.out + "': " + ec.message());
  const bool tty = isatty(fileno(stderr));
  const auto t0 = Clock::now();
  const physics::Envelope env = physics::measure_envelope(robot, o.frictions, o.flat_runs, o.threads, [&](int done, int total) {
    if (!tty) return;
    fmt::print(stderr, "\renvelope  {}/{} jobs, {:.0f} s", done, total, seconds_since(t0));
    if (done == total) fmt::print(stderr, "\n");
  });
  const double wall_s = seconds_since(t0);
  json limits = json::array();
  for (const auto& l : env.limits) limits.push_back(limit_json(l));
  const auto& f = env.flat;
  std::string summary;
  for (const auto& l : env.limits)
    if (l.friction == o.frictions.front()) {
      summary += (summary.empty() ? "" : ", ") +
                 fmt::format("{} {}", physics::to_string(l.trial),
                             l.trial == physics::Trial::Step ? fmt::format("{:.3f} m", l.limit) : fmt::format("{:.0f} deg", l.limit * kRad2Deg));
    }
  summary += fmt::format(" at mu = {}", o.frictions.front());
  json j = {{"robot", robot.name},
            {"robot_file", fs::path(robot.file).filename().string()},
            {"robot_fingerprint", file_fingerprint(robot.file)},
            {"mass_kg", robot.mass},
            {"cruise_speed", robot.speed},
            {"summary", summary},
            {"flat", {{"runs", f.runs}, {"reached", f.reached}, {"success_pct", f.runs ? 100.0 * f.reached / f.runs : 0.0},
                      {"cross_track_mean_m", f.cross_track_mean}, {"cross_track_max_m", f.cross_track_max},
                      {"speed_mean_mps", f.speed_mean}, {"slip_per_m", f.slip_per_m}, {"failures", f.failures}}},
            {"limits", limits},
            {"simulated_s", env.sim_s},
            {"cpu_s", env.cpu_s},
            {"real_time_factor_cpu", env.cpu_s > 0 ? env.sim_s / env.cpu_s : 0.0},
            {"wall_s", wall_s},
            {"measured_by", fmt::format("trg bench envelope --robot {} --flat-runs {}", o.robot, o.flat_runs)}};
  const fs::path jp = fs::path(o.out) / (robot.name + ".envelope.json"), mp = fs::path(o.out) / (robot.name + ".envelope.md");
  write_text(jp, trg::json_text(j, 1) + "\n");
  const std::string md = envelope_markdown(j);
  write_text(mp, "# Validation envelope: " + robot.name + "\n\n" + md);
  fmt::print("{}", md);
  fmt::print("wrote     {}, {}\n", jp.string(), mp.string());
  if (o.save) {
    const fs::path sp = fs::path(robot.file).parent_path() / (robot.name + ".envelope.json");
    write_text(sp, trg::json_text(j, 1) + "\n");
    fmt::print("wrote     {}\n", sp.string());
  }
  return 0;
}

json load_envelope(const std::string& robot, bool* stale) {
  if (stale) *stale = false;
  std::string file;
  try {
    file = physics::robot_file(robot);
  } catch (const std::exception&) {
    return nullptr;
  }
  const fs::path p = fs::path(file).parent_path() / (fs::path(file).stem().string() + ".envelope.json");
  std::error_code ec;
  if (!fs::is_regular_file(p, ec) || fs::file_size(p, ec) > (1u << 20)) return nullptr;
  std::ifstream in(p);
  json j = json::parse(in, nullptr, false);
  if (j.is_discarded() || !j.is_object()) return nullptr;
  if (stale) *stale = j.value("robot_fingerprint", std::string()) != file_fingerprint(file);
  return j;
}

std::string envelope_markdown(const json& e) {
  if (!e.is_object()) return "(no envelope measured: run `trg bench envelope --robot ROBOT --save`)\n";
  std::vector<double> frictions;
  for (const auto& l : e.value("limits", json::array()))
    if (std::find(frictions.begin(), frictions.end(), l.value("friction", 0.0)) == frictions.end())
      frictions.push_back(l.value("friction", 0.0));
  std::string md = "| " + e.value("robot", std::string("robot")) + " |";
  for (double f : frictions) md += fmt::format(" mu = {} |", f);
  md += "\n|---|";
  for (std::size_t i = 0; i < frictions.size(); ++i) md += "---|";
  md += "\n";
  static const std::pair<const char*, const char*> rows[] = {{"climb", "steepest ramp climbed"},
                                                             {"descend", "steepest ramp descended (under control)"},
                                                             {"side slope", "steepest side slope held"},
                                                             {"step", "highest step climbed"}};
  for (const auto& [trial, label] : rows) {
    md += std::string("| ") + label + " |";
    for (double f : frictions) {
      std::string cell = " — |";
      for (const auto& l : e.value("limits", json::array()))
        if (l.value("trial", std::string()) == trial && l.value("friction", 0.0) == f) {
          const bool m = l.value("unit", std::string()) == "m";
          cell = m ? fmt::format(" {:.3f} m |", l.value("limit", 0.0)) : fmt::format(" {:.0f} deg |", l.value("limit", 0.0));
        }
      md += cell;
    }
    md += "\n";
  }
  const json f = e.value("flat", json::object());
  md += fmt::format("\nFlat ground, seeded 20 m curves (friction 0.5-1.0): {}/{} reached ({:.1f} %), cross-track error mean "
                    "{:.3f} m, max {:.3f} m; mean speed {:.2f} m/s. Simulated {:.0f} s at {:.1f}x real time (CPU, one core).\n",
                    f.value("reached", 0), f.value("runs", 0), f.value("success_pct", 0.0), f.value("cross_track_mean_m", 0.0),
                    f.value("cross_track_max_m", 0.0), f.value("speed_mean_mps", 0.0), e.value("simulated_s", 0.0),
                    e.value("real_time_factor_cpu", 0.0));
  return md;
}

}  // namespace trg::cli
