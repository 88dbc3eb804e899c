// `trg bench paper`: the paper's experiments (Sec. IV-V) on one terrain: every method on the
// same Short / Medium / Long scenarios, CSV of every run, a Markdown report in the layout of the
// paper's tables, and pictures of the paths.
#include "bench_paper.hpp"
#include "progress.hpp"
#include "bench_physics.hpp"

#include <fmt/core.h>
#include <fmt/format.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <map>
#include <optional>

#include "eval/eval.hpp"
#include "trg/atomic_file.hpp"
#include "trg/io.hpp"
#include "trg/render.hpp"

namespace trg::cli {

namespace {
double median(std::vector<double> v) {
  if (v.empty()) return std::nan("");
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

double mean(const std::vector<double>& v) {
  if (v.empty()) return std::nan("");
  double s = 0;
  for (double x : v) s += x;
  return s / v.size();
}

std::string num(double v, int digits) { return std::isfinite(v) ? fmt::format("{:.{}f}", v, digits) : "—"; }


/// The terrain for the matplotlib figures: heights downsampled to at most 600 cells a side
/// (every k-th cell, NaN where unknown) as a NumPy .npy file (version 1.0: magic, a header
/// dict, float32 little-endian rows from north to south), and its extent in terrain.json. The
/// .npy header is written here: it is 3 lines, and no C++ NumPy writer is packaged in Debian.
void write_terrain_npy(const ElevationMap& map, const std::filesystem::path& dir) {
  const int stride = std::max(1, (std::max(map.rows(), map.cols()) + 599) / 600);
  const int rows = (map.rows() + stride - 1) / stride, cols = (map.cols() + stride - 1) / stride;
  std::string header = fmt::format("{{'descr': '<f4', 'fortran_order': False, 'shape': ({}, {}), }}", rows, cols);
  const std::size_t total = 10 + header.size() + 1;
  header.append((64 - total % 64) % 64, ' ');
  header.push_back('\n');
  io::AtomicFile npy((dir / "terrain.npy").string());
  const std::uint16_t hlen = static_cast<std::uint16_t>(header.size());
  npy.write("\x93NUMPY\x01\x00", 8);
  npy.write(&hlen, 2);
  npy.write(header);
  std::vector<float> row(cols);
  for (int r = 0; r < rows; ++r) {
    for (int c = 0; c < cols; ++c) row[c] = map.at(r * stride, c * stride);
    npy.write(row.data(), row.size() * sizeof(float));
  }
  npy.commit();
  io::write_file_atomically((dir / "terrain.json").string(), [&](std::ostream& js) {
    js << fmt::format("{{\"x_min\": {}, \"x_max\": {}, \"y_min\": {}, \"y_max\": {}, \"resolution\": {}, \"stride\": {}}}\n",
                      map.x_min(), map.x_max(), map.y_min(), map.y_max(), map.resolution(), stride);
  });
}
}  // namespace

int run_bench_paper(const ElevationMap& map, const std::string& map_name, const Params& params, const BenchPaperOptions& o) {
  namespace fs = std::filesystem;
  std::error_code ec;
  fs::create_directories(o.out, ec);
  if (ec) throw io::IoError("cannot create '" + o.out + "': " + ec.message());
  const std::vector<eval::Scenario> scenarios = eval::paper_scenarios(map, params, o.scenarios, params.seed);

  std::vector<std::unique_ptr<eval::Method>> methods;
  for (double g : {1.0, 3.0, 10.0}) methods.push_back(eval::make_trg(params, g));
  methods.push_back(eval::make_grid_astar(params));
  methods.push_back(eval::make_thybrid(params));
  // PRM* gets as many samples as the TRG has nodes (built from the same start)
  const BuildResult trg_graph = GraphBuilder(map, params).build(scenarios.front().start);
  if (auto prm = eval::make_prm_star(params, trg_graph.graph.node_count(), params.seed)) methods.push_back(std::move(prm));
  else fmt::print(stderr, "warning: this build has no OMPL: PRM* left out\n");

  std::vector<double> init_ms;
  Progress progress("bench paper");
  auto records = eval::run_all(map, params, methods, scenarios, &init_ms, [&](int done, int total) {
    progress.update(static_cast<double>(done) / total, fmt::format("{}/{} runs", done, total));
  });
  progress.finish();
  // physics: every found path travelled by the robot in MuJoCo (replaces the kinematic verdicts)
  std::optional<PhysicsBench> physics;
  if (o.traversal == "physics") physics = travel_physics(map, records, o.robot, params.seed, o.threads);
  const PhysicsBench* pb = physics ? &*physics : nullptr;
  std::vector<std::string> method_names;
  for (const auto& m : methods) method_names.push_back(m->name());

  // the problems, so that any other planner can be run on exactly these
  {
    io::AtomicFile sc_file((fs::path(o.out) / "scenarios.csv").string());
    std::ostream& sc = sc_file.stream();
    sc << "scenario,sequence,distance_m,start_x,start_y,start_heading_rad,goal_x,goal_y,goal_heading_rad\n";
    for (const auto& s : scenarios)
      sc << fmt::format("{},{},{:.1f},{:.4f},{:.4f},{:.4f},{:.4f},{:.4f},{:.4f}\n", s.id, s.sequence, s.distance, s.start.x,
                        s.start.y, s.start_heading, s.goal.x, s.goal.y, s.goal_heading);
    sc_file.commit();
  }
  // every run
  {
    io::AtomicFile csv_file((fs::path(o.out) / "runs.csv").string());
    std::ostream& csv = csv_file.stream();
    csv << "scenario,sequence,method,start_x,start_y,goal_x,goal_y,found,length_m,risk_W,infeasible_pieces,plan_ms,trav_success,trav_T,trav_failure\n";
    for (const auto& r : records)
      csv << fmt::format("{},{},{},{:.3f},{:.3f},{:.3f},{:.3f},{},{:.4f},{:.5f},{},{:.4f},{},{:.4f},{}\n", r.scenario.id,
                         r.scenario.sequence, r.method, r.scenario.start.x, r.scenario.start.y, r.scenario.goal.x,
                         r.scenario.goal.y, r.metrics.found ? 1 : 0, r.metrics.length, r.metrics.risk,
                         r.metrics.infeasible_pieces, r.metrics.plan_ms, r.metrics.trav_success ? 1 : 0,
                         r.metrics.trav_T, r.metrics.trav_failure);
    csv_file.commit();
  }

  if (pb) {
    write_physics_runs((fs::path(o.out) / "physics_runs.csv").string(), records, *pb);
    write_failed_paths((fs::path(o.out) / "failed_paths.json").string(), records, *pb, params.seed);
  }

  // aggregate per (sequence, method)
  struct Agg {
    int runs = 0, found = 0, travelled = 0;
    std::vector<double> length, risk, plan_ms, infeasible, trav_T;
    double s_trav() const { return runs ? 100.0 * travelled / runs : NAN; }
  };
  std::map<std::pair<std::string, std::string>, int> failures;  // (method, reason) -> runs
  std::map<std::pair<std::string, std::string>, Agg> agg;
  for (const auto& r : records) {
    Agg& a = agg[{r.scenario.sequence, r.method}];
    ++a.runs;
    a.plan_ms.push_back(r.metrics.plan_ms);
    if (!r.metrics.found) continue;
    ++a.found;
    a.length.push_back(r.metrics.length);
    a.risk.push_back(r.metrics.risk);
    a.infeasible.push_back(r.metrics.infeasible_pieces > 0 ? 1.0 : 0.0);
    if (r.metrics.trav_success) {
      ++a.travelled;
      a.trav_T.push_back(r.metrics.trav_T);
    } else {
      ++failures[{r.method, r.metrics.trav_failure}];
    }
  }
  const char* seqs[] = {"Short", "Medium", "Long"};
  io::AtomicFile md_file((fs::path(o.out) / "report.md").string());  // committed last: the report sums up the others
  std::ostream& md = md_file.stream();
  md << "# Paper experiments on " << map_name << "\n\n";
  md << fmt::format("{} scenarios per sequence (Short 10 m, Medium 20 m, Long 30 m straight-line distance), seed {}, "
                    "standable start and goal. Every method's path gets the same moving-average smoothing; L_path is "
                    "the smoothed path's length, W its normalised risk scored with the TRG edge risk (eq. 4) on pieces "
                    "of about r_exp = {} m, so all methods are on one scale. *Infeasible* is the share of found paths "
                    "with a piece that breaks the TRG edge conditions. S_trav is the share of all runs whose path "
                    "was found *and* travelled to its end; T = max(0, (L_trav - L_path) / L_trav) is the mean "
                    "over the successful travels.\n\n",
                    o.scenarios, params.seed, params.r_exp);
  md << traversal_note(pb);
  md << "T-Hybrid (Liu et al., IROS 2023) is our reimplementation after the authors' code, with their pitch, roll and "
        "slope limits; its choices are in docs/thybrid.md.\n\n";

  md << "## Table II: TRG safety strategies\n\n| sequence | strategy | L_path [m] | W | S_path [%] | S_trav [%] | T |\n|---|---|---|---|---|---|---|\n";
  for (const char* s : seqs)
    for (const auto& [label, name] : {std::pair{"Opti. (Gamma = 1)", "TRG (Gamma=1)"}, std::pair{"Cons. (Gamma = 10)", "TRG (Gamma=10)"},
                                      std::pair{"Bal. (Gamma = 3)", "TRG (Gamma=3)"}}) {
      const Agg& a = agg[{s, name}];
      md << fmt::format("| {} | {} | {} | {} | {} | {} | {} |\n", s, label, num(mean(a.length), 2), num(mean(a.risk), 3),
                        num(a.runs ? 100.0 * a.found / a.runs : NAN, 1), num(a.s_trav(), 1), num(mean(a.trav_T), 3));
    }

  md << envelope_line(pb);

  md << "\n## Table III: planning and initialisation time\n\n| method | init [ms] |";
  for (const char* s : seqs) md << " " << s << " median [ms] |";
  md << "\n|---|---|---|---|---|\n";
  for (std::size_t m = 0; m < methods.size(); ++m) {
    md << fmt::format("| {} | {} |", methods[m]->name(), num(init_ms[m], 1));
    for (const char* s : seqs) md << " " << num(median(agg[{s, methods[m]->name()}].plan_ms), 3) << " |";
    md << "\n";
  }

  md << "\n## Table IV and Fig. 8: every method per sequence\n\n| sequence | method | S_path [%] | S_trav [%] | L_path [m] | W | T | infeasible [%] |\n|---|---|---|---|---|---|---|---|\n";
  for (const char* s : seqs)
    for (const auto& m : methods) {
      const Agg& a = agg[{s, m->name()}];
      md << fmt::format("| {} | {} | {} | {} | {} | {} | {} | {} |\n", s, m->name(),
                        num(a.runs ? 100.0 * a.found / a.runs : NAN, 1), num(a.s_trav(), 1), num(mean(a.length), 2),
                        num(mean(a.risk), 3), num(mean(a.trav_T), 3), num(100.0 * mean(a.infeasible), 1));
    }

  md << envelope_line(pb);

  // why the travels failed (all sequences)
  md << "\n### Travel failures (all sequences)\n\n| method | reason | runs |\n|---|---|---|\n";
  for (const auto& m : methods)
    for (const auto& [key, n] : failures)
      if (key.first == m->name())
        md << fmt::format("| {} | {} | {} |\n", key.first, key.second.empty() ? "no path" : key.second, n);

  if (pb) md << physics_section(records, *pb, method_names);

  // Fig. 9: the methods' paths on the first five Long scenarios, drawn by scripts/plot_bench.py
  // (matplotlib) from paths_long.csv and the terrain as terrain.npy + terrain.json
  md << "\n## Fig. 9: paths on five Long scenarios\n\n![paths on five Long scenarios](fig9_paths.png)\n\n"
        "(smoothed paths; drawn by `scripts/plot_bench.py` with matplotlib from paths_long.csv)\n";
  int shown = 0;
  {
    io::AtomicFile pc_file((fs::path(o.out) / "paths_long.csv").string());
    std::ostream& pc = pc_file.stream();
    pc << "scenario,method,length_m,risk_W,k,x,y\n";
    for (const auto& sc : scenarios) {
      if (sc.sequence != "Long" || shown >= 5) continue;
      for (const auto& m : methods)
        for (const auto& r : records)
          if (r.scenario.id == sc.id && r.method == m->name() && r.metrics.found)
            for (std::size_t k = 0; k < r.smoothed.size(); ++k)
              pc << fmt::format("{},{},{:.3f},{:.4f},{},{:.3f},{:.3f}\n", sc.id, r.method, r.metrics.length, r.metrics.risk, k,
                                r.smoothed[k].x, r.smoothed[k].y);
      ++shown;
    }
    pc_file.commit();
  }
  write_terrain_npy(map, fs::path(o.out));
  md << "\n## Fig. 8: success rates\n\n![success rates](fig8_success.png)\n\n(drawn by `scripts/plot_bench.py " << o.out
     << "` with matplotlib)\n";
  md << fmt::format("\nMade by `trg bench paper --map {} --scenarios {} --traversal {}{} --out {}`.\n", map_name, o.scenarios,
                    o.traversal, o.robot.empty() ? "" : " --robot " + o.robot, o.out);
  md_file.commit();

  fmt::print("bench     {} scenarios x {} methods on {}\n", scenarios.size(), methods.size(), map_name);
  for (const char* s : seqs)
    for (const auto& m : methods) {
      const Agg& a = agg[{s, m->name()}];
      fmt::print("  {:<7} {:<15} S_path {:5.1f} %  S_trav {:5.1f} %  L_path {:6.2f} m  W {:.3f}  T {:.3f}  plan {:8.3f} ms median\n",
                 s, m->name(), a.runs ? 100.0 * a.found / a.runs : 0.0, a.runs ? a.s_trav() : 0.0, mean(a.length),
                 mean(a.risk), mean(a.trav_T), median(a.plan_ms));
    }
  if (pb)
    fmt::print("physics   robot {}: {} found paths travelled in {:.0f} s on {} threads ({:.1f} s per scenario, {:.1f}x real time per "
               "run on one core); physics_runs.csv\n",
               pb->robot, std::count_if(pb->runs.begin(), pb->runs.end(), [](const PhysicsRun& r) { return r.travelled; }),
               pb->wall_s, pb->threads, pb->wall_s / std::max<std::size_t>(1, scenarios.size()),
               pb->cpu_s > 0 ? pb->sim_s / pb->cpu_s : 0.0);
  fmt::print("wrote     {0}/scenarios.csv, runs.csv, report.md, paths_long.csv ({1} Long scenarios), terrain.npy; "
             "figures: scripts/plot_bench.py {0}\n", o.out, shown);
  if (pb) fmt::print("wrote     {}/physics_runs.csv, failed_paths.json (the paths of the travels that did not reach, to replay with trg traverse)\n", o.out);
  return 0;
}

}  // namespace trg::cli
