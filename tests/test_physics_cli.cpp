// End-to-end tests of `trg traverse` and the physics options of `trg bench`: a planned path
// travelled in physics from both of trg plan's formats, and every bad input refused with one
// clear line.
#include <gtest/gtest.h>

#include "cli_harness.hpp"
#include <sys/wait.h>
#include <unistd.h>

#include <array>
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
const std::string kRover = std::string(TRG_SOURCE_DIR) + "/config/robots/rover.yaml";
std::string tmp(const std::string& name) { return trg_test::scratch("physics_cli", name); }
std::string write(const std::string& name, const std::string& text) {
  const std::string p = tmp(name);
  std::ofstream(p) << text;
  return p;
}
}  // namespace

TEST(PhysicsCli, PlannedPathsAreTravelledFromJsonAndCsv) {
  const CliRun plan = trg("plan --map " + kMap + " --config " + kRover + " --start 37.38,7.47 --goal 28.46,11.99 --out " + tmp("p.json") +
                          " --out " + tmp("p.csv"));
  ASSERT_EQ(plan.code, 0) << plan.out;
  const CliRun a = trg("traverse --map " + kMap + " --path " + tmp("p.json") + " --robot rover --seed 3 --out " + tmp("a"));
  ASSERT_TRUE(a.code == 0 || a.code == 3) << a.out;
  EXPECT_TRUE(has(a, "the file's smoothed path")) << a.out;
  EXPECT_TRUE(has(a, "outcome   ")) << a.out;
  EXPECT_TRUE(has(a, "x real time")) << a.out;
  std::ifstream in(tmp("a") + "/run.json");
  const nlohmann::json j = nlohmann::json::parse(in);
  EXPECT_EQ(j["robot"]["name"], "rover");
  EXPECT_EQ(j["seed"], 3);
  EXPECT_EQ(a.code == 0, j["reached"].get<bool>());
  EXPECT_GT(j["L_path_m"].get<double>(), 9.0);
  EXPECT_GE(j["friction"].get<double>(), 0.5);
  EXPECT_LE(j["friction"].get<double>(), 1.0);
  EXPECT_TRUE(j["envelope"].is_object()) << "the rover's stored envelope is reported";
  EXPECT_GT(std::filesystem::file_size(tmp("a") + "/traverse.png"), 1000u);
  // trajectory.csv: a header with the four wheels, then samples every 0.05 s
  std::ifstream csv(tmp("a") + "/trajectory.csv");
  std::string header, line;
  std::getline(csv, header);
  EXPECT_NE(header.find("wheel_rr_contact"), std::string::npos) << header;
  int rows = 0;
  while (std::getline(csv, line)) ++rows;
  EXPECT_GT(rows, 10.0 / 0.05);
  // the raw CSV path is smoothed with the rover's profile, at a given friction
  const CliRun b = trg("traverse --map " + kMap + " --path " + tmp("p.csv") + " --robot rover --friction 0.9 --out " + tmp("b"));
  ASSERT_TRUE(b.code == 0 || b.code == 3) << b.out;
  EXPECT_TRUE(has(b, "moving average, window 5")) << b.out;
  EXPECT_TRUE(has(b, "friction 0.900")) << b.out;
}

TEST(PhysicsCli, BadInputIsRefusedWithOneLine) {
  const auto refused = [](const std::string& args, int code, const std::string& needle) {
    const CliRun r = trg(args);
    EXPECT_EQ(r.code, code) << args << "\n" << r.out;
    EXPECT_TRUE(has(r, needle)) << args << "\n" << r.out;
  };
  const std::string base = "traverse --map " + kMap + " --out " + tmp("bad") + " --path ";
  refused(base + write("ll.csv", "lon,lat,z,s,w\n-34.8,-8.0,1,0,0\n-34.8,-8.1,1,1,0\n"), 1, "longitude/latitude");
  refused(base + write("garbage.csv", "x,y,z,s,w\n1,1,0,0,0\n2,oops,0,1,0\n"), 1, "line 3");
  refused(base + write("noheader.csv", "1,1\n2,2\n"), 1, "header starting with x,y");
  refused(base + write("one.csv", "x,y\n1,1\n"), 1, "fewer than two points");
  refused(base + write("off.csv", "x,y\n-5,-5\n10,10\n"), 3, "off the map");  // no path (README exit codes)
  refused(base + write("nopath.json", "{\"status\": \"ok\"}"), 1, "no \"path\"");
  refused(base + write("badpt.json", "{\"path\": [[1, 1, 0], [2, \"x\"]]}"), 1, "\"path\"[1]");
  refused(base + write("notjson.json", "{\"path\": [[1, 1"), 1, "not valid JSON");
  refused(base + write("ll.json", "{\"crs\": {\"epsg\": 4326}, \"path\": [[-34.8, -8.0], [-34.8, -8.1]]}"), 1, "longitude/latitude");
  refused(base + write("p.txt", "x,y\n1,1\n2,2\n"), 1, "unknown format");
  refused(base + write("ok.csv", "x,y\n10,10\n12,10\n") + " --robot hovercraft", 1, "no robot file");
  refused(base + write("ok2.csv", "x,y\n10,10\n12,10\n") + " --friction 0", 2, "--friction");
  refused("bench paper --map " + kMap + " --scenarios 1 --traversal physics --out " + tmp("bp"), 2, "--robot");
  refused("bench paper --map " + kMap + " --scenarios 1 --traversal wobbly --out " + tmp("bp"), 2, "--traversal");
}

TEST(PhysicsCli, BenchFailedTravelsReplayExactlyWithTraverse) {
  // bench paper writes the path of every travel that did not reach (failed_paths.json, full
  // precision, with the run's seed); trg traverse on that path with that seed gives the same run
  const std::string out = tmp("bench_q");
  const CliRun b = trg("bench paper --map " + kMap + " --scenarios 1 --traversal physics --robot quadruped --threads 2 --out " + out);
  ASSERT_EQ(b.code, 0) << b.out;
  std::ifstream in(out + "/failed_paths.json");
  const nlohmann::json failed = nlohmann::json::parse(in);
  ASSERT_TRUE(failed.is_array());
  // as many entries as physics_runs.csv has travels that neither reached nor lacked a path
  std::ifstream csv(out + "/physics_runs.csv");
  std::string line;
  std::getline(csv, line);
  std::size_t not_reached = 0;
  while (std::getline(csv, line))
    if (line.find(",reached,") == std::string::npos && line.find(",no path,") == std::string::npos) ++not_reached;
  EXPECT_EQ(failed.size(), not_reached);
  // olinda's Long scenario of this bench starts on a rough 23 deg slope outside the quadruped's
  // envelope (docs/physics.md): its travels fail, so there is one to replay
  ASSERT_GE(failed.size(), 1u) << b.out;
  const nlohmann::json& f = failed[0];
  EXPECT_NE(f["outcome"], "reached");
  EXPECT_GE(f["smoothed"].size(), 2u);
  const std::string path = write("failed0.json", nlohmann::json{{"smoothed", f["smoothed"]}}.dump());
  const CliRun r = trg("traverse --map " + kMap + " --path " + path + " --robot quadruped --seed " +
                       std::to_string(f["seed"].get<std::uint64_t>()) + " --out " + tmp("replay"));
  EXPECT_EQ(r.code, 3) << r.out;  // not reached
  std::ifstream rj(tmp("replay") + "/run.json");
  const nlohmann::json run = nlohmann::json::parse(rj);
  EXPECT_EQ(run["outcome"], f["outcome"]) << r.out;
  EXPECT_DOUBLE_EQ(run["friction"].get<double>(), f["friction"].get<double>());
  EXPECT_NEAR(run["time_s"].get<double>(), f["time_s"].get<double>(), 1e-9) << r.out;
}
