// Attack pass on the command-line options added with issues 15 and 16: options accepted and then
// silently doing nothing. Each case is an end-to-end run of the built `trg`; what is asserted is
// that the command names the option it cannot honour (a usage error, exit 2), before any work.
//
// These four fail on the commit that adds them (the defects they describe); tests/CMakeLists.txt
// registers them with WILL_FAIL until apps/trg/main.cpp refuses the options, then that property
// goes.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <string>

#include "cli_harness.hpp"

namespace {
using trg_test::has;
using trg_test::kOlinda;
using trg_test::scratch;
using trg_test::trg;

std::string keep_out_square(const std::string& name) {
  const std::string f = scratch("attack_opts", name);
  std::ofstream(f) << R"({"type":"Polygon","coordinates":[[[20,20],[25,20],[25,25],[20,25],[20,20]]]})";
  return f;
}
}  // namespace

// --zones-at T says when the --keep-out/--allowed-area/--avoid zones come into force; with no zone
// at all it is accepted and the run goes on as if it were not given.
TEST(CliAttackOptions, ZonesAtWithoutAnyZoneIsAUsageError) {
  const std::string out = scratch("attack_opts", "sim_nozones");
  const auto r = trg("sim --map " + kOlinda + " --start 10,10 --goal 40,40 --zones-at 5 --frame-period 0 --out " + out);
  std::filesystem::remove_all(out);
  EXPECT_EQ(r.code, 2) << r.out;
  EXPECT_TRUE(has(r, "--zones-at")) << r.out;
}

// --zones-at beyond --time-limit: the zones can never come into force; the run spent its whole
// time limit without them (exit 3, time_limit) and said nothing about it.
TEST(CliAttackOptions, ZonesAtBeyondTheTimeLimitIsAUsageError) {
  const std::string ko = keep_out_square("late.geojson");
  const std::string out = scratch("attack_opts", "sim_late");
  const auto r = trg("sim --map " + kOlinda + " --start 10,10 --goal 40,40 --keep-out " + ko +
                     " --zones-at 50 --time-limit 10 --frame-period 0 --out " + out);
  std::filesystem::remove_all(out);
  std::filesystem::remove(ko);
  EXPECT_EQ(r.code, 2) << r.out;
  EXPECT_TRUE(has(r, "--zones-at")) << r.out;
  EXPECT_TRUE(has(r, "--time-limit")) << r.out;
}

// The ground options are for point clouds; on a GeoTIFF they are accepted and ignored, even a set
// a cloud would refuse (--ground-threshold 1 above --ground-max-threshold 0.5), while --z-range on
// a cloud is refused. Either refusing them or saying they were ignored names the option.
TEST(CliAttackOptions, GroundOptionsOnARasterMapAreNamed) {
  const auto r = trg("build --map " + kOlinda + " --start 10,10 --ground-window 5 --ground-threshold 1 --ground-max-threshold 0.5");
  EXPECT_TRUE(has(r, "--ground-window")) << r.out;
}

// --robot "" is taken as no --robot (the default profile, no 'profile' line) instead of the
// usage error any other unknown name gets.
TEST(CliAttackOptions, AnEmptyRobotNameIsRefusedAsAnyUnknownOne) {
  const auto r = trg("plan --map " + kOlinda + " --start 10,10 --goal 40,40 --robot ''");
  EXPECT_EQ(r.code, 2) << r.out;
  EXPECT_TRUE(has(r, "--robot")) << r.out;
}
