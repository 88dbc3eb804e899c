// End-to-end tests of the `trg` command's ground options for point clouds (--ground,
// --ground-quantile, --ground-window/-slope/-threshold/-max-threshold, --min-points): a cloud
// with a tree crown over cells without ground and one point per cell elsewhere (a voxel-filtered
// map), the summary line that says how the ground was found, and every bad value refused before
// the cloud is read, naming the option.
#include <gtest/gtest.h>

#include "cli_harness.hpp"
#include <sys/wait.h>
#include <unistd.h>

#include <array>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>
#include <string>

namespace {
using trg_test::CliRun;
using trg_test::has;
using trg_test::slurp;
using trg_test::trg;

std::string tmp(const std::string& name) { return trg_test::scratch("cli_ground", name); }

// 12 m x 12 m gently sloped ground at 0.1 m cells, one point per cell (inner 90 % of the cell),
// and a crown 1 m across, 3-5 m up, 6 points per cell, over cells that have no ground return.
const std::string& cloud() {
  static const std::string pcd = [] {
    const std::string f = tmp("crown.pcd");
    std::mt19937 rng(5);
    std::uniform_real_distribution<double> in(0.05, 0.95), up(3.0, 5.0);
    std::ostringstream pts;
    int n = 0;
    const auto ground = [](double x, double y) { return 0.03 * x + 0.02 * y; };
    for (int r = 0; r < 120; ++r)
      for (int c = 0; c < 120; ++c) {
        const bool crown = c >= 80 && c < 90 && r >= 80 && r < 90;  // x, y in [8, 9)
        for (int k = 0; k < (crown ? 6 : 1); ++k) {
          const double x = (c + in(rng)) * 0.1, y = (r + in(rng)) * 0.1;
          pts << x << ' ' << y << ' ' << ground(x, y) + (crown ? up(rng) : 0.0) << '\n';
          ++n;
        }
      }
    std::ofstream(f) << "# .PCD v0.7\nVERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH " << n
                     << "\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS " << n << "\nDATA ascii\n"
                     << pts.str();
    return f;
  }();
  return pcd;
}

// The "map" line's ground note, and the height range of the "map" summary line.
std::string ground_line(const CliRun& r) {
  const auto at = r.out.find("ground: ");
  return at == std::string::npos ? "" : r.out.substr(at, r.out.find('\n', at) - at);
}
double z_max(const CliRun& r) {
  const auto at = r.out.find("z [");
  if (at == std::string::npos) return NAN;
  double lo = NAN, hi = NAN;
  std::sscanf(r.out.c_str() + at, "z [%lf, %lf]", &lo, &hi);
  return hi;
}
}  // namespace

// The default (morphological, min_points from the density) makes a map of a one-point-per-cell
// cloud and keeps the crown out of it; --ground quantile puts the crown in (z up to 5 m);
// --ground-window 0.5 is narrower than the crown, which then stays. The summary says which.
TEST(CliGround, MethodsAndTheSummaryLine) {
  const std::string common = " --map " + cloud() + " --resolution 0.1 --start 2,2 --goal 10,10";
  CliRun r = trg("plan" + common);
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_TRUE(has(r, "ground: morphological filter (windows up to 2 m, slope 1, threshold 0.15-0.5 m)")) << r.out;
  EXPECT_TRUE(has(r, "min_points 1 (from the density: 1 points in the median cell)")) << r.out;
  EXPECT_TRUE(has(r, "14300 of 14900 points")) << ground_line(r);  // 600 crown points dropped
  EXPECT_LT(z_max(r), 0.7) << r.out;

  r = trg("plan" + common + " --ground quantile");
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_TRUE(has(r, "ground: per-cell quantile (no filter): 14900 of 14900 points")) << r.out;
  EXPECT_GT(z_max(r), 3.0) << r.out;

  r = trg("plan" + common + " --ground-window 0.5");
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_TRUE(has(r, "windows up to 0.5 m")) << r.out;
  EXPECT_GT(z_max(r), 3.0) << r.out;

  r = trg("plan" + common + " --ground MORPHOLOGICAL --ground-quantile 0 --min-points 1");
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_TRUE(has(r, "height their 0 quantile; min_points 1 (set)")) << r.out;
}

// Bad values exit 2 naming the option, before the map is read (a missing cloud file would
// otherwise be the error); a cloud in which no cell reaches --min-points says what to set.
TEST(CliGround, BadValuesAreRefusedNamingTheOption) {
  const std::string missing = " --map " + tmp("no_such.pcd") + " --resolution 0.1 --start 2,2 --goal 10,10";
  for (const auto& [args, option] : std::vector<std::pair<std::string, std::string>>{
           {"--ground lowest", "--ground"},
           {"--ground-quantile 1.5", "--ground-quantile"},
           {"--ground-quantile -0.1", "--ground-quantile"},
           {"--ground-window 0", "--ground-window"},
           {"--ground-slope -1", "--ground-slope"},
           {"--ground-threshold 0", "--ground-threshold"},
           {"--ground-max-threshold 0.1", "--ground-max-threshold"},  // below the 0.15 m threshold
           {"--ground-threshold 0.3 --ground-max-threshold 0.2", "--ground-max-threshold"}}) {
    const CliRun r = trg("plan" + missing + " " + args);
    EXPECT_EQ(r.code, 2) << args << "\n" << r.out;
    EXPECT_TRUE(has(r, option)) << args << "\n" << r.out;
    EXPECT_FALSE(has(r, "no_such.pcd': no such file")) << args << "\n" << r.out;
  }
  const CliRun r = trg("plan --map " + cloud() + " --resolution 0.1 --start 2,2 --goal 10,10 --min-points 8");
  EXPECT_EQ(r.code, 2) << r.out;
  EXPECT_TRUE(has(r, "--min-points")) << r.out;
  EXPECT_TRUE(has(r, "no cell has 8 or more ground points")) << r.out;
  EXPECT_TRUE(has(r, "set min_points to 1")) << r.out;
}
