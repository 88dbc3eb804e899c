// End-to-end tests of the `trg` command: real runs and every error case exits non-zero with
// one clear line.
#include <gtest/gtest.h>

#include "cli_harness.hpp"
#include <unistd.h>
#include <sys/wait.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdlib>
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
std::string tmp(const std::string& name) { return trg_test::scratch("cli", name); }

}  // namespace

TEST(Cli, PlanWritesSummaryPathAndPicture) {
  const CliRun r = trg("plan --map " + kMap + " --start 5,5 --goal 45,45 --out " + tmp("p.csv") + " --out " +
                    tmp("p.geojson") + " --image " + tmp("p.png"));
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_TRUE(has(r, "nodes")) << r.out;
  EXPECT_TRUE(has(r, "W = ")) << r.out;
  EXPECT_TRUE(has(r, "planned in")) << r.out;
  EXPECT_GT(std::filesystem::file_size(tmp("p.csv")), 500u);
  EXPECT_GT(std::filesystem::file_size(tmp("p.geojson")), 500u);
  std::ifstream png(tmp("p.png"), std::ios::binary);
  char magic[8] = {};
  png.read(magic, 8);
  EXPECT_EQ(std::string(magic + 1, 3), "PNG");
}

TEST(Cli, BuildExportsTheGraph) {
  const CliRun r = trg("build --map " + kMap + " --start 25,25 --json " + tmp("g.json"));
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_TRUE(has(r, "edges"));
  EXPECT_GT(std::filesystem::file_size(tmp("g.json")), 100000u);
}

TEST(Cli, ATruncatedBuildSaysSoAndHowToRaiseTheBound) {
  {
    std::ofstream(tmp("few_nodes.yaml")) << "max_nodes: 200\n";
  }
  const CliRun r = trg("build --map " + kMap + " --start 25,25 --config " + tmp("few_nodes.yaml"));
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_TRUE(has(r, "200 nodes")) << r.out;
  EXPECT_TRUE(has(r, "the build stopped at max_nodes = 200")) << r.out;
  EXPECT_TRUE(has(r, "raise it with --max-nodes N")) << r.out;
  // --max-nodes overrides the config's bound, and is checked
  const CliRun more = trg("build --map " + kMap + " --start 25,25 --config " + tmp("few_nodes.yaml") + " --max-nodes 300");
  ASSERT_EQ(more.code, 0) << more.out;
  EXPECT_TRUE(has(more, "the build stopped at max_nodes = 300")) << more.out;
  const CliRun bad = trg("build --map " + kMap + " --start 25,25 --max-nodes 0");
  EXPECT_NE(bad.code, 0);
  EXPECT_TRUE(has(bad, "--max-nodes")) << bad.out;
  // a build that is not cut short says nothing of the kind
  const CliRun full = trg("build --map " + kMap + " --start 25,25");
  ASSERT_EQ(full.code, 0) << full.out;
  EXPECT_FALSE(has(full, "max_nodes")) << full.out;
}

TEST(Cli, ErrorsExitNonZeroWithOneClearLine) {
  struct Case {
    std::string args, expect;
  };
  std::ofstream(tmp("bad.yaml")) << "gamma: 2.0\n";
  std::ofstream(tmp("notyaml.yaml")) << "r_robot: [\n";
  std::ofstream(tmp("garbage.tif")) << "not a raster";
  const std::string plan = "plan --map " + kMap + " ";
  const Case cases[] = {
      {"plan --map /nonexistent.tif --start 1,1 --goal 2,2", "nonexistent.tif"},
      {"plan --map " + tmp("garbage.tif") + " --start 1,1 --goal 2,2", "not a raster"},
      {plan + "--start 100,5 --goal 45,45", "off the map"},
      {plan + "--start 5,5 --goal 45,145", "the robot cannot stand at the goal (45.00, 145.00): off the map by 95.00 m"},
      {plan + "--start 5 --goal 45,45", "expected X,Y"},
      {plan + "--start a,b --goal 45,45", "expected X,Y"},
      {plan + "--start 5,5 --goal 45,45 --safety -1", "safety_factor"},
      {plan + "--start 5,5 --goal 45,45 --config " + tmp("bad.yaml"), "gamma"},
      {plan + "--start 5,5 --goal 45,45 --config " + tmp("notyaml.yaml"), "YAML"},
      {plan + "--start 5,5 --goal 45,45 --out " + tmp("p.txt"), "unknown output format"},
      {plan + "--start 5,5 --goal 45,45 --image " + tmp("p.png") + " --image-size 20000", "--image-size"},
      {plan + "--start 5,5", "--goal"},
      {"fly", "subcommand"},
  };
  for (const Case& c : cases) {
    const CliRun r = trg(c.args);
    EXPECT_NE(r.code, 0) << c.args << "\n" << r.out;
    EXPECT_TRUE(has(r, c.expect)) << c.args << "\nexpected '" << c.expect << "' in:\n" << r.out;
    EXPECT_FALSE(has(r, "terminate called")) << r.out;
    EXPECT_FALSE(has(r, "Segmentation")) << r.out;
  }
}

TEST(Cli, BenchPaperWritesRunsReportAndPictures) {
  const std::string out = tmp("bench");
  const CliRun r = trg("bench paper --map " + kMap + " --scenarios 2 --out " + out);
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_TRUE(has(r, "TRG (Gamma=3)")) << r.out;
  EXPECT_TRUE(has(r, "A*")) << r.out;
  std::ifstream csv(out + "/runs.csv");
  std::string line;
  int rows = -1;
  while (std::getline(csv, line)) ++rows;
  EXPECT_GE(rows, 6 * 4);  // 6 scenarios x (3 TRG + A*), + PRM* when OMPL is there
  std::ifstream md(out + "/report.md");
  std::stringstream ss;
  ss << md.rdbuf();
  EXPECT_NE(ss.str().find("Table II"), std::string::npos);
  EXPECT_NE(ss.str().find("Table III"), std::string::npos);
  EXPECT_GT(std::filesystem::file_size(out + "/paths_long.csv"), 1000u);
  std::ifstream npy(out + "/terrain.npy", std::ios::binary);
  char magic[6] = {};
  npy.read(magic, 6);
  EXPECT_EQ(std::string(magic + 1, 5), "NUMPY");
  std::ifstream scen(out + "/scenarios.csv");
  int scenario_rows = -1;
  while (std::getline(scen, line)) ++scenario_rows;
  EXPECT_EQ(scenario_rows, 6);
  EXPECT_NE(trg("bench paper --map " + kMap + " --scenarios 0 --out " + out).code, 0);
}


TEST(Cli, SavedGraphPlansExactlyLikeABuiltOneAndBadFilesAreRefused) {
  const std::string g = tmp("olinda.trg"), nav2 = tmp("olinda_route.geojson");
  CliRun r = trg("build --map " + kMap + " --start 5,25 --save " + g + " --geojson " + nav2);
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_GT(std::filesystem::file_size(g), 1000000u);
  EXPECT_NE(slurp(nav2).find("\"startid\""), std::string::npos);
  r = trg("plan --map " + kMap + " --graph " + g + " --start 5,25 --goal 45,5 --out " + tmp("loaded.csv"));
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_TRUE(has(r, "loaded in")) << r.out;
  EXPECT_FALSE(has(r, "warning")) << r.out;
  r = trg("plan --map " + kMap + " --start 5,25 --goal 45,5 --out " + tmp("built.csv"));
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_EQ(slurp(tmp("loaded.csv")), slurp(tmp("built.csv")));

  // a different map: refused, naming the mismatch (issue 12, item 12; Cli.GraphFromAnotherMap...)
  r = trg("plan --map " + std::string(TRG_DATA_DIR) + "/luxembourg_50m.tif --graph " + g + " --start 5,25 --goal 45,5");
  EXPECT_EQ(r.code, 1) << r.out;
  EXPECT_TRUE(has(r, "different heights")) << r.out;
  EXPECT_TRUE(has(r, "--allow-map-mismatch")) << r.out;

  // damaged files: refused with one clear line
  std::string bytes = slurp(g);
  bytes[bytes.size() / 2] ^= 0x01;
  std::ofstream(tmp("flipped.trg"), std::ios::binary) << bytes;
  std::ofstream(tmp("short.trg"), std::ios::binary) << slurp(g).substr(0, 5000);
  for (const auto& [file, expect] : {std::pair{tmp("flipped.trg"), "corrupt"}, std::pair{tmp("short.trg"), "truncated"},
                                     std::pair{kMap, "not a trg graph file"}}) {
    r = trg("plan --map " + kMap + " --graph " + file + " --start 5,25 --goal 45,5");
    EXPECT_EQ(r.code, 1) << r.out;
    EXPECT_TRUE(has(r, expect)) << file << ": " << r.out;
    EXPECT_FALSE(has(r, "terminate called")) << r.out;
  }
}

TEST(Cli, UtmMapTakesLonLatAndWritesThemBack) {
  const std::string utm = tmp("olinda_utm.tif");
  // the olinda tile placed in UTM zone 25S (EPSG:32725), where Olinda is
  ASSERT_EQ(std::system(("gdal_translate -q -a_srs EPSG:32725 -a_ullr 295000 9116050 295050 9116000 " + kMap + " " + utm).c_str()), 0);
  // in the map's CRS (metres)
  CliRun r = trg("plan --map " + utm + " --start 295005,9116025 --goal 295045,9116005 --out " + tmp("utm.csv"));
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_EQ(slurp(tmp("utm.csv")).rfind("x,y,z,s,w,r_lon,r_lat,slope_deg,zone,margin\n295005.0000,9116025.0000", 0), 0u) << slurp(tmp("utm.csv")).substr(0, 80);
  // the same points as lon/lat (from `gdaltransform -s_srs EPSG:32725 -t_srs EPSG:4326`)
  const std::string ll = std::string("--start -34.8598740,-7.9928937 --goal -34.8595121,-7.9930761");
  r = trg("plan --map " + utm + " --lonlat " + ll + " --out " + tmp("ll.csv") + " --out " + tmp("ll.geojson"));
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_TRUE(has(r, "UTM zone 25S")) << r.out;
  const std::string csv = slurp(tmp("ll.csv"));
  EXPECT_EQ(csv.rfind("lon,lat,z,s,w,r_lon,r_lat,slope_deg,zone,margin\n-34.85987", 0), 0u) << csv.substr(0, 80);
  EXPECT_EQ(slurp(tmp("ll.geojson")).find("\"crs\""), std::string::npos);  // RFC 7946: lon/lat, no crs member
  // a map without a CRS cannot take lon/lat
  r = trg("plan --map " + kMap + " --lonlat --start 5,5 --goal 45,45");
  EXPECT_EQ(r.code, 2) << r.out;
  EXPECT_TRUE(has(r, "no coordinate reference system")) << r.out;
}

TEST(Cli, PointCloudMapsNeedAResolutionAndPlan) {
  // an ASCII PCD of a 20 m x 20 m sloped, gently wavy patch: 4 points per 0.1 m cell
  const std::string pcd = tmp("patch.pcd");
  {
    std::ostringstream pts;
    int n = 0;
    for (int i = 0; i < 400; ++i)
      for (int j = 0; j < 400; ++j) {
        const double x = 0.025 + 0.05 * i, y = 0.025 + 0.05 * j;
        pts << x << ' ' << y << ' ' << 0.05 * x + 0.1 * std::sin(0.5 * y) << '\n';
        ++n;
      }
    std::ofstream f(pcd);
    f << "# .PCD v0.7\nVERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH " << n
      << "\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS " << n << "\nDATA ascii\n"
      << pts.str();
  }
  CliRun r = trg("plan --map " + pcd + " --resolution 0.1 --min-points 2 --start 2,2 --goal 18,17 --out " + tmp("pcd.csv"));
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_TRUE(has(r, "200 x 200 cells at 0.1 m")) << r.out;
  EXPECT_GT(std::filesystem::file_size(tmp("pcd.csv")), 200u);
  r = trg("plan --map " + pcd + " --start 2,2 --goal 18,17");
  EXPECT_EQ(r.code, 2) << r.out;
  EXPECT_TRUE(has(r, "--resolution")) << r.out;
  std::ofstream(tmp("bad.pcd")) << "hello\n";
  r = trg("plan --map " + tmp("bad.pcd") + " --resolution 0.1 --start 2,2 --goal 18,17");
  EXPECT_EQ(r.code, 1) << r.out;
  EXPECT_TRUE(has(r, "point cloud")) << r.out;
  EXPECT_FALSE(has(r, "Segmentation")) << r.out;
}

TEST(Cli, ServeRefusesBadSetupsWithOneLine) {
  std::ofstream(tmp("not_a_graph.trg")) << "hello";
  CliRun r = trg("serve --map " + kMap + " --graph " + tmp("not_a_graph.trg") + " --port 0");
  EXPECT_EQ(r.code, 1) << r.out;
  EXPECT_TRUE(has(r, "not a trg graph file")) << r.out;
  r = trg("serve --map " + kMap + " --sim /nonexistent-dir --port 0");
  EXPECT_EQ(r.code, 2) << r.out;
  std::filesystem::create_directories(tmp("empty_sim"));
  r = trg("serve --map " + kMap + " --sim " + tmp("empty_sim") + " --port 0");
  EXPECT_EQ(r.code, 1) << r.out;
  EXPECT_TRUE(has(r, "run.json")) << r.out;
  r = trg("serve --map " + kMap + " --start 500,500 --port 0");
  EXPECT_EQ(r.code, 1) << r.out;
  EXPECT_TRUE(has(r, "cannot build the graph")) << r.out;
}

// ---- issue 12: files -------------------------------------------------------------------------

namespace {
using trg_test::shell;

std::string folder(const std::string& name) { return trg_test::fresh_folder("cli", name); }

std::vector<std::string> names_in(const std::string& d) {
  std::vector<std::string> v;
  for (const auto& e : std::filesystem::directory_iterator(d)) v.push_back(e.path().filename().string());
  std::sort(v.begin(), v.end());
  return v;
}

/// An ESRI ASCII grid (GDAL reads it as a map): 20 m x 20 m of flat ground at 0.1 m; `walled`
/// adds a wall 50 m high and 0.6 m thick at x = 10 from y = 0 to y = 14 (a 6 m gap in the north).
std::string field_asc(const std::string& file, bool walled) {
  std::ofstream f(file);
  f << "ncols 200\nnrows 200\nxllcorner 0\nyllcorner 0\ncellsize 0.1\nNODATA_value -9999\n";
  for (int r = 0; r < 200; ++r) {
    const double y = 20.0 - (r + 0.5) * 0.1;
    for (int c = 0; c < 200; ++c) {
      const double x = (c + 0.5) * 0.1;
      f << (walled && std::abs(x - 10.0) <= 0.3 && y <= 14.0 ? "50" : "0") << (c + 1 < 200 ? " " : "\n");
    }
  }
  return file;
}

}  // namespace

TEST(Cli, AFullDiskOrAPlantedSymlinkNeverCostsAGoodFile) {
  const std::string d = folder("atomic");
  const std::string geojson = d + "/graph.geojson", victim = d + "/victim.txt";
  const std::string good = "{\"type\": \"FeatureCollection\", \"features\": []}\n";
  std::ofstream(geojson) << good;
  std::ofstream(victim) << "precious";
  // a "disk" with 16 KB room (ulimit -f in 512-byte blocks; SIGXFSZ ignored: writes fail with EFBIG)
  CliRun r = shell("trap '' XFSZ; ulimit -f 32; $TRG build --map " + kMap + " --start 25,25 --geojson " + geojson);
  EXPECT_EQ(r.code, 1) << r.out;
  EXPECT_TRUE(has(r, "cannot write '" + geojson + "'")) << r.out;
  EXPECT_TRUE(has(r, "File too large")) << r.out;
  EXPECT_EQ(slurp(geojson), good);
  EXPECT_EQ(names_in(d), (std::vector<std::string>{"graph.geojson", "victim.txt"}));  // no temporary left
  // the old .part bug: --save wrote through a symlink planted at NAME.part
  std::filesystem::create_symlink(victim, d + "/g.trg.part");
  r = trg("build --map " + kMap + " --start 25,25 --save " + d + "/g.trg");
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_EQ(slurp(victim), "precious");
  EXPECT_TRUE(std::filesystem::is_symlink(d + "/g.trg.part"));
  EXPECT_GT(std::filesystem::file_size(d + "/g.trg"), 1000000u);
}

TEST(Cli, AFailedPlanLeavesNoStaleFoundOutputs) {
  const std::string d = folder("noplan");
  const std::string outs = " --out " + d + "/p.json --out " + d + "/p.geojson --out " + d + "/p.csv --image " + d + "/p.png";
  CliRun r = trg("plan --map " + kMap + " --start 5,5 --goal 45,45" + outs);
  ASSERT_EQ(r.code, 0) << r.out;
  ASSERT_NE(slurp(d + "/p.json").find("\"status\": \"found\""), std::string::npos);
  const std::string found_png = slurp(d + "/p.png");
  // the same outputs for a goal off the map: exit 3, and every output says there is no path
  r = trg("plan --map " + kMap + " --start 5,5 --goal 45,145" + outs);
  EXPECT_EQ(r.code, 3) << r.out;
  const std::string json = slurp(d + "/p.json"), geojson = slurp(d + "/p.geojson");
  EXPECT_EQ(json.find("\"found\""), std::string::npos) << json;
  EXPECT_NE(json.find("\"status\": \"goal_off_map\""), std::string::npos) << json;
  EXPECT_NE(json.find("\"path\": []"), std::string::npos) << json;
  EXPECT_NE(json.find("\"message\": \""), std::string::npos) << json;
  EXPECT_NE(geojson.find("\"features\": []"), std::string::npos) << geojson;
  EXPECT_NE(geojson.find("\"status\": \"goal_off_map\""), std::string::npos) << geojson;
  EXPECT_EQ(slurp(d + "/p.csv"), "x,y,z,s,w\n");  // the header only: no path rows
  EXPECT_NE(slurp(d + "/p.png"), found_png);      // the picture of the failure
  EXPECT_TRUE(has(r, "wrote     " + d + "/p.json (no path: goal_off_map)")) << r.out;
}

TEST(Cli, OutputsThatAreInputsOrCannotBeWrittenAreRefusedBeforeAnyWork) {
  const std::string d = folder("guard");
  const std::string map = d + "/mapcopy.tif", png = d + "/height.png", g = d + "/g.trg";
  std::filesystem::copy_file(kMap, map);
  ASSERT_EQ(std::system(("gdal_translate -q -of PNG -ot Byte -scale " + kMap + " " + png).c_str()), 0);
  ASSERT_EQ(trg("build --map " + kMap + " --start 25,25 --save " + g).code, 0);
  std::filesystem::create_symlink(g, d + "/link.json");
  std::filesystem::create_directories(d + "/sim");
  std::filesystem::copy_file(png, d + "/sim/final.png");
  std::filesystem::create_directories(d + "/is_a_folder.csv");
  const std::string map_bytes = slurp(map), png_bytes = slurp(png), g_bytes = slurp(g);
  struct Case {
    std::string args, expect;
  } cases[] = {
      {"build --map " + map + " --start 25,25 --save " + map, "--save: '" + map + "' is the same file as the --map input"},
      {"build --map " + map + " --start 25,25 --image " + d + "/./mapcopy.tif", "same file as the --map input"},
      {"plan --map " + png + " --resolution 0.05 --z-range 0,1.4 --start 5,5 --goal 45,45 --image " + png,
       "--image: '" + png + "' is the same file as the --map input"},
      {"plan --map " + kMap + " --graph " + g + " --start 5,5 --goal 45,45 --out " + d + "/link.json",
       "same file as the --graph input"},
      {"sim --map " + d + "/sim/final.png --resolution 0.05 --start 5,25 --goal 45,5 --out " + d + "/sim",
       "same file as the --map input"},
      {"plan --map " + kMap + " --start 5,5 --goal 45,45 --out /nonexistent-dir/p.csv", "folder '/nonexistent-dir' does not exist"},
      {"plan --map " + kMap + " --start 5,5 --goal 45,45 --out " + d + "/is_a_folder.csv", "it is a folder"},
      {"plan --map " + kMap + " --start 5,5 --goal 45,45 --image " + d + "/p.jpg", "unknown output format (use .png)"},
      {"plan --map " + kMap + " --start 5,5 --goal 45,45 --out " + d + "/a.csv --out " + d + "/a.csv", "is also the --out output"},
      {"build --map " + kMap + " --start 25,25 --save " + d + "/g.bin", "unknown output format (use .trg)"},
      {"build --map " + kMap + " --start 25,25 --json /nonexistent-dir/g.json", "does not exist"},
      {"bench paper --map " + kMap + " --scenarios 2 --out " + g, "is not a folder"},
      {"bench scale --size 30 --image " + d + "/t.gif --out " + d, "unknown output format (use .png)"},
  };
  for (const Case& c : cases) {
    const CliRun r = trg(c.args);
    EXPECT_EQ(r.code, 2) << c.args << "\n" << r.out;
    EXPECT_TRUE(has(r, c.expect)) << c.args << "\nexpected '" << c.expect << "' in:\n" << r.out;
    EXPECT_FALSE(has(r, "map       ")) << "the map was loaded before the refusal: " << c.args << "\n" << r.out;
  }
  EXPECT_EQ(slurp(map), map_bytes);
  EXPECT_EQ(slurp(png), png_bytes);
  EXPECT_EQ(slurp(g), g_bytes);
  EXPECT_EQ(slurp(d + "/sim/final.png"), png_bytes);
}

TEST(Cli, GraphFromAnotherMapIsRefusedUnlessAllowedAndThenAvoidsTheWall) {
  const std::string d = folder("mismatch");
  const std::string plain = field_asc(d + "/plain.asc", false), walled = field_asc(d + "/walled.asc", true);
  CliRun r = trg("build --map " + plain + " --start 3,3 --save " + d + "/plain.trg");
  ASSERT_EQ(r.code, 0) << r.out;
  const std::string plan = "plan --map " + walled + " --graph " + d + "/plain.trg --start 3,3 --goal 17,3 --out " + d + "/p.csv";
  r = trg(plan);
  EXPECT_EQ(r.code, 1) << r.out;
  EXPECT_TRUE(has(r, "was built on another map")) << r.out;
  EXPECT_TRUE(has(r, "200 x 200 cells at 0.1 m")) << r.out;
  EXPECT_TRUE(has(r, "different heights")) << r.out;
  EXPECT_TRUE(has(r, "--allow-map-mismatch")) << r.out;
  EXPECT_FALSE(std::filesystem::exists(d + "/p.csv"));
  r = trg(plan + " --allow-map-mismatch");
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_TRUE(has(r, "recheck   against this map")) << r.out;
  EXPECT_TRUE(has(r, "dropped ")) << r.out;
  EXPECT_FALSE(has(r, "dropped 0 of")) << r.out;
  const auto pts = csv_xy(d + "/p.csv");
  ASSERT_GT(pts.size(), 2u);
  double y_max = 0;
  for (std::size_t k = 0; k + 1 < pts.size(); ++k)
    for (int s = 0; s <= 20; ++s) {
      const double u = s / 20.0, x = pts[k].first + u * (pts[k + 1].first - pts[k].first),
                   y = pts[k].second + u * (pts[k + 1].second - pts[k].second);
      EXPECT_FALSE(std::abs(x - 10.0) <= 0.3 && y <= 14.0) << "the path crosses the wall at (" << x << ", " << y << ")";
      y_max = std::max(y_max, y);
    }
  EXPECT_GT(y_max, 14.0);  // through the gap
}

TEST(Cli, SimAndBenchRefuseAbsurdOrHugeOptionsBeforeAnyWork) {
  const std::string sim = "sim --map " + kMap + " --start 5,25 --goal 45,5 --out " + tmp("sim_refused") + " ";
  struct Case {
    std::string args, expect;
    bool before_map = true;
  } cases[] = {
      {sim + "--sensor-radius 1.08e8", "--sensor-radius: 108000000: must be in (0, 10000] m"},
      {sim + "--sensor-radius 0", "--sensor-radius: 0: must be in (0, 10000] m"},
      {sim + "--sensor-radius 0.01", "--sensor-radius: 0.01 m: must be at least the map's resolution, 0.05 m", false},
      {sim + "--speed 1e9", "--speed: 1000000000: must be in (0, 10] m/s"},
      {sim + "--speed -1", "--speed: -1: must be in (0, 10] m/s"},
      {sim + "--time-limit 1e9", "--time-limit: 1000000000: must be in (0, 86400] s"},
      {sim + "--frame-period 0.001", "--frame-period: 0.001: must be in [0.1, 86400] s"},
      {sim + "--time-limit 86400 --frame-period 1", "--frame-period: 1: must be in [8.64, 86400] s"},
      {sim + "--frame-size 20000", "--frame-size"},
      {sim + "--add-wall 1,1,5,5,1e6", "--add-wall: '1,1,5,5,1e6': the height must be in [-1000, 1000] m"},
      {sim + "--heading inf", "--heading"},
      {"bench paper --map " + kMap + " --scenarios 100000", "--scenarios"},
      {"bench scale --size 30 --updates 100000", "--updates"},
  };
  for (const Case& c : cases) {
    const CliRun r = trg(c.args);
    EXPECT_EQ(r.code, 2) << c.args << "\n" << r.out;
    EXPECT_TRUE(has(r, c.expect)) << c.args << "\nexpected '" << c.expect << "' in:\n" << r.out;
    if (c.before_map) EXPECT_FALSE(has(r, "map       ")) << c.args << "\n" << r.out;
    EXPECT_FALSE(has(r, "outcome")) << c.args << "\n" << r.out;
  }
}

TEST(Cli, SimReplacesItsFramesOneByOneAndRemovesOnlyStaleOnes) {
  const std::string d = folder("sim_frames");
  const std::string sim = "sim --map " + kMap + " --prior full --start 5,25 --goal 45,5 --time-limit 3 --frame-size 64 --out " + d;
  CliRun r = trg(sim + " --frame-period 0.5");
  EXPECT_EQ(r.code, 3) << r.out;  // time limit
  const std::size_t first = names_in(d + "/frames").size();
  ASSERT_GE(first, 7u) << r.out;
  std::ofstream(d + "/frames/notes.png") << "mine";
  // a run that fails before it starts (the start is off the map: no path) keeps every earlier frame
  r = trg("sim --map " + kMap + " --prior full --start 60,25 --goal 45,5 --out " + d);
  EXPECT_EQ(r.code, 3) << r.out;
  EXPECT_TRUE(has(r, "off the map")) << r.out;
  EXPECT_EQ(names_in(d + "/frames").size(), first + 1);
  r = trg(sim + " --frame-period 1");
  EXPECT_EQ(r.code, 3) << r.out;
  // t = 0, 1, 2 and 3 (the end); the first run's frames 4 and later are gone, the user's file is not
  const auto names = names_in(d + "/frames");
  EXPECT_EQ(names, (std::vector<std::string>{"frame_0000.png", "frame_0001.png", "frame_0002.png", "frame_0003.png",
                                             "notes.png"}))
      << r.out;
  EXPECT_EQ(slurp(d + "/frames/notes.png"), "mine");
  EXPECT_EQ(names_in(d), (std::vector<std::string>{"figures.png", "final.png", "frames", "run.json", "trajectory.csv"}));
}

// --threads changes how fast the graph is built, not the graph: the saved graph files of a
// one-thread and a three-thread build are byte for byte the same.
TEST(Cli, BuildThreadsGiveTheSameGraphFile) {
  const CliRun one = trg("build --map " + kMap + " --start 25,25 --threads 1 --save " + tmp("t1.trg"));
  ASSERT_EQ(one.code, 0) << one.out;
  const CliRun three = trg("build --map " + kMap + " --start 25,25 --threads 3 --save " + tmp("t3.trg"));
  ASSERT_EQ(three.code, 0) << three.out;
  const auto slurp = [](const std::string& f) {
    std::ifstream in(f, std::ios::binary);
    return std::string(std::istreambuf_iterator<char>(in), {});
  };
  const std::string a = slurp(tmp("t1.trg")), b = slurp(tmp("t3.trg"));
  EXPECT_GT(a.size(), 100000u);
  EXPECT_TRUE(a == b) << "the graph files differ";
  EXPECT_EQ(trg("build --map " + kMap + " --start 25,25 --threads 999").code, 2);
}

// A big map and no prebuilt graph: trg plan builds a corridor round the query, widens it when
// the way round a wall leaves it, and --full-build / --build-radius say what they build.
TEST(Cli, BigMapsGetACorridorRoundTheQuery) {
  // 250 m x 250 m at 0.1 m (6.25 M cells, above the corridor threshold), flat, with a 1 m wall
  // across x = 40 from y = 100 to y = 150
  const std::string make = "/usr/bin/python3 -c \"import numpy as np; from osgeo import gdal; "
                           "z = np.zeros((2500, 2500), np.float32); "
                           "z[1000:1500, 398:402] = 1.0; "  // rows from the north: y = 250 - 0.1 r
                           "ds = gdal.GetDriverByName('GTiff').Create('" + tmp("big.tif") + "', 2500, 2500, 1, gdal.GDT_Float32); "
                           "ds.SetGeoTransform((0, 0.1, 0, 250, 0, -0.1)); ds.GetRasterBand(1).WriteArray(z); ds = None\"";
  ASSERT_EQ(std::system(make.c_str()), 0);
  const std::string big = tmp("big.tif");
  const CliRun open = trg("plan --map " + big + " --start 20,20 --goal 60,20");
  ASSERT_EQ(open.code, 0) << open.out;
  EXPECT_TRUE(has(open, "a corridor round the query")) << open.out;
  EXPECT_FALSE(has(open, "widening")) << open.out;
  const CliRun walled = trg("plan --map " + big + " --start 20,125 --goal 60,125");
  ASSERT_EQ(walled.code, 0) << walled.out;
  EXPECT_TRUE(has(walled, "widening")) << walled.out;
  EXPECT_TRUE(has(walled, "a corridor round the query")) << walled.out;
  const CliRun bounded = trg("plan --map " + big + " --start 20,125 --goal 60,125 --build-radius 25");
  EXPECT_EQ(bounded.code, 3) << bounded.out;  // the way round the wall is more than 25 m from the start
  EXPECT_TRUE(has(bounded, "--build-radius")) << bounded.out;
  EXPECT_EQ(trg("plan --map " + big + " --start 20,125 --goal 60,125 --build-radius 25 --full-build").code, 2);
  // a corridor cut short by the node bound is not widened (a wider one stops at the same bound)
  const CliRun capped = trg("plan --map " + big + " --start 20,125 --goal 60,125 --max-nodes 500");
  EXPECT_EQ(capped.code, 3) << capped.out;
  EXPECT_TRUE(has(capped, "cut short by max_nodes: not widened")) << capped.out;
  EXPECT_FALSE(has(capped, "widening")) << capped.out;
  std::filesystem::remove(big);
}

// trg serve follows plan's rule for a graph built on another map: refused, naming the option
// that re-checks it, before it listens
TEST(Cli, ServeRefusesAGraphFromAnotherMap) {
  ASSERT_EQ(trg("build --map " + kMap + " --start 25,25 --save " + tmp("olinda.trg")).code, 0);
  const CliRun r = trg("serve --map " + std::string(TRG_DATA_DIR) + "/luxembourg_50m.tif --graph " + tmp("olinda.trg") + " --port 0");
  EXPECT_EQ(r.code, 1) << r.out;
  EXPECT_TRUE(has(r, "--allow-map-mismatch")) << r.out;
  EXPECT_FALSE(has(r, "listening")) << r.out;
}

// A map whose file name is not UTF-8 (0xFF): every JSON output replaces the byte with U+FFFD
// instead of dying in nlohmann's type_error.316 after the work (which left a 0-byte run.json).
TEST(Cli, JsonOutputsOfANonUtf8MapNameAreWrittenWithTheByteReplaced) {
  const std::string d = folder("utf8");
  const std::string map = d + "/bad\xff.tif";
  std::filesystem::copy_file(kMap, map, std::filesystem::copy_options::overwrite_existing);
  const std::string u_fffd = "\xEF\xBF\xBD";
  CliRun r = trg("sim --map '" + map + "' --prior full --start 5,25 --goal 45,5 --time-limit 2 --frame-period 1 --frame-size 64 --out " +
                 d + "/run");
  EXPECT_EQ(r.code, 3) << r.out;  // the time limit, not an exception
  EXPECT_FALSE(has(r, "type_error")) << r.out;
  const std::string run = slurp(d + "/run/run.json");
  EXPECT_NE(run.find("bad" + u_fffd + ".tif"), std::string::npos) << run.substr(0, 400);
  r = trg("plan --map '" + map + "' --start 5,25 --goal 45,5 --out " + d + "/p.json --out " + d + "/p.geojson");
  EXPECT_EQ(r.code, 0) << r.out;
  EXPECT_FALSE(has(r, "type_error")) << r.out;
  EXPECT_GT(std::filesystem::file_size(d + "/p.json"), 100u);
  EXPECT_GT(std::filesystem::file_size(d + "/p.geojson"), 100u);
}
