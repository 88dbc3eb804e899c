// Attack pass regression test: the cells-per-point bound of a point cloud counted repeated
// points, so a 546 KB binary_compressed PCD of 4e6 points on two corners made a 2.6e8-cell map
// (2.2 GB); and a second pass spread the repeats one block apart. Distinct cells are counted.
#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "trg/pointcloud.hpp"

using namespace trg;

namespace {

io::PointCloudOptions quantile(double res) {
  io::PointCloudOptions o;
  o.resolution = res;
  o.min_points = 1;
  o.ground_method = io::GroundMethod::Quantile;
  return o;
}

std::string error_of(const std::vector<Point3>& pts, const io::PointCloudOptions& o) {
  try {
    io::elevation_from_points(pts, o);
  } catch (const std::exception& e) {
    return e.what();
  }
  return {};
}

}  // namespace

TEST(PointCloudDuplicates, RepeatedPointsDoNotBuyAHugeMostlyEmptyMap) {
  // 400,000 points, all on two corners 4000 m apart at 1 m: 1.6e7 cells, 40 per point counted,
  // but the points fill 2 cells: refused naming the distinct cells
  std::vector<Point3> pts;
  for (int i = 0; i < 200000; ++i) pts.push_back({0.2, 0.2, 0.0}), pts.push_back({3999.7, 3999.7, 0.0});
  const std::string m = error_of(pts, quantile(1.0));
  EXPECT_NE(m.find("400000 points (on 2 distinct cells)"), std::string::npos) << m;
  EXPECT_NE(m.find("more than max_cells_per_point = 64"), std::string::npos) << m;
  // the second attack pass: each point of a 200 x 200 lattice 0.5 m apart repeated 64 times, at
  // 1 cm: 1e8 cells for 2.56e6 points (39 a point; 64 per 8 x 8-cell block passed), on 40,000
  // distinct cells (2,500 a cell): refused
  std::vector<Point3> lattice;
  lattice.reserve(200 * 200 * 64);
  for (int y = 0; y < 200; ++y)
    for (int x = 0; x < 200; ++x)
      for (int k = 0; k < 64; ++k) lattice.push_back({0.005 + 0.5 * x, 0.005 + 0.5 * y, 0.0});
  const std::string l = error_of(lattice, quantile(0.01));
  EXPECT_NE(l.find("2560000 points (on 40000 distinct cells)"), std::string::npos) << l;
  // a sparse cloud that is spread, one point every 7 m on 3400 m (49 cells a point): made
  std::vector<Point3> spread;
  for (int y = 0; y < 486; ++y)
    for (int x = 0; x < 486; ++x) spread.push_back({0.5 + 7.0 * x, 0.5 + 7.0 * y, 1.0});
  const ElevationMap map = io::elevation_from_points(spread, quantile(1.0));
  EXPECT_GT(static_cast<double>(map.rows()) * map.cols(), 1e7);
  EXPECT_EQ(map.known_count(), spread.size());
}
