// trg sim's run record (src/sim/record.hpp): what the writer writes, the reader reads back; a
// malformed record is refused with a message naming the file and the field or line and column.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include "sim/record.hpp"
#include "sim/sim.hpp"
#include "scratch.hpp"
#include "terrains.hpp"

namespace {

namespace fs = std::filesystem;
using trg::sim::SimRecord;
using trg::sim::SimRecordError;

fs::path scratch_dir(const std::string& name) { return trg_test::fresh_folder("simrecord", name); }

std::string slurp(const fs::path& f) { return trg_test::slurp(f.string()); }

/// A real closed-loop run: from nothing known, round a 1 m wall the sensor finds, on a 14 m x 10 m
/// map (sub-goal and replan events, a last path), with one wall recorded.
SimRecord real_run() {
  const trg::Point2 a{7.0, 0.0}, b{7.0, 7.0};
  trg::ElevationMap truth = trg::test::make_map(14.0, 10.0, 0.05, [](double x, double y) {
    return 0.04 * std::sin(2 * M_PI * x / 7.0) * std::sin(2 * M_PI * y / 5.0);
  });
  trg::sim::add_wall(truth, a, b, 1.0);
  const trg::ElevationMap nothing(truth.rows(), truth.cols(), truth.resolution(), truth.x_min(), truth.y_max());
  trg::sim::SimOptions o;
  o.start = {2.0, 4.0};
  o.goal = {12.0, 4.0};
  o.sensor_radius = 3.0;
  o.time_limit = 120.0;
  trg::Params params;
  params.seed = 7;
  trg::sim::Simulator sim(truth, nothing, params, o);
  const trg::sim::SimResult r = sim.run();
  SimRecord rec = trg::sim::make_sim_record(r, o, params, "wall\xff.tif", "none", {{a, b, 1.0}}, 1.25);
  rec.graph = {sim.manager().graph().node_count(), 3, 2, 1, sim.manager().graph().live_edge_count()};
  return rec;
}

TEST(SimRecord, WhatIsWrittenIsReadBackAndWritingItAgainGivesTheSameFiles) {
  const SimRecord rec = real_run();
  ASSERT_GT(rec.trajectory.size(), 10u);
  ASSERT_GT(rec.events.size(), 1u);
  ASSERT_FALSE(rec.replans_by_reason.empty());
  const fs::path d = scratch_dir("roundtrip");
  trg::sim::write_sim_record(d.string(), rec);
  const std::string run = slurp(d / "run.json"), csv = slurp(d / "trajectory.csv");
  const SimRecord back = trg::sim::parse_sim_record(run, csv, d.string());

  EXPECT_EQ(back.outcome, rec.outcome);
  EXPECT_EQ(back.reached, rec.reached);
  EXPECT_EQ(back.duration_s, rec.duration_s);
  EXPECT_EQ(back.distance_m, rec.distance_m);
  EXPECT_EQ(back.straight_line_m, rec.straight_line_m);
  EXPECT_DOUBLE_EQ(back.straight_line_m, 10.0);
  EXPECT_EQ(back.replans, rec.replans);
  EXPECT_EQ(back.replans_by_reason, rec.replans_by_reason);
  EXPECT_EQ(back.subgoals, rec.subgoals);
  EXPECT_EQ(back.timing.updates, rec.timing.updates);
  EXPECT_EQ(back.timing.update_ms_max, rec.timing.update_ms_max);
  EXPECT_EQ(back.timing.plan_ms_mean, rec.timing.plan_ms_mean);
  EXPECT_EQ(back.wall_clock_s, 1.25);
  EXPECT_EQ(back.graph.nodes, rec.graph.nodes);
  EXPECT_EQ(back.graph.invalid, 1);
  EXPECT_EQ(back.graph.edges, rec.graph.edges);
  EXPECT_EQ(back.map, "wall\xef\xbf\xbd.tif");  // the invalid byte written as U+FFFD, not a dead writer
  EXPECT_EQ(back.prior, "none");
  ASSERT_EQ(back.walls.size(), 1u);
  EXPECT_EQ(back.walls[0].b.y, 7.0);
  EXPECT_EQ(back.walls[0].height, 1.0);
  EXPECT_EQ(back.options.start.x, 2.0);
  EXPECT_EQ(back.options.goal.x, 12.0);
  EXPECT_EQ(back.options.sensor_radius, 3.0);
  EXPECT_EQ(back.options.time_limit, 120.0);
  EXPECT_EQ(back.options.stuck_distance, rec.options.stuck_distance);
  EXPECT_EQ(back.params.seed, 7u);
  EXPECT_EQ(back.params.r_robot, rec.params.r_robot);
  EXPECT_EQ(back.params.max_nodes, rec.params.max_nodes);
  EXPECT_EQ(back.params.footprint_on_map, rec.params.footprint_on_map);
  ASSERT_EQ(back.events.size(), rec.events.size());
  for (std::size_t k = 0; k < rec.events.size(); ++k) {
    EXPECT_EQ(back.events[k].t, rec.events[k].t) << k;
    EXPECT_EQ(back.events[k].kind, rec.events[k].kind) << k;
    EXPECT_EQ(back.events[k].detail, rec.events[k].detail) << k;
    EXPECT_EQ(back.events[k].where.x, rec.events[k].where.x) << k;
    EXPECT_EQ(back.events[k].reason, rec.events[k].reason) << k;
    EXPECT_EQ(back.events[k].node, rec.events[k].node) << k;
    EXPECT_EQ(back.events[k].was_frontier, rec.events[k].was_frontier) << k;
  }
  ASSERT_EQ(back.last_path.size(), rec.last_path.size());
  for (std::size_t k = 0; k < rec.last_path.size(); ++k) EXPECT_EQ(back.last_path[k].z, rec.last_path[k].z) << k;
  // the trajectory to the decimals trajectory.csv holds
  ASSERT_EQ(back.trajectory.size(), rec.trajectory.size());
  for (std::size_t k = 0; k < rec.trajectory.size(); ++k) {
    const auto &w = rec.trajectory[k], &g = back.trajectory[k];
    EXPECT_NEAR(g.t, w.t, 0.005 + 1e-12) << k;
    EXPECT_NEAR(g.pose.x, w.pose.x, 5e-5 + 1e-12) << k;
    EXPECT_NEAR(g.pose.z, w.pose.z, 5e-5 + 1e-12) << k;
    EXPECT_NEAR(g.heading, w.heading, 5e-6 + 1e-12) << k;
    EXPECT_EQ(g.nodes, w.nodes) << k;
    EXPECT_EQ(g.frontier, w.frontier) << k;
    EXPECT_NEAR(g.plan_ms, w.plan_ms, 5e-4 + 1e-12) << k;
  }
  // and what was read, written again, is the same two files byte for byte
  const fs::path d2 = scratch_dir("roundtrip2");
  trg::sim::write_sim_record(d2.string(), back);
  EXPECT_EQ(slurp(d2 / "run.json"), run);
  EXPECT_EQ(slurp(d2 / "trajectory.csv"), csv);
  fs::remove_all(d);
  fs::remove_all(d2);
}

/// The refusal of a record whose run.json is `run` (trajectory.csv `csv`), "" when accepted.
std::string refusal(const std::string& run, const std::string& csv, const trg::sim::SimRecordLimits& lim = {}) {
  try {
    trg::sim::parse_sim_record(run, csv, "R", lim);
  } catch (const SimRecordError& e) {
    return e.what();
  }
  return "";
}

/// `text` with the first `from` replaced by `to`.
std::string edit(std::string text, const std::string& from, const std::string& to) {
  const std::size_t at = text.find(from);
  EXPECT_NE(at, std::string::npos) << from;
  if (at != std::string::npos) text.replace(at, from.size(), to);
  return text;
}

TEST(SimRecord, AMalformedRecordIsRefusedNamingTheFileAndWhatIsWrong) {
  SimRecord rec;
  rec.outcome = trg::sim::SimOutcome::Stuck;
  rec.options.start = {1.0, 2.0};
  rec.events.push_back({0.5, trg::sim::SimEventKind::Replan, "new goal", {1.0, 2.0}, trg::ReplanReason::NewGoal});
  rec.events.push_back({1.5, trg::sim::SimEventKind::Subgoal, "node 4", {1.2, 2.0}, std::nullopt, 4, true});
  rec.last_path = {{1, 2, 0}, {3, 4, 0.5}};
  trg::sim::SimSample s;
  s.t = 0.1;
  s.pose = {1.0, 2.0, 0.25};
  s.nodes = 12;
  rec.trajectory = {s};
  const std::string run = trg::sim::sim_record_json(rec).dump(1), csv = trg::sim::sim_trajectory_csv(rec);
  ASSERT_EQ(refusal(run, csv), "");
  const std::string f = "sim run: R/run.json: ", c = "sim run: R/trajectory.csv line ";

  // run.json
  EXPECT_EQ(refusal("", csv).rfind(f + "not valid JSON", 0), 0u) << refusal("", csv);
  EXPECT_EQ(refusal(run.substr(0, run.size() / 2), csv).rfind(f + "not valid JSON", 0), 0u);
  EXPECT_EQ(refusal("[1, 2]", csv), f + "field '(top level)' must be a JSON object");
  EXPECT_EQ(refusal(std::string(20, '[') + std::string(20, ']'), csv),
            f + "arrays and objects nest deeper than a trg sim record's 8 levels");
  EXPECT_EQ(refusal(edit(run, "\"outcome\": \"stuck\"", "\"outcome\": \"flew\""), csv),
            f + "field 'outcome' 'flew' is not an outcome ('goal_reached', 'no_path', 'time_limit', 'stuck')");
  EXPECT_EQ(refusal(edit(run, "\"reached\": false", "\"reached\": 0"), csv), f + "field 'reached' must be true or false");
  EXPECT_EQ(refusal(edit(run, "\"reached\": false,", ""), csv), f + "field 'reached' is missing (is it a trg sim run.json?)");
  EXPECT_EQ(refusal(edit(run, "\"reached\": false", "\"reached\": false, \"extra\": 1"), csv),
            f + "field 'extra' is not a field of a trg sim record");
  EXPECT_EQ(refusal(edit(run, "\"duration_s\": 0.0", "\"duration_s\": 1e999"), csv), f + "not valid JSON: number overflow parsing '1e999'");
  EXPECT_EQ(refusal(edit(run, "\"replans\": 0", "\"replans\": -3"), csv), f + "field 'replans' must be in [0, 2147483647]");
  EXPECT_EQ(refusal(edit(run, "\"replans\": 0", "\"replans\": 18446744073709551615"), csv),
            f + "field 'replans' must be in [0, 2147483647]");
  EXPECT_EQ(refusal(edit(run, "\"start\": [\n   1.0,", "\"start\": [\n   \"a\","), csv), f + "field 'run.start[0]' must be a number");
  EXPECT_EQ(refusal(edit(run, "\"kind\": \"replan\"", "\"kind\": \"dance\""), csv).rfind(f + "field 'events[0].kind' 'dance' is not an event kind", 0),
            0u);
  EXPECT_EQ(refusal(edit(run, "\"reason\": \"new goal\"", "\"reason\": \"whim\""), csv).rfind(f + "field 'events[0].reason' 'whim' is not a replan reason", 0),
            0u);
  EXPECT_EQ(refusal(edit(run, "\"was_frontier\": true,", ""), csv), f + "field 'events[1].was_frontier' is missing (is it a trg sim run.json?)");
  EXPECT_EQ(refusal(edit(run, "\"seed\": 42", "\"seed\": -1"), csv), f + "field 'params.seed' must be in [0, 18446744073709551615]");
  EXPECT_EQ(refusal(edit(run, "\"seed\": 42", "\"seed\": 1, \"warp\": 9"), csv), f + "field 'params.warp' is not a parameter of trg::Params");
  EXPECT_EQ(refusal(edit(run, "\"last_path\": [\n  [", "\"last_path\": [\n  [7, "), csv), f + "field 'last_path[0]' must be [x, y, z] (three numbers)");
  {
    trg::sim::SimRecordLimits lim;
    lim.max_path_points = 1;
    EXPECT_EQ(refusal(run, csv, lim), f + "field 'last_path' has 2 entries, more than the 1 allowed");
    lim = {};
    lim.max_run_bytes = 100;
    EXPECT_EQ(refusal(run, csv, lim), "sim run: R/run.json is " + std::to_string(run.size()) + " bytes, more than the 100 allowed");
    lim = {};
    lim.max_string_bytes = 3;
    EXPECT_EQ(refusal(run, csv, lim), f + "field 'outcome' has 5 bytes, more than the 3 allowed");
  }

  // trajectory.csv
  const std::string header = std::string(trg::sim::kTrajectoryHeader) + "\n";
  EXPECT_EQ(refusal(run, ""), "sim run: R/trajectory.csv is empty (is it a trg sim trajectory?)");
  EXPECT_EQ(refusal(run, header), "sim run: R/trajectory.csv has a header but no rows");
  EXPECT_EQ(refusal(run, "t,x,y\n0.0,5.0,nan\n"),
            c + "1: the header must be " + trg::sim::kTrajectoryHeader + " (is it a trg sim trajectory?), got 't,x,y'");
  EXPECT_EQ(refusal(run, header + "0.1,1,nan,0,0,1,1,1,0,0\n"), c + "2, column y: 'nan' is not a finite number");
  EXPECT_EQ(refusal(run, header + "0.1,1, 2,0,0,1,1,1,0,0\n"), c + "2, column y: ' 2' is not a finite number");
  EXPECT_EQ(refusal(run, header + "0.1,1,2,0,0,1.5,1,1,0,0\n"), c + "2, column nodes: '1.5' is not a count (a whole number, not negative)");
  EXPECT_EQ(refusal(run, header + "0.1,1,2,0,0,1,1\n"), c + "2: 7 values, the header has 10 columns");
  EXPECT_EQ(refusal(run, header + "0.1,1,2,0,0,1,1,1,0,0,9\n"), c + "2: more than the 10 columns of the header");
  EXPECT_EQ(refusal(run, header + "0.1,1,2,0,0,1,1,1,0,0\n\n"), c + "3: empty line");
  EXPECT_EQ(refusal(run, header + "0.2,1,2,0,0,1,1,1,0,0\r\n0.1,1,2,0,0,1,1,1,0,0\n"), c + "3, column t: the time goes back");
  {
    trg::sim::SimRecordLimits lim;
    lim.max_rows = 1;
    EXPECT_EQ(refusal(run, header + "0.1,1,2,0,0,1,1,1,0,0\n0.2,1,2,0,0,1,1,1,0,0\n", lim), c + "3: more than the 1 rows allowed");
  }
}

}  // namespace
