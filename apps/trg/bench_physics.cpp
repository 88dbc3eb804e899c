// `trg bench paper --traversal physics`: the found paths travelled in MuJoCo on a thread pool.
#include "bench_physics.hpp"
#include "progress.hpp"

#include <fmt/core.h>
#include <fmt/format.h>

#include <CLI/CLI.hpp>
#include <chrono>
#include <cmath>
#include <map>
#include <mutex>
#include <set>

#include "physics/parallel.hpp"
#include "physics/validate.hpp"
#include "traverse.hpp"
#include "trg/atomic_file.hpp"
#include "json_text.hpp"

namespace trg::cli {

namespace {
constexpr double kRad2Deg = 180.0 / 3.14159265358979323846;
using Clock = std::chrono::steady_clock;

std::string num(double v, int digits) { return std::isfinite(v) ? fmt::format("{:.{}f}", v, digits) : "—"; }
}  // namespace

void apply_bench_robot(std::string& config, const std::string& traversal, const std::string& robot) {
  if (traversal == "physics" && robot.empty())
    throw CLI::ValidationError("--robot", "--traversal physics needs the robot to travel with (rover, quadruped or an MJCF file)");
  if (robot.empty() || !config.empty()) return;
  const physics::RobotSpec spec = physics::load_robot(robot);
  const std::string profile = physics::robot_profile(spec.name);
  if (profile.empty()) fmt::print(stderr, "warning: robot '{}' has no planner profile (config/robots/{}.yaml): default parameters\n", robot, spec.name);
  else fmt::print("profile   {} (the planner parameters of robot {})\n", profile, spec.name);
  config = profile;
}

PhysicsBench travel_physics(const ElevationMap& map, std::vector<eval::RunRecord>& records, const std::string& robot,
                            std::uint64_t seed, int threads) {
  PhysicsBench b;
  const physics::RobotSpec spec = physics::load_robot(robot);
  b.robot = spec.name;
  b.envelope = load_envelope(robot, &b.envelope_stale);
  const physics::World world(map, spec);
  b.unknown_cells = world.terrain().unknown_cells;
  b.runs.resize(records.size());
  std::vector<int> jobs;
  for (std::size_t i = 0; i < records.size(); ++i)
    if (records[i].metrics.found && records[i].smoothed.size() >= 2) jobs.push_back(static_cast<int>(i));
  b.threads = physics::thread_count(threads, static_cast<int>(jobs.size()));
  Progress progress("physics");  // on a terminal one line rewritten, in a log a line every 10 s
  std::mutex mu;
  int done = 0;
  const auto t0 = Clock::now();
  physics::parallel_for(static_cast<int>(jobs.size()), b.threads, [&](int j) {
    const int i = jobs[j];
    const eval::RunRecord& rec = records[i];
    PhysicsRun& run = b.runs[i];
    run.kinematic_success = rec.metrics.trav_success;
    run.kinematic_failure = rec.metrics.trav_failure;
    physics::TraverseOptions o;
    o.seed = travel_seed(seed, rec.scenario.id);
    o.sample_period = 0;
    const double c0 = physics::thread_cpu_seconds();
    try {
      run.r = physics::traverse(world, rec.smoothed, o);
      run.travelled = true;
    } catch (const std::invalid_argument& e) {
      run.r.detail = std::string("not travelled: ") + e.what();
    }
    run.cpu_s = physics::thread_cpu_seconds() - c0;
    std::lock_guard<std::mutex> lock(mu);
    ++done;
    progress.update(static_cast<double>(done) / jobs.size(), fmt::format("{}/{} travels on {} threads", done, jobs.size(), b.threads));
  });
  progress.finish();
  b.wall_s = std::chrono::duration<double>(Clock::now() - t0).count();
  for (std::size_t i = 0; i < records.size(); ++i) {
    const PhysicsRun& run = b.runs[i];
    eval::RunMetrics& m = records[i].metrics;
    if (!m.found) continue;
    b.cpu_s += run.cpu_s;
    b.sim_s += run.r.time + run.r.settle_time;
    m.trav_success = run.travelled && run.r.outcome == physics::Outcome::Reached;
    m.trav_T = m.trav_success ? run.r.T : 0.0;
    m.trav_failure = m.trav_success ? "" : run.travelled ? physics::to_string(run.r.outcome) : "not travelled";
  }
  return b;
}

std::uint64_t travel_seed(std::uint64_t seed, int scenario_id) {
  return seed * 0x9E3779B97F4A7C15ull + static_cast<std::uint64_t>(scenario_id);
}

int write_failed_paths(const std::string& file, const std::vector<eval::RunRecord>& records, const PhysicsBench& b,
                       std::uint64_t seed) {
  nlohmann::json all = nlohmann::json::array();
  for (std::size_t i = 0; i < records.size(); ++i) {
    const auto& rec = records[i];
    const PhysicsRun& run = b.runs[i];
    if (!run.travelled || run.r.outcome == physics::Outcome::Reached) continue;
    nlohmann::json pts = nlohmann::json::array();
    for (const Point3& p : rec.smoothed) pts.push_back({p.x, p.y, p.z});  // full precision: an exact replay
    all.push_back({{"scenario", rec.scenario.id},
                   {"sequence", rec.scenario.sequence},
                   {"method", rec.method},
                   {"robot", b.robot},
                   {"outcome", physics::to_string(run.r.outcome)},
                   {"detail", run.r.detail},
                   {"seed", travel_seed(seed, rec.scenario.id)},
                   {"friction", run.r.friction},
                   {"time_s", run.r.time},
                   {"smoothed", std::move(pts)}});
  }
  io::write_file_atomically(file, [&](std::ostream& f) { f << trg::json_text(all) << "\n"; });
  return static_cast<int>(all.size());
}

void write_physics_runs(const std::string& file, const std::vector<eval::RunRecord>& records, const PhysicsBench& b) {
  io::write_file_atomically(file, [&](std::ostream& csv) {
    csv << "scenario,sequence,method,found,outcome,detail,friction,time_s,L_path_m,L_trav_m,T,T_stop,progress_m,goal_distance_m,"
           "cross_track_mean_m,cross_track_max_m,slip_m,peak_roll_deg,peak_pitch_deg,peak_tilt_deg,energy_J,cost_of_transport,"
           "body_contact_s,unknown_contact_s,kinematic_success,kinematic_failure,cpu_s\n";
    for (std::size_t i = 0; i < records.size(); ++i) {
      const auto& rec = records[i];
      const PhysicsRun& run = b.runs[i];
      const physics::TraverseResult& r = run.r;
      std::string detail = r.detail;
      for (char& c : detail)
        if (c == ',' || c == '"' || c == '\n') c = ';';
      csv << fmt::format("{},{},{},{},{},{},{:.4f},{:.2f},{:.3f},{:.3f},{:.4f},{:.4f},{:.3f},{:.3f},{:.4f},{:.4f},{:.3f},{:.2f},{:.2f},{:.2f},"
                         "{:.1f},{:.4f},{:.2f},{:.2f},{},{},{:.3f}\n",
                         rec.scenario.id, rec.scenario.sequence, rec.method, rec.metrics.found ? 1 : 0,
                         !rec.metrics.found ? "no path" : run.travelled ? physics::to_string(r.outcome) : "not travelled", detail,
                         r.friction, r.time, r.path_length, r.travelled, r.T, r.T_stop, r.progress, r.goal_distance, r.cross_track_mean,
                         r.cross_track_max, r.slip, r.peak_roll * kRad2Deg, r.peak_pitch * kRad2Deg, r.peak_tilt * kRad2Deg,
                         r.energy, r.cot, r.body_contact_time, r.filled_contact_time, run.kinematic_success ? 1 : 0,
                         run.kinematic_failure, run.cpu_s);
    }
  });
}

std::string traversal_note(const PhysicsBench* b) {
  if (!b)
    return "The travel numbers (S_trav, T) come from our **kinematic traversal screen** (a rigid quadruped footprint "
           "on the elevation map with the planners' own radii and h_max, pure-pursuit control; docs/traversal.md): a "
           "fast screen, comparable between the methods here but not with the paper's values. `--traversal physics "
           "--robot ROBOT` travels every path in MuJoCo instead (docs/physics.md).\n\n";
  return fmt::format(
      "The travel numbers (S_trav, T) come from **physics** (MuJoCo 2.2.2, docs/physics.md): the robot `{}` follows every "
      "method's smoothed path with pure pursuit and its own controller on the map as a height field; a travel succeeds "
      "when the trunk ends within 0.3 m of the goal without falling (trunk or fall-body contact, tilt over 60 deg), "
      "leaving the map, being stuck for 10 s or running out of time. Nothing of the planners' rules (risk, h_max, "
      "radii) is used. The sliding friction of each scenario is drawn from 0.5-1.0 (seeded), the same for every method. "
      "T = max(0, (L_trav - L_path) / L_trav) from the trunk's track. The kinematic screen's verdicts are kept in "
      "physics_runs.csv for comparison.\n\n",
      b->robot);
}

std::string envelope_line(const PhysicsBench* b) {
  if (!b) return "";
  std::string s = fmt::format("\n*Robot `{}`*: ", b->robot);
  if (b->envelope.is_null())
    return s + "no validated envelope stored (run `trg bench envelope --robot " + b->robot + " --save`); these travel "
               "numbers are not backed by a validation.\n";
  s += "validated envelope " + b->envelope.value("summary", std::string("?"));
  const auto& f = b->envelope.value("flat", nlohmann::json::object());
  s += fmt::format("; flat 20 m tracking {}/{} reached", f.value("reached", 0), f.value("runs", 0));
  if (b->envelope_stale) s += " (**stale**: the robot file changed since it was measured)";
  return s + " (table: physics section below; docs/physics.md).\n";
}

std::string physics_section(const std::vector<eval::RunRecord>& records, const PhysicsBench& b,
                            const std::vector<std::string>& methods) {
  std::string md = "\n## Physics traversal: robot `" + b.robot + "`\n\n### Validation envelope\n\n";
  md += envelope_markdown(b.envelope);
  if (b.envelope_stale) md += "\n**Stale:** the robot file changed since this envelope was measured.\n";
  md += "\nTravel results are meaningful inside this envelope only.\n";
  struct Agg {
    std::map<std::string, int> outcomes;
    int travelled = 0, kin_agree = 0, reached = 0;
    double T_stop = 0, slip_per_m = 0, energy = 0, cot = 0, roll = 0, pitch = 0, body = 0, unknown = 0;
  };
  std::map<std::string, Agg> agg;
  std::set<std::string> kinds;
  for (std::size_t i = 0; i < records.size(); ++i) {
    const auto& rec = records[i];
    const PhysicsRun& run = b.runs[i];
    Agg& a = agg[rec.method];
    const std::string kind = !rec.metrics.found ? "no path" : run.travelled ? physics::to_string(run.r.outcome) : "not travelled";
    ++a.outcomes[kind];
    kinds.insert(kind);
    if (!run.travelled) continue;
    ++a.travelled;
    const bool ok = run.r.outcome == physics::Outcome::Reached;
    if (ok == run.kinematic_success) ++a.kin_agree;
    if (ok) {
      ++a.reached;
      a.T_stop += run.r.T_stop;
    }
    a.slip_per_m += run.r.travelled > 0 ? run.r.slip / run.r.travelled : 0.0;
    a.energy += run.r.energy;
    a.cot += run.r.cot;
    a.roll += run.r.peak_roll * kRad2Deg;
    a.pitch += run.r.peak_pitch * kRad2Deg;
    a.body += run.r.body_contact_time;
    a.unknown += run.r.filled_contact_time;
  }
  md += "\n### Outcomes per method (all sequences)\n\n| method |";
  for (const auto& k : kinds) md += " " + k + " |";
  md += " kinematic screen agrees [%] |\n|---|";
  for (std::size_t i = 0; i <= kinds.size(); ++i) md += "---|";
  md += "\n";
  for (const auto& m : methods) {
    Agg& a = agg[m];
    md += "| " + m + " |";
    for (const auto& k : kinds) md += fmt::format(" {} |", a.outcomes.count(k) ? a.outcomes[k] : 0);
    md += " " + num(a.travelled ? 100.0 * a.kin_agree / a.travelled : NAN, 1) + " |\n";
  }
  md += "\n### Physics metrics per method (means over the travelled paths)\n\n"
        "| method | travels | T_stop (reached) | slip [m per m] | energy [J] | cost of transport | peak roll [deg] | peak pitch [deg] | "
        "body contact [s] | on unknown cells [s] |\n|---|---|---|---|---|---|---|---|---|---|\n";
  for (const auto& m : methods) {
    const Agg& a = agg[m];
    const double n = a.travelled;
    md += fmt::format("| {} | {} | {} | {} | {} | {} | {} | {} | {} | {} |\n", m, a.travelled,
                      num(a.reached ? a.T_stop / a.reached : NAN, 4), num(a.slip_per_m / n, 3),
                      num(a.energy / n, 0), num(a.cot / n, 3), num(a.roll / n, 1), num(a.pitch / n, 1), num(a.body / n, 2),
                      num(a.unknown / n, 2));
  }
  md += "\nT_stop = max(0, (L_trav - L_stop) / L_trav) with L_stop the path's length up to the point nearest where the "
        "trunk stopped: the paper's T without the bias of the goal tolerance (L_path counts the last metres the robot "
        "need not drive, so T is 0 whenever the track is less than that much longer than the path).\n";
  std::set<int> scenarios;
  for (const auto& r : records) scenarios.insert(r.scenario.id);
  md += fmt::format("\n{} travels ({:.0f} s simulated) in {:.0f} s wall on {} threads: {:.1f} s per scenario, {:.1f}x real time "
                    "per run on one core (CPU time). {} unknown map cells were filled for physics (nearest known height).\n",
                    [&] {
                      int n = 0;
                      for (const auto& r : b.runs) n += r.travelled;
                      return n;
                    }(),
                    b.sim_s, b.wall_s, b.threads, scenarios.empty() ? 0.0 : b.wall_s / scenarios.size(),
                    b.cpu_s > 0 ? b.sim_s / b.cpu_s : 0.0, b.unknown_cells);
  md += envelope_line(&b);
  return md;
}

}  // namespace trg::cli
