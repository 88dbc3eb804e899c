#include <gtest/gtest.h>

#include "trg/params.hpp"

using namespace trg;

TEST(Params, DefaultsAreThoseOfTableOne) {
  const Params p;
  EXPECT_DOUBLE_EQ(p.r_robot, 0.3);
  EXPECT_DOUBLE_EQ(p.r_exp, 0.6);
  EXPECT_DOUBLE_EQ(p.h_max, 0.16);
  EXPECT_DOUBLE_EQ(p.gamma, 0.2);
  EXPECT_DOUBLE_EQ(p.safety_factor, 3.0);
  EXPECT_NO_THROW(p.validate());
}

namespace {
std::string error_of(const Params& p) {
  try {
    p.validate();
  } catch (const ParamError& e) {
    return e.what();
  }
  return "";
}
}  // namespace

TEST(Params, OutOfRangeValuesAreRefusedNamingTheField) {
  struct Case {
    const char* field;
    void (*set)(Params&);
  };
  const Case cases[] = {
      {"r_robot", [](Params& p) { p.r_robot = 0.0; }},
      {"r_robot", [](Params& p) { p.r_robot = -0.3; }},
      {"r_exp", [](Params& p) { p.r_exp = 0.3; }},  // must exceed r_robot
      {"h_max", [](Params& p) { p.h_max = 0.0; }},
      {"gamma", [](Params& p) { p.gamma = 1.5; }},
      {"gamma", [](Params& p) { p.gamma = -0.1; }},
      {"safety_factor", [](Params& p) { p.safety_factor = -1.0; }},
      {"samples_per_expansion", [](Params& p) { p.samples_per_expansion = 0; }},
      {"min_known_fraction", [](Params& p) { p.min_known_fraction = 0.0; }},
      {"min_known_fraction", [](Params& p) { p.min_known_fraction = 1.1; }},
      {"max_nodes", [](Params& p) { p.max_nodes = 0; }},
      {"smoothing_window", [](Params& p) { p.smoothing_window = 4; }},
      {"smoothing_step", [](Params& p) { p.smoothing_step = 0.0; }},
      {"h_max", [](Params& p) { p.h_max = std::numeric_limits<double>::quiet_NaN(); }},
  };
  for (const Case& c : cases) {
    Params p;
    c.set(p);
    const std::string msg = error_of(p);
    EXPECT_NE(msg.find(c.field), std::string::npos) << "field " << c.field << " got: '" << msg << "'";
  }
}

TEST(Params, BoundaryValuesAreAccepted) {
  Params p;
  p.gamma = 0.0;
  p.safety_factor = 0.0;
  EXPECT_NO_THROW(p.validate());
  p.gamma = 1.0;
  p.min_known_fraction = 1.0;
  p.smoothing_window = 1;
  EXPECT_NO_THROW(p.validate());
}
