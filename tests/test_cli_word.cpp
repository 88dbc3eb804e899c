// End-to-end tests of the `trg` command keeping its word (issue 15): one table of exit codes,
// options and outputs checked before any work, refused starts and goals explained in robot
// terms with the nearest standable point, --snap, robot profiles.
#include <gtest/gtest.h>

#include "cli_harness.hpp"
#include <sys/wait.h>
#include <unistd.h>

#include <array>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

namespace {
using trg_test::CliRun;
using trg_test::has;
using trg_test::slurp;
using trg_test::trg;
using trg_test::csv_xy;

const std::string& kMap = trg_test::kOlinda;

std::string folder(const std::string& name) { return trg_test::fresh_folder("word", name); }


/// An ESRI ASCII grid of 20 m x 20 m at 0.05 m: flat ground, a box 0.5 m high on x, y in [4, 6],
/// a 35 deg ramp rising east from x = 12, and unknown ground where x < 2 and y > 18.
std::string course(const std::string& file) {
  std::ofstream f(file);
  f << "ncols 400\nnrows 400\nxllcorner 0\nyllcorner 0\ncellsize 0.05\nNODATA_value -9999\n";
  const double t35 = std::tan(35.0 * M_PI / 180.0);
  for (int r = 0; r < 400; ++r) {
    const double y = 20.0 - (r + 0.5) * 0.05;
    for (int c = 0; c < 400; ++c) {
      const double x = (c + 0.5) * 0.05;
      double z = 0.0;
      if (x >= 4.0 && x <= 6.0 && y >= 4.0 && y <= 6.0) z = 0.5;
      if (x > 12.0) z = t35 * (x - 12.0);
      if (x < 2.0 && y > 18.0) f << "-9999";
      else f << z;
      f << (c + 1 < 400 ? " " : "\n");
    }
  }
  return file;
}

}  // namespace

// README's table: 0 done, 1 a file that cannot be read or holds bad data, 2 a usage error (a bad
// option or output, before any work), 3 no path (the robot cannot stand at the start or goal, the
// goal cannot be reached).
TEST(CliWord, ExitCodesFollowOneTable) {
  const std::string d = folder("codes");
  std::ofstream(d + "/off.csv") << "x,y\n60,25\n61,25\n";
  std::ofstream(d + "/bad.yaml") << "gamma: 2.0\n";
  struct Case {
    std::string args;
    int code;
    std::string expect;
  } cases[] = {
      // 1: a file that cannot be read or holds bad data
      {"plan --map /nonexistent.tif --start 1,1 --goal 2,2", 1, "no such file"},
      {"build --map /nonexistent.tif --start 1,1", 1, "no such file"},
      {"sim --map /nonexistent.tif --start 1,1 --goal 2,2 --out " + d + "/sim", 1, "no such file"},
      {"traverse --map /nonexistent.tif --path " + d + "/off.csv --out " + d + "/trav", 1, "no such file"},
      {"plan --map " + kMap + " --start 5,5 --goal 45,45 --config " + d + "/bad.yaml", 1, "gamma"},
      // 2: usage
      {"plan --map " + kMap + " --start 5,5 --goal 45,45 --safety -1", 2, "--safety: -1"},
      {"plan --map " + kMap + " --start 5,5 --goal 45,45 --snap -1", 2, "--snap"},
      {"build --map " + kMap + " --start 5,5 --robot tank", 2, "--robot: 'tank': no such robot profile"},
      {"plan --map " + kMap + " --start 5,5 --goal 45,45 --robot rover --config " + d + "/bad.yaml", 2, "excludes"},
      {"plan --map " + kMap + " --start 5,5", 2, "--goal"},
      {"plan --map " + kMap + " --start 5,5 --goal 45,45 --fly", 2, "--fly"},
      // 3: no path: start or goal off the map or not standable
      {"plan --map " + kMap + " --start 60,25 --goal 45,5", 3, "the robot cannot stand at the start (60.00, 25.00): off the map by 10.00 m"},
      {"plan --map " + kMap + " --start 5,5 --goal 45,50.1", 3, "the robot cannot stand at the goal (45.00, 50.10): off the map by 0.10 m"},
      {"plan --map " + kMap + " --start 49.9,25 --goal 45,5", 3, "reaches 0.20 m past the map's edge"},
      {"build --map " + kMap + " --start 60,25", 3, "off the map by 10.00 m"},
      {"sim --map " + kMap + " --start 60,25 --goal 45,5 --out " + d + "/sim", 3, "off the map by 10.00 m"},
      {"sim --map " + kMap + " --start 5,25 --goal 45,-3 --out " + d + "/sim", 3, "goal (45.00, -3.00): off the map by 3.00 m"},
      {"traverse --map " + kMap + " --path " + d + "/off.csv --out " + d + "/trav", 3, "starts at (60.00, 25.00), off the map"},
  };
  for (const Case& c : cases) {
    const CliRun r = trg(c.args);
    EXPECT_EQ(r.code, c.code) << c.args << "\n" << r.out;
    EXPECT_TRUE(has(r, c.expect)) << c.args << "\nexpected '" << c.expect << "' in:\n" << r.out;
    EXPECT_FALSE(has(r, "graph     ")) << "a graph was built: " << c.args << "\n" << r.out;
    EXPECT_FALSE(has(r, "outcome")) << "a simulation ran: " << c.args << "\n" << r.out;
  }
  EXPECT_FALSE(std::filesystem::exists(d + "/sim/run.json"));
  EXPECT_FALSE(std::filesystem::exists(d + "/trav/run.json"));
}

// Every option and output is checked before the map is read: nothing is loaded, built or written.
TEST(CliWord, OptionsAndOutputsAreCheckedBeforeAnyWork) {
  const std::string d = folder("before");
  const std::string plan = "plan --map " + kMap + " --start 5,5 --goal 45,45 ";
  const std::string build = "build --map " + kMap + " --start 5,5 ";
  const std::string sim = "sim --map " + kMap + " --start 5,25 --goal 45,5 ";
  struct Case {
    std::string args, expect, must_not_exist;
  } cases[] = {
      {plan + "--safety -1 --out " + d + "/a.csv", "--safety: -1", d + "/a.csv"},
      {plan + "--safety nan --out " + d + "/a.csv", "--safety", d + "/a.csv"},
      {plan + "--out " + d + "/a.txt", "--out: '" + d + "/a.txt': unknown output format", d + "/a.txt"},
      {plan + "--image " + d + "/nodir/x.png", "--image", d + "/nodir"},
      {plan + "--out " + d + "/a.csv --image " + d + "/nodir/x.png", "does not exist", d + "/a.csv"},
      {plan + "--snap 1000 --out " + d + "/a.csv", "--snap", d + "/a.csv"},
      {plan + "--robot tank --out " + d + "/a.csv", "--robot", d + "/a.csv"},
      {build + "--image " + d + "/nodir/x.png", "does not exist", d + "/nodir"},
      {build + "--save " + d + "/g.bin", "unknown output format (use .trg)", d + "/g.bin"},
      {build + "--save " + kMap, "same file as the --map input", d + "/none"},
      {build + "--robot tank --save " + d + "/g.trg", "--robot", d + "/g.trg"},
      {sim + "--speed -1 --out " + d + "/sim", "--speed", d + "/sim"},
      {sim + "--snap -2 --out " + d + "/sim", "--snap", d + "/sim"},
      {sim + "--robot tank --out " + d + "/sim", "--robot", d + "/sim"},
  };
  for (const Case& c : cases) {
    const CliRun r = trg(c.args);
    EXPECT_EQ(r.code, 2) << c.args << "\n" << r.out;
    EXPECT_TRUE(has(r, c.expect)) << c.args << "\nexpected '" << c.expect << "' in:\n" << r.out;
    EXPECT_FALSE(has(r, "map       ")) << "the map was loaded before the refusal: " << c.args << "\n" << r.out;
    EXPECT_FALSE(has(r, "building")) << c.args << "\n" << r.out;
    EXPECT_FALSE(std::filesystem::exists(c.must_not_exist)) << c.args;
  }
}

// A start or goal the robot cannot stand at: why, in robot terms; the nearest point where it
// can; --snap moves it there (saying where and by how much) or says it is too far.
TEST(CliWord, RefusedPointsAreExplainedAndSnapMovesThem) {
  const std::string d = folder("why");
  const std::string map = course(d + "/course.asc");
  const std::string plan = "plan --map " + map + " ";
  // the summary names the slope limit
  CliRun r = trg(plan + "--start 16,10 --goal 8,10");
  EXPECT_EQ(r.code, 3) << r.out;
  EXPECT_TRUE(has(r, "climbs slopes up to 28.1 deg (atan(h_max / r_robot))")) << r.out;
  EXPECT_TRUE(has(r, "the robot cannot stand at the start (16.00, 10.00): the ground under the robot (r_robot = 0.30 m) varies by 0.2")) << r.out;
  EXPECT_TRUE(has(r, "slope 35.0 deg, more than the 28.1 deg the robot climbs")) << r.out;
  EXPECT_TRUE(has(r, "the nearest point where it can is (")) << r.out;
  // the box's edge: a step, not a slope
  r = trg(plan + "--start 4.02,5 --goal 10,10 --out " + d + "/p.csv");
  EXPECT_EQ(r.code, 3) << r.out;
  EXPECT_TRUE(has(r, "varies by 0.50 m, more than h_max = 0.16 m; a step or rough ground: heights up to 0.2")) << r.out;
  EXPECT_TRUE(has(r, "(--snap 0.3")) << r.out;
  EXPECT_TRUE(has(r, "wrote     " + d + "/p.csv (no path: start_not_standable)")) << r.out;
  EXPECT_EQ(slurp(d + "/p.csv"), "x,y,z,s,w\n");
  // unknown ground at the goal
  r = trg(plan + "--start 10,10 --goal 1,19");
  EXPECT_EQ(r.code, 3) << r.out;
  EXPECT_TRUE(has(r, "the robot cannot stand at the goal (1.00, 19.00): only ")) << r.out;
  EXPECT_TRUE(has(r, "less than min_known_fraction = 80 %")) << r.out;
  // --snap too small: refused, naming the distance
  r = trg(plan + "--start 4.02,5 --goal 10,10 --snap 0.1");
  EXPECT_EQ(r.code, 3) << r.out;
  EXPECT_TRUE(has(r, "beyond --snap 0.1")) << r.out;
  // --snap large enough: moved, and the path starts there
  r = trg(plan + "--start 4.02,5 --goal 10,10 --snap 0.5 --out " + d + "/p.csv");
  ASSERT_EQ(r.code, 0) << r.out;
  const auto at = r.out.find("snap      start (4.02, 5.00) -> (");
  ASSERT_NE(at, std::string::npos) << r.out;
  double sx = 0, sy = 0, moved = 0;
  ASSERT_EQ(std::sscanf(r.out.c_str() + at, "snap      start (4.02, 5.00) -> (%lf, %lf): moved %lf m", &sx, &sy, &moved), 3) << r.out;
  EXPECT_GT(moved, 0.25);
  EXPECT_LE(moved, 0.5);
  EXPECT_NEAR(std::hypot(sx - 4.02, sy - 5.0), moved, 0.01);
  const auto pts = csv_xy(d + "/p.csv");
  ASSERT_GT(pts.size(), 2u);
  EXPECT_NEAR(pts.front().first, sx, 0.005);
  EXPECT_NEAR(pts.front().second, sy, 0.005);
  // build and sim take --snap too
  r = trg("build --map " + map + " --start 4.02,5 --snap 0.5");
  EXPECT_EQ(r.code, 0) << r.out;
  EXPECT_TRUE(has(r, "snap      start (4.02, 5.00) -> (")) << r.out;
  r = trg("sim --map " + map + " --start 4.02,5 --goal 16,10 --out " + d + "/sim");
  EXPECT_EQ(r.code, 3) << r.out;
  EXPECT_TRUE(has(r, "the robot cannot stand at the start (4.02, 5.00)")) << r.out;
  EXPECT_TRUE(has(r, "and the robot cannot stand at the goal (16.00, 10.00)")) << r.out;
  EXPECT_FALSE(has(r, "outcome")) << r.out;
}

// --lonlat: a point off the map whose swapped order is on it gets that hint
TEST(CliWord, LonLatSwappedOrderIsHinted) {
  const std::string d = folder("lonlat");
  const std::string utm = d + "/olinda_utm.tif";
  ASSERT_EQ(std::system(("gdal_translate -q -a_srs EPSG:32725 -a_ullr 295000 9116050 295050 9116000 " + kMap + " " + utm).c_str()), 0);
  // the right order plans (test_cli.cpp); lat,lon instead of lon,lat is refused with the hint
  const CliRun r = trg("plan --map " + utm + " --lonlat --start -7.9928937,-34.8598740 --goal -34.8595121,-7.9930761");
  EXPECT_EQ(r.code, 3) << r.out;
  EXPECT_TRUE(has(r, "the robot cannot stand at the start")) << r.out;
  EXPECT_TRUE(has(r, "with --lonlat the order is LON,LAT: --start -34.8598740,-7.9928937 (swapped) would be on the map")) << r.out;
}

// --robot NAME: the planner profile config/robots/NAME.yaml (the paper's Go1 = quadruped, and the rover)
TEST(CliWord, RobotProfilesSetThePlannerParameters) {
  const std::string d = folder("robots");
  CliRun r = trg("plan --map " + kMap + " --start 5,5 --goal 45,45 --robot rover --out " + d + "/rover.json");
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_TRUE(has(r, "profile   ")) << r.out;
  EXPECT_TRUE(has(r, "rover.yaml (--robot rover)")) << r.out;
  EXPECT_TRUE(has(r, "r_robot 0.25 m, h_max 0.08 m")) << r.out;
  EXPECT_TRUE(has(r, "climbs slopes up to 17.7 deg")) << r.out;
  r = trg("plan --map " + kMap + " --start 5,5 --goal 45,45 --robot quadruped --out " + d + "/quadruped.json");
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_TRUE(has(r, "r_robot 0.30 m, h_max 0.16 m")) << r.out;
  EXPECT_TRUE(has(r, "climbs slopes up to 28.1 deg")) << r.out;
  // the rover's lower h_max gives another (longer or riskier) path than the quadruped's
  EXPECT_NE(slurp(d + "/rover.json"), slurp(d + "/quadruped.json"));
  r = trg("build --map " + kMap + " --start 5,5 --robot rover");
  EXPECT_EQ(r.code, 0) << r.out;
  EXPECT_TRUE(has(r, "r_robot 0.25 m, h_max 0.08 m")) << r.out;
}

// --compare writes each strategy's path to its own file next to every --out; --smoothed makes
// the CSV hold the smoothed path; the image shows start and goal
TEST(CliWord, CompareWritesEachPathAndSmoothedFillsTheCsv) {
  const std::string d = folder("compare");
  CliRun r = trg("plan --map " + kMap + " --start 5,5 --goal 45,45 --compare --out " + d + "/p.csv --out " + d + "/p.json");
  ASSERT_EQ(r.code, 0) << r.out;
  for (const char* g : {"1", "3", "10"}) {
    EXPECT_TRUE(has(r, "wrote     " + d + "/p_gamma" + g + ".csv")) << r.out;
    EXPECT_NE(slurp(d + "/p_gamma" + g + ".json").find("\"safety_factor\": " + std::string(g) + ".0,"), std::string::npos) << g;
  }
  // Gamma = 3 is the default: its file is the main one; the three differ (Table II)
  EXPECT_EQ(slurp(d + "/p_gamma3.csv"), slurp(d + "/p.csv"));
  EXPECT_NE(slurp(d + "/p_gamma1.csv"), slurp(d + "/p_gamma10.csv"));
  // an output a --compare file would overwrite is refused before any work
  std::ofstream(d + "/q.csv") << "x";
  r = trg("plan --map " + kMap + " --start 5,5 --goal 45,45 --compare --out " + d + "/q_gamma1.csv --out " + d + "/q.csv");
  EXPECT_EQ(r.code, 2) << r.out;
  EXPECT_TRUE(has(r, "is also the --out output")) << r.out;
  EXPECT_FALSE(has(r, "map       ")) << r.out;

  // --smoothed: the CSV's rows are the JSON's "smoothed" points, s grows in small steps
  r = trg("plan --map " + kMap + " --start 5,5 --goal 45,45 --smoothed --out " + d + "/s.csv --out " + d + "/s.json");
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_TRUE(has(r, "wrote     " + d + "/s.csv (the smoothed path)")) << r.out;
  const auto smooth = csv_xy(d + "/s.csv"), raw = csv_xy(d + "/p.csv");
  EXPECT_GT(smooth.size(), 2 * raw.size()) << "resampled every 0.15 m";
  const std::string json = slurp(d + "/s.json");
  const auto at = json.find("\"smoothed\": [");
  ASSERT_NE(at, std::string::npos);
  double x = 0, y = 0;
  ASSERT_EQ(std::sscanf(json.c_str() + at, "\"smoothed\": [ [ %lf , %lf", &x, &y), 2) << json.substr(at, 80);
  EXPECT_NEAR(smooth.front().first, x, 1e-3);
  EXPECT_NEAR(smooth.front().second, y, 1e-3);
  EXPECT_NEAR(smooth.back().first, 45.0, 0.01);
  EXPECT_NEAR(smooth.back().second, 45.0, 0.01);
}

namespace {
/// The first line a shell command prints.
std::string first_line(const std::string& cmd) {
  std::string out;
  FILE* p = popen((cmd + " 2>&1").c_str(), "r");
  if (!p) return out;
  std::array<char, 4096> buf;
  std::size_t n;
  while ((n = fread(buf.data(), 1, buf.size(), p)) > 0) out.append(buf.data(), n);
  pclose(p);
  return out.substr(0, out.find('\n'));
}
}  // namespace

// --traversability F.tif: a GeoTIFF on the map's grid in its CRS (read back with GDAL's tools):
// the best edge risk where the graph is, -1 where the robot cannot stand, -2 where it could but
// the graph does not reach
TEST(CliWord, TraversabilityGeoTiffForGis) {
  const std::string d = folder("trav");
  const std::string utm = d + "/olinda_utm.tif", tif = d + "/t.tif";
  ASSERT_EQ(std::system(("gdal_translate -q -a_srs EPSG:32725 -a_ullr 295000 9116050 295050 9116000 " + kMap + " " + utm).c_str()), 0);
  CliRun r = trg("plan --map " + utm + " --start 295005,9116025 --goal 295045,9116005 --traversability " + tif);
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_TRUE(has(r, "wrote     " + tif + " (traversability, WGS 84 / UTM zone 25S: the best edge risk on ")) << r.out;
  for (const std::string& line : {std::string("UTM zone 25S"), std::string("Origin = (295000.000000000000000,9116050.000000000000000)"),
                                  std::string("Pixel Size = (0.050000000000000,-0.050000000000000)"), std::string("NoData Value=nan")})
    EXPECT_EQ(first_line("gdalinfo " + tif + " | grep -c -F '" + line + "' | sed 's/^[1-9][0-9]*$/yes/'"), "yes") << line;
  const double at_start = std::stod(first_line("gdallocationinfo -valonly -geoloc " + tif + " 295005 9116025"));
  EXPECT_GE(at_start, 0.0);
  EXPECT_LE(at_start, 1.0);
  // over the map's edge the robot cannot stand
  EXPECT_EQ(first_line("gdallocationinfo -valonly -geoloc " + tif + " 295049.98 9116025"), "-1");
  // a wrong extension is refused before any work
  r = trg("build --map " + utm + " --start 295005,9116025 --traversability " + d + "/t.png");
  EXPECT_EQ(r.code, 2) << r.out;
  EXPECT_TRUE(has(r, "--traversability: '" + d + "/t.png': unknown output format (use .tif or .tiff)")) << r.out;
  EXPECT_FALSE(has(r, "map       ")) << r.out;
}
