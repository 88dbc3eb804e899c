#include <gtest/gtest.h>

#include <cmath>

#include "terrains.hpp"
#include "trg/terrain.hpp"

using namespace trg;

TEST(ElevationMap, WorldCellConversionFollowsTheDrawnConvention) {
  ElevationMap m(4, 6, 0.5, 10.0, 20.0);  // x in [10, 13], y in [18, 20]
  EXPECT_DOUBLE_EQ(m.x_max(), 13.0);
  EXPECT_DOUBLE_EQ(m.y_min(), 18.0);
  // row 0 is the northern-most row, column 0 the western-most
  const Cell nw = m.cell_of({10.1, 19.9});
  EXPECT_EQ(nw.row, 0);
  EXPECT_EQ(nw.col, 0);
  const Cell se = m.cell_of({12.9, 18.1});
  EXPECT_EQ(se.row, 3);
  EXPECT_EQ(se.col, 5);
  const Point2 c = m.center_of({1, 2});
  EXPECT_DOUBLE_EQ(c.x, 11.25);
  EXPECT_DOUBLE_EQ(c.y, 19.25);
  const Cell back = m.cell_of(c);
  EXPECT_EQ(back.row, 1);
  EXPECT_EQ(back.col, 2);
  EXPECT_FALSE(m.contains(Point2{9.99, 19.0}));
  EXPECT_FALSE(m.contains(Point2{11.0, 20.01}));
  EXPECT_FALSE(m.contains(Point2{std::nan(""), 19.0}));
  EXPECT_FALSE(m.contains(Point2{1e300, 19.0}));
}

TEST(ElevationMap, UnknownAndInfiniteHeightsAreUnknown) {
  std::vector<float> h = {1.0f, std::nanf(""), INFINITY, -INFINITY};
  ElevationMap m(2, 2, 1.0, 0.0, 2.0, h);
  EXPECT_EQ(m.known_count(), 1u);
  EXPECT_TRUE(m.known({0.5, 1.5}));
  EXPECT_FALSE(m.known({1.5, 1.5}));
  EXPECT_TRUE(std::isnan(m.height_at({0.5, 0.5})));
  EXPECT_TRUE(std::isnan(m.height_at({5.0, 5.0})));  // off the map
  const auto [lo, hi] = m.height_range();
  EXPECT_FLOAT_EQ(lo, 1.0f);
  EXPECT_FLOAT_EQ(hi, 1.0f);
}

TEST(ElevationMap, RejectsBadGeometryWithAClearMessage) {
  EXPECT_THROW(ElevationMap(0, 5, 0.1), std::invalid_argument);
  EXPECT_THROW(ElevationMap(5, 5, 0.0), std::invalid_argument);
  EXPECT_THROW(ElevationMap(5, 5, -1.0), std::invalid_argument);
  EXPECT_THROW(ElevationMap(5, 5, std::nan("")), std::invalid_argument);
  EXPECT_THROW(ElevationMap(2, 2, 1.0, 0, 0, std::vector<float>(3)), std::invalid_argument);
  try {
    ElevationMap(5, 5, -1.0);
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("resolution"), std::string::npos);
  }
}

TEST(TestTerrains, TiltedPlaneHasTheRequestedSlope) {
  const double theta = 0.2;
  const ElevationMap m = test::tilted_plane(theta, 0.0, 4.0, 0.05);
  const Cell c = m.cell_of({2.0, 2.0});
  const float dz = m.at(c.row, c.col + 10) - m.at(c.row, c.col);
  EXPECT_NEAR(dz / 0.5, std::tan(theta), 1e-5);
}

TEST(ElevationMap, CropKeepsTheGridAndClipsToTheMap) {
  ElevationMap m(10, 20, 0.5, 100.0, 50.0);  // x [100, 110], y [45, 50]
  for (int r = 0; r < 10; ++r)
    for (int c = 0; c < 20; ++c) m.at(r, c) = static_cast<float>(100 * r + c);
  const ElevationMap w = m.crop({101.0, 46.0, 102.0, 47.0});  // centres 101.25, 101.75 / 46.25, 46.75
  EXPECT_EQ(w.cols(), 2);
  EXPECT_EQ(w.rows(), 2);
  EXPECT_DOUBLE_EQ(w.x_min(), 101.0);
  EXPECT_DOUBLE_EQ(w.y_max(), 47.0);
  EXPECT_FLOAT_EQ(w.height_at({101.3, 46.9}), m.height_at({101.3, 46.9}));
  EXPECT_FLOAT_EQ(w.height_at({101.9, 46.1}), m.height_at({101.9, 46.1}));
  const ElevationMap edge = m.crop({108.0, 44.0, 120.0, 46.0});  // clipped to the map
  EXPECT_DOUBLE_EQ(edge.x_max(), 110.0);
  EXPECT_DOUBLE_EQ(edge.y_min(), 45.0);
  EXPECT_THROW(m.crop({0, 0, 1, 1}), std::invalid_argument);
}
