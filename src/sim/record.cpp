// trg sim's run record: writer and reader (record.hpp).
#include "sim/record.hpp"

#include <fmt/core.h>

#include <algorithm>
#include <charconv>
#include <climits>
#include <cmath>
#include <filesystem>
#include <initializer_list>
#include <limits>
#include <optional>
#include <type_traits>

#include "json_text.hpp"
#include "trg/atomic_file.hpp"

namespace trg::sim {

using nlohmann::json;

namespace {

constexpr int kMaxJsonDepth = 8;  // the record nests 5 deep (run.walls[k].from)
constexpr std::size_t kColumns = 10;

json xy_json(Point2 p) { return json::array({p.x, p.y}); }

/// The enumerator whose to_string is `name`, among first..last.
template <class E>
std::optional<E> enum_named(std::string_view name, E first, E last) {
  for (int k = static_cast<int>(first); k <= static_cast<int>(last); ++k)
    if (name == to_string(static_cast<E>(k))) return static_cast<E>(k);
  return std::nullopt;
}

template <class E>
std::string names_of(E first, E last) {
  std::string out;
  for (int k = static_cast<int>(first); k <= static_cast<int>(last); ++k)
    out += fmt::format("{}'{}'", out.empty() ? "" : ", ", to_string(static_cast<E>(k)));
  return out;
}

/// A JSON whole number `v` within T's range.
template <class T>
bool fits(const json& v) {
  if (v.is_number_unsigned()) return v.get<std::uint64_t>() <= static_cast<std::uint64_t>(std::numeric_limits<T>::max());
  const std::int64_t s = v.get<std::int64_t>();
  if (s < 0) return std::is_signed_v<T> && s >= static_cast<std::int64_t>(std::numeric_limits<T>::min());
  return static_cast<std::uint64_t>(s) <= static_cast<std::uint64_t>(std::numeric_limits<T>::max());
}

/// At most 40 bytes of untrusted text for a message.
std::string quote(std::string_view s) {
  std::string q(s.substr(0, 40));
  if (s.size() > 40) q += "...";
  return "'" + q + "'";
}

/// Reads the fields of run.json; every error names the file and the field.
class Fields {
 public:
  Fields(std::string file, const SimRecordLimits& lim) : file_(std::move(file)), lim_(lim) {}

  [[noreturn]] void fail(const std::string& field, const std::string& why) const {
    throw SimRecordError(fmt::format("sim run: {}: field '{}' {}", file_, field, why));
  }
  static std::string path(const std::string& parent, const std::string& key) {
    return parent.empty() ? key : parent + "." + key;
  }
  /// The object at `where` holds exactly `keys` (those in `optional` may be missing).
  void exactly(const json& obj, const std::string& where, std::initializer_list<const char*> keys,
               std::initializer_list<const char*> optional = {}) const {
    if (!obj.is_object()) fail(where.empty() ? "(top level)" : where, "must be a JSON object");
    for (auto it = obj.begin(); it != obj.end(); ++it) {
      const auto known = [&](std::initializer_list<const char*> l) {
        return std::any_of(l.begin(), l.end(), [&](const char* k) { return it.key() == k; });
      };
      if (!known(keys) && !known(optional)) fail(path(where, it.key().substr(0, 40)), "is not a field of a trg sim record");
    }
    for (const char* k : keys)
      if (!obj.contains(k)) fail(path(where, k), "is missing (is it a trg sim run.json?)");
  }
  const json& at(const json& obj, const std::string& where, const char* key) const {
    if (!obj.contains(key)) fail(path(where, key), "is missing (is it a trg sim run.json?)");
    return obj[key];
  }
  double number(const json& v, const std::string& field) const {
    if (!v.is_number()) fail(field, "must be a number");
    const double x = v.get<double>();
    if (!std::isfinite(x)) fail(field, "is not a finite number");
    return x;
  }
  double number(const json& obj, const std::string& where, const char* key) const { return number(at(obj, where, key), path(where, key)); }
  long long integer(const json& obj, const std::string& where, const char* key, long long lo, long long hi) const {
    const json& v = at(obj, where, key);
    const std::string f = path(where, key);
    if (!v.is_number_integer()) fail(f, "must be a whole number");
    if (!fits<long long>(v) || v.get<long long>() < lo || v.get<long long>() > hi) fail(f, fmt::format("must be in [{}, {}]", lo, hi));
    return v.get<long long>();
  }
  int count(const json& obj, const std::string& where, const char* key) const {
    return static_cast<int>(integer(obj, where, key, 0, INT_MAX));
  }
  bool boolean(const json& obj, const std::string& where, const char* key) const {
    const json& v = at(obj, where, key);
    if (!v.is_boolean()) fail(path(where, key), "must be true or false");
    return v.get<bool>();
  }
  std::string string(const json& v, const std::string& field) const {
    if (!v.is_string()) fail(field, "must be a string");
    const std::string& s = v.get_ref<const std::string&>();
    if (s.size() > lim_.max_string_bytes) fail(field, fmt::format("has {} bytes, more than the {} allowed", s.size(), lim_.max_string_bytes));
    return s;
  }
  std::string string(const json& obj, const std::string& where, const char* key) const {
    return string(at(obj, where, key), path(where, key));
  }
  const json& array(const json& v, const std::string& field, std::size_t max) const {
    if (!v.is_array()) fail(field, "must be an array");
    if (v.size() > max) fail(field, fmt::format("has {} entries, more than the {} allowed", v.size(), max));
    return v;
  }
  Point2 xy(const json& v, const std::string& field) const {
    if (!v.is_array() || v.size() != 2) fail(field, "must be [x, y] (two numbers)");
    return {number(v[0], field + "[0]"), number(v[1], field + "[1]")};
  }
  Point2 xy(const json& obj, const std::string& where, const char* key) const { return xy(at(obj, where, key), path(where, key)); }

 private:
  std::string file_;
  const SimRecordLimits& lim_;
};

/// Parses trajectory.csv: the header kTrajectoryHeader, then 1..max_rows rows of ten finite
/// numbers (std::from_chars: no locale, nothing around the number); nodes, edges and frontier
/// whole and not negative.
std::vector<SimSample> parse_trajectory(std::string_view text, const std::string& file, const SimRecordLimits& lim) {
  static const char* names[kColumns] = {"t", "x", "y", "z", "heading", "nodes", "edges", "frontier", "update_ms", "plan_ms"};
  std::vector<SimSample> out;
  std::size_t line_no = 0, pos = 0;
  const auto fail = [&](const std::string& why) {
    throw SimRecordError(fmt::format("sim run: {} line {}{}", file, line_no, why));
  };
  while (pos < text.size()) {
    const std::size_t nl = text.find('\n', pos);
    std::string_view line = text.substr(pos, nl == std::string_view::npos ? std::string_view::npos : nl - pos);
    pos = nl == std::string_view::npos ? text.size() : nl + 1;
    ++line_no;
    if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
    if (line_no == 1) {
      if (line != kTrajectoryHeader)
        fail(fmt::format(": the header must be {} (is it a trg sim trajectory?), got {}", kTrajectoryHeader, quote(line)));
      continue;
    }
    if (line.empty()) fail(": empty line");
    if (out.size() == lim.max_rows) fail(fmt::format(": more than the {} rows allowed", lim.max_rows));
    double v[kColumns];
    std::size_t k = 0, start = 0;
    for (;; ++k) {
      const std::size_t comma = line.find(',', start);
      const std::string_view f = line.substr(start, comma == std::string_view::npos ? std::string_view::npos : comma - start);
      if (k == kColumns) fail(fmt::format(": more than the {} columns of the header", kColumns));
      const auto [end, ec] = std::from_chars(f.data(), f.data() + f.size(), v[k]);
      if (f.empty() || ec != std::errc() || end != f.data() + f.size() || !std::isfinite(v[k]))
        fail(fmt::format(", column {}: {} is not a finite number", names[k], quote(f)));
      if (k >= 5 && k <= 7 && (v[k] < 0 || v[k] > INT_MAX || v[k] != std::floor(v[k])))
        fail(fmt::format(", column {}: {} is not a count (a whole number, not negative)", names[k], quote(f)));
      if (comma == std::string_view::npos) break;
      start = comma + 1;
    }
    if (k + 1 != kColumns) fail(fmt::format(": {} values, the header has {} columns", k + 1, kColumns));
    SimSample s;
    s.t = v[0];
    s.pose = {v[1], v[2], v[3]};
    s.heading = v[4];
    s.nodes = static_cast<int>(v[5]);
    s.edges = static_cast<int>(v[6]);
    s.frontier = static_cast<int>(v[7]);
    s.update_ms = v[8];
    s.plan_ms = v[9];
    if (!out.empty() && s.t < out.back().t) fail(", column t: the time goes back");
    out.push_back(s);
  }
  if (line_no == 0) throw SimRecordError("sim run: " + file + " is empty (is it a trg sim trajectory?)");
  if (out.empty()) throw SimRecordError("sim run: " + file + " has a header but no rows");
  return out;
}

}  // namespace

SimRecord make_sim_record(const SimResult& r, const SimOptions& options, const Params& params, std::string map,
                          std::string prior, std::vector<SimWall> walls, double wall_clock_s) {
  SimRecord rec;
  rec.outcome = r.outcome;
  rec.reached = r.reached;
  rec.duration_s = r.duration;
  rec.distance_m = r.distance_driven;
  rec.straight_line_m = std::hypot(options.goal.x - options.start.x, options.goal.y - options.start.y);
  rec.replans = r.replans;
  for (const SimEvent& e : r.events) {
    if (e.kind == SimEventKind::Replan && e.reason) ++rec.replans_by_reason[*e.reason];
    rec.subgoals += e.kind == SimEventKind::Subgoal;
  }
  rec.timing = r.timing;
  rec.wall_clock_s = wall_clock_s;
  rec.map = std::move(map);
  rec.prior = std::move(prior);
  rec.walls = std::move(walls);
  rec.options = options;
  rec.options.zones = ZoneMask();
  rec.params = params;
  rec.events = r.events;
  rec.last_path = r.last_path;
  rec.trajectory = r.trajectory;
  return rec;
}

json sim_record_json(const SimRecord& rec) {
  json j;
  j["outcome"] = to_string(rec.outcome);
  j["reached"] = rec.reached;
  j["duration_s"] = rec.duration_s;
  j["distance_m"] = rec.distance_m;
  j["straight_line_m"] = rec.straight_line_m;
  j["replans"] = rec.replans;
  json by_reason = json::object();
  for (const auto& [reason, n] : rec.replans_by_reason) by_reason[to_string(reason)] = n;
  j["replans_by_reason"] = std::move(by_reason);
  j["subgoals"] = rec.subgoals;
  j["timing_ms"] = {{"updates", rec.timing.updates},
                    {"update_mean", rec.timing.update_ms_mean},
                    {"update_max", rec.timing.update_ms_max},
                    {"plans", rec.timing.plans},
                    {"plan_mean", rec.timing.plan_ms_mean},
                    {"plan_max", rec.timing.plan_ms_max},
                    {"simulation_wall_clock_s", rec.wall_clock_s}};
  const SimGraphCounts& g = rec.graph;
  j["graph"] = {{"nodes", g.nodes}, {"valid", g.valid}, {"frontier", g.frontier}, {"invalid", g.invalid}, {"edges", g.edges}};
  json walls = json::array();
  for (const SimWall& w : rec.walls) walls.push_back({{"from", xy_json(w.a)}, {"to", xy_json(w.b)}, {"height", w.height}});
  const SimOptions& o = rec.options;
  j["run"] = {{"map", rec.map},
              {"prior", rec.prior},
              {"walls", std::move(walls)},
              {"start", xy_json(o.start)},
              {"start_heading_rad", o.start_heading},
              {"goal", xy_json(o.goal)},
              {"sensor_radius", o.sensor_radius},
              {"circular_sensor", o.circular_sensor},
              {"speed", o.speed},
              {"lookahead", o.lookahead},
              {"max_cut", o.max_cut},
              {"max_turn_rate", o.max_turn_rate},
              {"dt", o.dt},
              {"update_period", o.update_period},
              {"plan_period", o.plan_period},
              {"time_limit", o.time_limit},
              {"no_path_timeout", o.no_path_timeout},
              {"stuck_timeout", o.stuck_timeout},
              {"stuck_distance", o.stuck_distance}};
  json params = json::object();
  for_each_param(rec.params, [&](const char* name, const auto& value) { params[name] = value; });
  j["params"] = std::move(params);
  json events = json::array();
  for (const SimEvent& e : rec.events) {
    json ej = {{"t", e.t}, {"kind", to_string(e.kind)}, {"detail", e.detail}, {"where", xy_json(e.where)}};
    if (e.kind == SimEventKind::Replan && e.reason) ej["reason"] = to_string(*e.reason);
    if (e.kind == SimEventKind::Subgoal) {
      ej["node"] = e.node;
      ej["was_frontier"] = e.was_frontier;
    }
    events.push_back(std::move(ej));
  }
  j["events"] = std::move(events);
  json last = json::array();
  for (const Point3& p : rec.last_path) last.push_back({p.x, p.y, p.z});
  j["last_path"] = std::move(last);
  return j;
}

json sim_trajectory_json(const SimRecord& rec) {
  json rows = json::array();
  for (const SimSample& s : rec.trajectory)
    rows.push_back({{"t", s.t}, {"x", s.pose.x}, {"y", s.pose.y}, {"z", s.pose.z}, {"heading", s.heading}, {"nodes", s.nodes},
                    {"edges", s.edges}, {"frontier", s.frontier}, {"update_ms", s.update_ms}, {"plan_ms", s.plan_ms}});
  return rows;
}

std::string sim_trajectory_csv(const SimRecord& rec) {
  std::string out = std::string(kTrajectoryHeader) + "\n";
  for (const SimSample& s : rec.trajectory)
    out += fmt::format("{:.2f},{:.4f},{:.4f},{:.4f},{:.5f},{},{},{},{:.3f},{:.3f}\n", s.t, s.pose.x, s.pose.y, s.pose.z,
                       s.heading, s.nodes, s.edges, s.frontier, s.update_ms, s.plan_ms);
  return out;
}

void write_sim_record(const std::string& dir, const SimRecord& rec) {
  namespace fs = std::filesystem;
  const std::string csv = (fs::path(dir) / "trajectory.csv").string(), run = (fs::path(dir) / "run.json").string();
  io::write_file_atomically(csv, [&](std::ostream& f) { f << sim_trajectory_csv(rec); });
  io::write_file_atomically(run, [&](std::ostream& f) { f << json_text(sim_record_json(rec), 1) << "\n"; });
}

SimRecord parse_sim_record(std::string_view run_json, std::string_view trajectory_csv, const std::string& where,
                           const SimRecordLimits& lim) {
  namespace fs = std::filesystem;
  const std::string run_file = (fs::path(where) / "run.json").string(), csv_file = (fs::path(where) / "trajectory.csv").string();
  if (run_json.size() > lim.max_run_bytes)
    throw SimRecordError(fmt::format("sim run: {} is {} bytes, more than the {} allowed", run_file, run_json.size(), lim.max_run_bytes));
  if (trajectory_csv.size() > lim.max_csv_bytes)
    throw SimRecordError(
        fmt::format("sim run: {} is {} bytes, more than the {} allowed", csv_file, trajectory_csv.size(), lim.max_csv_bytes));
  json j;
  {
    struct TooDeep {};
    const json::parser_callback_t depth = [](int d, json::parse_event_t event, json&) {
      if ((event == json::parse_event_t::array_start || event == json::parse_event_t::object_start) && d >= kMaxJsonDepth)
        throw TooDeep{};
      return true;
    };
    try {
      j = json::parse(run_json.begin(), run_json.end(), depth);
    } catch (const TooDeep&) {
      throw SimRecordError(fmt::format("sim run: {}: arrays and objects nest deeper than a trg sim record's {} levels", run_file,
                                       kMaxJsonDepth));
    } catch (const json::exception& e) {
      std::string what = e.what();
      const std::size_t close = what.find("] ");
      if (what.rfind("[json.exception.", 0) == 0 && close != std::string::npos) what = what.substr(close + 2);
      throw SimRecordError(fmt::format("sim run: {}: not valid JSON: {}", run_file, what.substr(0, 160)));
    }
  }
  const Fields f(run_file, lim);
  f.exactly(j, "",
            {"outcome", "reached", "duration_s", "distance_m", "straight_line_m", "replans", "replans_by_reason", "subgoals",
             "timing_ms", "graph", "run", "params", "events", "last_path"});
  SimRecord rec;
  {
    const std::string name = f.string(j["outcome"], "outcome");
    const auto o = enum_named(name, SimOutcome::None, SimOutcome::Stuck);
    if (!o) f.fail("outcome", fmt::format("{} is not an outcome ({})", quote(name), names_of(SimOutcome::GoalReached, SimOutcome::Stuck)));
    rec.outcome = *o;
  }
  rec.reached = f.boolean(j, "", "reached");
  rec.duration_s = f.number(j, "", "duration_s");
  rec.distance_m = f.number(j, "", "distance_m");
  rec.straight_line_m = f.number(j, "", "straight_line_m");
  rec.replans = f.count(j, "", "replans");
  {
    const json& by = j["replans_by_reason"];
    if (!by.is_object()) f.fail("replans_by_reason", "must be a JSON object");
    for (auto it = by.begin(); it != by.end(); ++it) {
      const auto r = enum_named(it.key(), ReplanReason::NewGoal, ReplanReason::NoPath);
      const std::string field = "replans_by_reason." + it.key().substr(0, 40);
      if (!r) f.fail(field, fmt::format("is not a replan reason ({})", names_of(ReplanReason::NewGoal, ReplanReason::NoPath)));
      rec.replans_by_reason[*r] = f.count(by, "replans_by_reason", it.key().c_str());
    }
  }
  rec.subgoals = f.count(j, "", "subgoals");
  {
    const json& t = j["timing_ms"];
    f.exactly(t, "timing_ms", {"updates", "update_mean", "update_max", "plans", "plan_mean", "plan_max", "simulation_wall_clock_s"});
    rec.timing.updates = f.count(t, "timing_ms", "updates");
    rec.timing.update_ms_mean = f.number(t, "timing_ms", "update_mean");
    rec.timing.update_ms_max = f.number(t, "timing_ms", "update_max");
    rec.timing.plans = f.count(t, "timing_ms", "plans");
    rec.timing.plan_ms_mean = f.number(t, "timing_ms", "plan_mean");
    rec.timing.plan_ms_max = f.number(t, "timing_ms", "plan_max");
    rec.wall_clock_s = f.number(t, "timing_ms", "simulation_wall_clock_s");
  }
  {
    const json& g = j["graph"];
    f.exactly(g, "graph", {"nodes", "valid", "frontier", "invalid", "edges"});
    rec.graph = {f.count(g, "graph", "nodes"), f.count(g, "graph", "valid"), f.count(g, "graph", "frontier"),
                 f.count(g, "graph", "invalid"), f.count(g, "graph", "edges")};
  }
  {
    const json& r = j["run"];
    f.exactly(r, "run",
              {"map", "prior", "walls", "start", "start_heading_rad", "goal", "sensor_radius", "circular_sensor", "speed",
               "lookahead", "max_cut", "max_turn_rate", "dt", "update_period", "plan_period", "time_limit", "no_path_timeout",
               "stuck_timeout", "stuck_distance"});
    rec.map = f.string(r, "run", "map");
    rec.prior = f.string(r, "run", "prior");
    const json& walls = f.array(r["walls"], "run.walls", lim.max_walls);
    for (std::size_t k = 0; k < walls.size(); ++k) {
      const std::string w = fmt::format("run.walls[{}]", k);
      f.exactly(walls[k], w, {"from", "to", "height"});
      rec.walls.push_back({f.xy(walls[k], w, "from"), f.xy(walls[k], w, "to"), f.number(walls[k], w, "height")});
    }
    SimOptions& o = rec.options;
    o.start = f.xy(r, "run", "start");
    o.start_heading = f.number(r, "run", "start_heading_rad");
    o.goal = f.xy(r, "run", "goal");
    o.sensor_radius = f.number(r, "run", "sensor_radius");
    o.circular_sensor = f.boolean(r, "run", "circular_sensor");
    o.speed = f.number(r, "run", "speed");
    o.lookahead = f.number(r, "run", "lookahead");
    o.max_cut = f.number(r, "run", "max_cut");
    o.max_turn_rate = f.number(r, "run", "max_turn_rate");
    o.dt = f.number(r, "run", "dt");
    o.update_period = f.number(r, "run", "update_period");
    o.plan_period = f.number(r, "run", "plan_period");
    o.time_limit = f.number(r, "run", "time_limit");
    o.no_path_timeout = f.number(r, "run", "no_path_timeout");
    o.stuck_timeout = f.number(r, "run", "stuck_timeout");
    o.stuck_distance = f.number(r, "run", "stuck_distance");
  }
  {
    const json& p = j["params"];
    if (!p.is_object()) f.fail("params", "must be a JSON object");
    std::size_t known = 0;
    for_each_param(rec.params, [&](const char* name, auto& value) {
      using T = std::decay_t<decltype(value)>;
      const std::string field = std::string("params.") + name;
      ++known;
      if (!p.contains(name)) f.fail(field, "is missing (is it a trg sim run.json?)");
      const json& v = p[name];
      if constexpr (std::is_same_v<T, bool>) {
        if (!v.is_boolean()) f.fail(field, "must be true or false");
        value = v.get<bool>();
      } else if constexpr (std::is_integral_v<T>) {
        if (!v.is_number_integer()) f.fail(field, "must be a whole number");
        if (!fits<T>(v))
          f.fail(field, fmt::format("must be in [{}, {}]", std::numeric_limits<T>::min(), std::numeric_limits<T>::max()));
        value = v.get<T>();
      } else {
        value = static_cast<T>(f.number(v, field));
      }
    });
    if (p.size() != known) {
      for (auto it = p.begin(); it != p.end(); ++it) {
        bool is_param = false;
        for_each_param(rec.params, [&](const char* name, const auto&) { is_param |= it.key() == name; });
        if (!is_param) f.fail("params." + it.key().substr(0, 40), "is not a parameter of trg::Params");
      }
    }
  }
  {
    const json& events = f.array(j["events"], "events", lim.max_events);
    rec.events.reserve(events.size());
    for (std::size_t k = 0; k < events.size(); ++k) {
      const std::string w = fmt::format("events[{}]", k);
      const json& e = events[k];
      if (!e.is_object()) f.fail(w, "must be a JSON object");
      SimEvent ev;
      ev.t = f.number(e, w, "t");
      const std::string kind = f.string(e, w, "kind");
      const auto kk = enum_named(kind, SimEventKind::Replan, SimEventKind::Zones);
      if (!kk) f.fail(w + ".kind", fmt::format("{} is not an event kind ({})", quote(kind), names_of(SimEventKind::Replan, SimEventKind::Zones)));
      ev.kind = *kk;
      if (ev.kind == SimEventKind::Subgoal)
        f.exactly(e, w, {"t", "kind", "detail", "where", "node", "was_frontier"});
      else if (ev.kind == SimEventKind::Replan)
        f.exactly(e, w, {"t", "kind", "detail", "where"}, {"reason"});
      else
        f.exactly(e, w, {"t", "kind", "detail", "where"});
      ev.detail = f.string(e, w, "detail");
      ev.where = f.xy(e, w, "where");
      if (e.contains("reason")) {
        const std::string name = f.string(e, w, "reason");
        ev.reason = enum_named(name, ReplanReason::NewGoal, ReplanReason::NoPath);
        if (!ev.reason)
          f.fail(w + ".reason", fmt::format("{} is not a replan reason ({})", quote(name), names_of(ReplanReason::NewGoal, ReplanReason::NoPath)));
      }
      if (ev.kind == SimEventKind::Subgoal) {
        ev.node = static_cast<int>(f.integer(e, w, "node", -1, INT_MAX));
        ev.was_frontier = f.boolean(e, w, "was_frontier");
      }
      rec.events.push_back(std::move(ev));
    }
  }
  {
    const json& path = f.array(j["last_path"], "last_path", lim.max_path_points);
    rec.last_path.reserve(path.size());
    for (std::size_t k = 0; k < path.size(); ++k) {
      const std::string w = fmt::format("last_path[{}]", k);
      if (!path[k].is_array() || path[k].size() != 3) f.fail(w, "must be [x, y, z] (three numbers)");
      rec.last_path.push_back({f.number(path[k][0], w + "[0]"), f.number(path[k][1], w + "[1]"), f.number(path[k][2], w + "[2]")});
    }
  }
  rec.trajectory = parse_trajectory(trajectory_csv, csv_file, lim);
  return rec;
}

}  // namespace trg::sim
