// `trg plan/build/sim` with keep-out zones, allowed areas and avoid zones (issue 16), end to end
// on olinda: the detour, the per-segment outputs, the graph file's zones, run-time zones in sim,
// and bad zone options.
#include <gtest/gtest.h>

#include "cli_harness.hpp"
#include <sys/wait.h>
#include <unistd.h>

#include <array>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>

namespace {
using trg_test::CliRun;
using trg_test::has;
using trg_test::slurp;
using trg_test::trg;

const std::string& kMap = trg_test::kOlinda;
std::string tmp(const std::string& name) { return trg_test::scratch("cli_zones", name); }

/// A square polygon in olinda's map frame (metres; the map has no CRS).
std::string square_file(const std::string& name, double x0, double y0, double x1, double y1) {
  const std::string f = tmp(name);
  std::ofstream(f) << "{\"type\":\"Feature\",\"properties\":{},\"geometry\":{\"type\":\"Polygon\",\"coordinates\":[[[" << x0
                   << "," << y0 << "],[" << x1 << "," << y0 << "],[" << x1 << "," << y1 << "],[" << x0 << "," << y1 << "],["
                   << x0 << "," << y0 << "]]]}}";
  return f;
}

/// The smallest distance from the path's points to the box.
double min_box_distance(const nlohmann::json& path, double x0, double y0, double x1, double y1) {
  double best = 1e9;
  for (const auto& p : path) {
    const double x = p[0], y = p[1];
    const double dx = std::max({x0 - x, 0.0, x - x1}), dy = std::max({y0 - y, 0.0, y - y1});
    best = std::min(best, std::hypot(dx, dy));
  }
  return best;
}
}  // namespace

TEST(CliZones, PlanGoesRoundAKeepOutZoneAndReportsEachSegment) {
  // a 6 m x 16 m keep-out square across the straight route from (10, 25) to (40, 25)
  const std::string zone = square_file("keep.geojson", 22.0, 17.0, 28.0, 33.0);
  const std::string route = "plan --map " + kMap + " --start 10,25 --goal 40,25";
  const CliRun open = trg(route + " --out " + tmp("open.json"));
  ASSERT_EQ(open.code, 0) << open.out;
  const nlohmann::json o = nlohmann::json::parse(slurp(tmp("open.json")));
  EXPECT_LT(min_box_distance(o["path"], 22.0, 17.0, 28.0, 33.0), 0.3);  // straight through without the zone

  const CliRun r = trg(route + " --keep-out " + zone + " --out " + tmp("p.json") + " --out " + tmp("p.csv") + " --out " +
                       tmp("p.geojson") + " --image " + tmp("p.png"));
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_TRUE(has(r, "zone      keep_out")) << r.out;
  const nlohmann::json j = nlohmann::json::parse(slurp(tmp("p.json")));
  ASSERT_EQ(j["status"], "found");
  // the footprint (r_robot 0.3 m) stays out: every waypoint more than r_robot from the square
  EXPECT_GT(min_box_distance(j["path"], 22.0, 17.0, 28.0, 33.0), 0.3 - 0.05);
  EXPECT_GT(j["length_m"].get<double>(), o["length_m"].get<double>() + 2.0);
  // per segment R_lon, R_lat, w, slope and zone; per point the margin
  const auto& segs = j["segments"];
  ASSERT_EQ(segs.size() + 1, j["path"].size());
  ASSERT_EQ(j["node_margin"].size(), j["path"].size());
  for (std::size_t k = 0; k < segs.size(); ++k) {
    EXPECT_NEAR(segs[k]["w"].get<double>(), j["segment_w"][k].get<double>(), 1e-9);
    EXPECT_NEAR(segs[k]["w"].get<double>(), 0.2 * segs[k]["r_lon"].get<double>() + 0.8 * segs[k]["r_lat"].get<double>(), 1e-9);
    EXPECT_GE(segs[k]["slope_deg"].get<double>(), 0.0);
    EXPECT_LT(segs[k]["slope_deg"].get<double>(), 40.0);
    EXPECT_EQ(segs[k]["zone"], "none");
  }
  for (const auto& m : j["node_margin"]) {
    EXPECT_GT(m.get<double>(), 0.0);  // every waypoint is stable
    EXPECT_LE(m.get<double>(), 0.16);
  }
  // the CSV carries the same per row
  const std::string csv = slurp(tmp("p.csv"));
  EXPECT_EQ(csv.rfind("x,y,z,s,w,r_lon,r_lat,slope_deg,zone,margin\n10.0000,25.0000,", 0), 0u) << csv.substr(0, 120);
  EXPECT_NE(csv.find(",none,"), std::string::npos);
  // the GeoJSON: raw, smoothed, then one feature per segment
  const nlohmann::json g = nlohmann::json::parse(slurp(tmp("p.geojson")));
  ASSERT_EQ(g["features"].size(), 2 + segs.size());
  EXPECT_EQ(g["features"][2]["properties"]["kind"], "segment");
  EXPECT_EQ(g["features"][2]["properties"]["zone"], "none");
  EXPECT_TRUE(g["features"][2]["properties"].contains("r_lat"));
  EXPECT_TRUE(std::filesystem::file_size(tmp("p.png")) > 1000u);

  // an avoid zone over the same square: cheap enough to cross at factor 0.01, avoided at 10
  const CliRun a1 = trg(route + " --avoid " + zone + ":0.01 --out " + tmp("a1.json"));
  const CliRun a2 = trg(route + " --avoid " + zone + ":10 --out " + tmp("a2.json"));
  ASSERT_EQ(a1.code, 0) << a1.out;
  ASSERT_EQ(a2.code, 0) << a2.out;
  const nlohmann::json j1 = nlohmann::json::parse(slurp(tmp("a1.json"))), j2 = nlohmann::json::parse(slurp(tmp("a2.json")));
  int in1 = 0, in2 = 0;
  for (const auto& s : j1["segments"]) in1 += s["zone"] == "avoid";
  for (const auto& s : j2["segments"]) in2 += s["zone"] == "avoid";
  EXPECT_GT(in1, 5);
  EXPECT_LT(in2, in1);
  EXPECT_GT(j2["length_m"].get<double>(), j1["length_m"].get<double>() + 1.0);
}

TEST(CliZones, StartsGoalsAndAllowedAreasGiveClearNoPathAnswers) {
  const std::string zone = square_file("keep2.geojson", 22.0, 17.0, 28.0, 33.0);
  // a goal inside the keep-out zone: exit 3 with the zone named, the JSON says goal_in_zone
  const CliRun in = trg("plan --map " + kMap + " --start 10,25 --goal 25,25 --keep-out " + zone + " --out " + tmp("in.json"));
  EXPECT_EQ(in.code, 3) << in.out;
  EXPECT_TRUE(has(in, "keep-out")) << in.out;
  EXPECT_EQ(nlohmann::json::parse(slurp(tmp("in.json")))["status"], "goal_in_zone");
  // an allowed area round the start only: the goal lies outside it
  const std::string area = square_file("area.geojson", 5.0, 20.0, 15.0, 30.0);
  const CliRun out = trg("plan --map " + kMap + " --start 10,25 --goal 40,25 --allowed-area " + area + " --out " + tmp("out.json"));
  EXPECT_EQ(out.code, 3) << out.out;
  EXPECT_TRUE(has(out, "allowed")) << out.out;
  EXPECT_EQ(nlohmann::json::parse(slurp(tmp("out.json")))["status"], "goal_in_zone");
  // two allowed areas with a gap: no way between them
  const std::string far = square_file("area2.geojson", 35.0, 20.0, 45.0, 30.0);
  const CliRun gap = trg("plan --map " + kMap + " --start 10,25 --goal 40,25 --allowed-area " + area + " --allowed-area " + far +
                         " --out " + tmp("gap.json"));
  EXPECT_EQ(gap.code, 3) << gap.out;
  const std::string status = nlohmann::json::parse(slurp(tmp("gap.json")))["status"];
  EXPECT_TRUE(status == "goal_not_on_graph" || status == "no_path") << status;
  EXPECT_TRUE(has(gap, "allowed area")) << gap.out;
}

TEST(CliZones, TheGraphFileRecordsItsZones) {
  const std::string zone = square_file("keep3.geojson", 22.0, 17.0, 28.0, 33.0);
  const std::string g = tmp("zoned.trg");
  const CliRun b = trg("build --map " + kMap + " --start 10,25 --keep-out " + zone + " --save " + g);
  ASSERT_EQ(b.code, 0) << b.out;
  const std::string plan = "plan --map " + kMap + " --start 10,25 --goal 40,25 --graph " + g;
  const CliRun same = trg(plan + " --keep-out " + zone + " --out " + tmp("g.json"));
  ASSERT_EQ(same.code, 0) << same.out;
  EXPECT_GT(min_box_distance(nlohmann::json::parse(slurp(tmp("g.json")))["path"], 22.0, 17.0, 28.0, 33.0), 0.25);
  // without the zones (or with others) it is refused, naming the zones; re-checked on request
  const CliRun without = trg(plan);
  EXPECT_EQ(without.code, 1) << without.out;
  EXPECT_TRUE(has(without, "with zones of signature")) << without.out;
  const std::string bigger = square_file("keep4.geojson", 20.0, 15.0, 30.0, 35.0);
  const CliRun other = trg(plan + " --keep-out " + bigger);
  EXPECT_EQ(other.code, 1) << other.out;
  const CliRun rechecked = trg(plan + " --keep-out " + bigger + " --allow-map-mismatch --out " + tmp("r.json"));
  ASSERT_EQ(rechecked.code, 0) << rechecked.out;
  EXPECT_TRUE(has(rechecked, "recheck")) << rechecked.out;
  EXPECT_GT(min_box_distance(nlohmann::json::parse(slurp(tmp("r.json")))["path"], 20.0, 15.0, 30.0, 35.0), 0.25);
}

TEST(CliZones, ZonesAddedDuringASimMakeTheRobotReplanRoundThem) {
  // the robot drives east along y = 25 on the known map; at t = 5 s a keep-out square appears ahead
  const std::string zone = square_file("simkeep.geojson", 22.0, 19.0, 28.0, 31.0);
  const std::string out = tmp("sim");
  const CliRun r = trg("sim --map " + kMap + " --prior full --start 10,25 --goal 40,25 --speed 1 --frame-period 0 --out " + out +
                       " --keep-out " + zone + " --zones-at 5");
  ASSERT_EQ(r.code, 0) << r.out;
  const nlohmann::json run = nlohmann::json::parse(slurp(out + "/run.json"));
  EXPECT_EQ(run["outcome"], "goal_reached") << r.out;
  bool zones = false, replan_after = false;
  for (const auto& e : run["events"]) {
    if (e["kind"] == "zones") {
      zones = true;
      EXPECT_NEAR(e["t"].get<double>(), 5.0, 0.11);
    }
    if (zones && e["kind"] == "replan" && e["t"].get<double>() >= 5.0) replan_after = true;
  }
  EXPECT_TRUE(zones) << slurp(out + "/run.json").substr(0, 2000);
  EXPECT_TRUE(replan_after);
  // the driven trajectory keeps out of the square (the body's centre more than r_robot away, less pursuit's corner cut)
  std::ifstream traj(out + "/trajectory.csv");
  std::string line;
  std::getline(traj, line);
  double closest = 1e9;
  while (std::getline(traj, line)) {
    double t = 0, x = 0, y = 0;
    if (std::sscanf(line.c_str(), "%lf,%lf,%lf", &t, &x, &y) != 3) continue;
    const double dx = std::max({22.0 - x, 0.0, x - 28.0}), dy = std::max({19.0 - y, 0.0, y - 31.0});
    closest = std::min(closest, std::hypot(dx, dy));
  }
  EXPECT_GT(closest, 0.2);
}

TEST(CliZones, BadZoneOptionsAreRefusedBeforeAnyWork) {
  const std::string zone = square_file("keep5.geojson", 22.0, 17.0, 28.0, 33.0);
  const std::string plan = "plan --map " + kMap + " --start 10,25 --goal 40,25 ";
  const struct {
    std::string args, expect;
  } cases[] = {
      {"--avoid " + zone, "FILE:FACTOR"},
      {"--avoid " + zone + ":0", "avoid factor"},
      {"--avoid " + zone + ":-2", "avoid factor"},
      {"--avoid " + zone + ":1e9", "avoid factor"},
      {"--avoid " + zone + ":lots", "not a number"},
      {"--keep-out /nonexistent.geojson", "nonexistent.geojson"},
      {"--keep-out " + square_file("off.geojson", 100, 100, 110, 110), "wholly off the map"},
  };
  for (const auto& c : cases) {
    const CliRun r = trg(plan + c.args);
    EXPECT_NE(r.code, 0) << c.args;
    EXPECT_TRUE(has(r, c.expect)) << c.args << ": " << r.out;
    EXPECT_FALSE(has(r, "building graph") || has(r, " nodes, ")) << "work done before the refusal: " << r.out;
  }
  // a bow tie
  const std::string bow = tmp("bow.geojson");
  std::ofstream(bow) << R"({"type":"Feature","properties":{},"geometry":{"type":"Polygon","coordinates":[[[10,10],[20,20],[20,10],[10,20],[10,10]]]}})";
  const CliRun r = trg("build --map " + kMap + " --start 5,5 --keep-out " + bow);
  EXPECT_EQ(r.code, 1) << r.out;
  EXPECT_TRUE(has(r, "not valid")) << r.out;
}
