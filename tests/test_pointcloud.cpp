// Elevation maps from point clouds: the per-cell statistic, grid and extent, hole filling,
// errors, the progressive morphological filter (analytic cases, density rule, options,
// determinism, PCL's filter), .pcd/.ply files (PCL), and a cloud sampled from the bundled olinda terrain that
// must give back the terrain and the same planned path.
#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <functional>
#include <fstream>
#include <limits>
#include <random>
#include <string>
#include <vector>

#ifdef TRG_HAVE_PCL
#include <pcl/io/pcd_io.h>
#include <pcl/io/ply_io.h>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>
#endif
#ifdef TRG_HAVE_PCL_SEGMENTATION
#include <pcl/segmentation/approximate_progressive_morphological_filter.h>
#endif

#include "trg/io.hpp"
#include "trg/pointcloud.hpp"
#include "trg/trg.hpp"
#include "dem_surface.hpp"

using namespace trg;
namespace fs = std::filesystem;

namespace {
const double kNaN = std::numeric_limits<double>::quiet_NaN();

std::string tmp(const std::string& name) { return (fs::path(::testing::TempDir()) / ("trg_pc_" + std::to_string(::getpid()) + "_" + name)).string(); }

const ElevationMap& olinda() {
  static const ElevationMap m = io::load_raster(std::string(TRG_DATA_DIR) + "/olinda_50m.tif");
  return m;
}

io::PointCloudOptions opts(double res, int min_points = 3, double q = 0.1, int fill = 0) {
  io::PointCloudOptions o;
  o.resolution = res;
  o.min_points = min_points;
  o.ground_quantile = q;
  o.fill_holes = fill;
  o.ground_method = io::GroundMethod::Quantile;  // these tests are of the per-cell statistic
  return o;
}

// the terrain surface the clouds are sampled from (tests/dem_surface.hpp)
using trg_test::dem_surface;

// A cloud sampled from a map: `per_cell` ground points per cell (uniform in the cell's inner
// 90 %, z on the bilinear surface plus Gaussian noise sigma), and in the canopy box `canopy_per_cell`
// more points 2-10 m above the ground. `dropout` of the cells get only one point (too few).
struct CloudSpec {
  int per_cell = 4;
  double sigma = 0.01;
  Box canopy{10.0, 30.0, 30.0, 45.0};
  int canopy_per_cell = 6;
  double dropout = 0.002;
  unsigned seed = 7;
};

std::vector<double> sample_cloud(const ElevationMap& m, const CloudSpec& s) {
  std::mt19937 rng(s.seed);
  std::uniform_real_distribution<double> in_cell(0.05, 0.95), unit(0.0, 1.0), above(2.0, 10.0);
  std::normal_distribution<double> noise(0.0, s.sigma);
  std::vector<double> xyz;
  xyz.reserve(static_cast<std::size_t>(m.rows()) * m.cols() * (s.per_cell + 1) * 3);
  const double res = m.resolution();
  for (int r = 0; r < m.rows(); ++r)
    for (int c = 0; c < m.cols(); ++c) {
      const double x0 = m.x_min() + c * res, y0 = m.y_max() - (r + 1) * res;
      const bool drop = unit(rng) < s.dropout;
      const int n = drop ? 1 : s.per_cell;
      for (int k = 0; k < n; ++k) {
        const double x = x0 + in_cell(rng) * res, y = y0 + in_cell(rng) * res;
        xyz.insert(xyz.end(), {x, y, dem_surface(m, x, y) + noise(rng)});
      }
      if (!drop && s.canopy.contains(m.center_of({r, c})))
        for (int k = 0; k < s.canopy_per_cell; ++k) {
          const double x = x0 + in_cell(rng) * res, y = y0 + in_cell(rng) * res;
          xyz.insert(xyz.end(), {x, y, dem_surface(m, x, y) + above(rng)});
        }
    }
  return xyz;
}

const std::vector<double>& olinda_cloud() {
  static const std::vector<double> xyz = sample_cloud(olinda(), CloudSpec{});
  return xyz;
}

double quantile_of(std::vector<double> v, double q) {
  std::sort(v.begin(), v.end());
  return v[static_cast<std::size_t>(std::min<double>(v.size() - 1, std::floor(q * (v.size() - 1))))];
}

// Max over the densified points of a of the distance to the polyline b (xy).
double directed_hausdorff(const std::vector<Point3>& a, const std::vector<Point3>& b) {
  const auto dist_to_b = [&](double x, double y) {
    double best = std::numeric_limits<double>::infinity();
    for (std::size_t k = 1; k < b.size(); ++k) {
      const double ax = b[k - 1].x, ay = b[k - 1].y, dx = b[k].x - ax, dy = b[k].y - ay;
      const double l2 = dx * dx + dy * dy;
      const double t = l2 > 0 ? std::clamp(((x - ax) * dx + (y - ay) * dy) / l2, 0.0, 1.0) : 0.0;
      best = std::min(best, std::hypot(x - ax - t * dx, y - ay - t * dy));
    }
    return best;
  };
  double worst = 0.0;
  for (std::size_t k = 1; k < a.size(); ++k) {
    const int steps = std::max(1, static_cast<int>(std::hypot(a[k].x - a[k - 1].x, a[k].y - a[k - 1].y) / 0.1));
    for (int i = 0; i <= steps; ++i) {
      const double t = static_cast<double>(i) / steps;
      worst = std::max(worst, dist_to_b(a[k - 1].x + t * (a[k].x - a[k - 1].x), a[k - 1].y + t * (a[k].y - a[k - 1].y)));
    }
  }
  return worst;
}
double hausdorff(const std::vector<Point3>& a, const std::vector<Point3>& b) {
  return std::max(directed_hausdorff(a, b), directed_hausdorff(b, a));
}

template <class F>
std::string error_of(F f) {
  try {
    f();
  } catch (const io::IoError& e) {
    return e.what();
  }
  return "(no IoError)";
}

void expect_same_map(const ElevationMap& a, const ElevationMap& b, double tol = 0.0) {
  ASSERT_EQ(a.rows(), b.rows());
  ASSERT_EQ(a.cols(), b.cols());
  EXPECT_DOUBLE_EQ(a.resolution(), b.resolution());
  EXPECT_NEAR(a.x_min(), b.x_min(), 1e-9);
  EXPECT_NEAR(a.y_max(), b.y_max(), 1e-9);
  std::size_t differ = 0;
  for (std::size_t i = 0; i < a.heights().size(); ++i) {
    const float u = a.heights()[i], v = b.heights()[i];
    if (std::isnan(u) != std::isnan(v) || (!std::isnan(u) && std::abs(u - v) > tol)) ++differ;
  }
  EXPECT_EQ(differ, 0u);
}
}  // namespace

// --- the statistic, the grid ---------------------------------------------------------------

TEST(PointCloudStatistic, LowQuantileByLinearInterpolation) {
  // one cell (0.5 m) with z = 0, 1, ..., 9 given in a shuffled order
  std::vector<Point3> pts;
  const int order[10] = {7, 2, 9, 0, 5, 3, 8, 1, 6, 4};
  for (int k : order) pts.push_back({0.2 + 0.01 * k, 0.2, static_cast<double>(k)});
  const auto h = [&](double q) { return io::elevation_from_points(pts, opts(0.5, 3, q)).at(0, 0); };
  EXPECT_FLOAT_EQ(h(0.1), 0.9f);  // q (n-1) = 0.9: between the lowest and second lowest
  EXPECT_FLOAT_EQ(h(0.0), 0.0f);  // the minimum
  EXPECT_FLOAT_EQ(h(0.5), 4.5f);  // the median
  EXPECT_FLOAT_EQ(h(1.0), 9.0f);  // the maximum
  // the default ignores canopy: 3 ground points at 1.0 m and 7 points 5 m above them
  std::vector<Point3> canopy;
  for (int k = 0; k < 3; ++k) canopy.push_back({0.1 + 0.1 * k, 0.1, 1.0});
  for (int k = 0; k < 7; ++k) canopy.push_back({0.05 + 0.05 * k, 0.3, 6.0 + 0.1 * k});
  EXPECT_FLOAT_EQ(io::elevation_from_points(canopy, opts(0.5)).at(0, 0), 1.0f);
}

TEST(PointCloudStatistic, CellsWithTooFewPointsAreUnknown) {
  // cell (0,0): 3 points, cell (0,1): 2 points, with min_points 3
  const std::vector<Point3> pts = {{0.1, 0.9, 1}, {0.2, 0.8, 2}, {0.3, 0.7, 3}, {1.1, 0.9, 5}, {1.2, 0.6, 6}};
  const ElevationMap m = io::elevation_from_points(pts, opts(1.0));
  ASSERT_EQ(m.cols(), 2);
  ASSERT_EQ(m.rows(), 1);
  EXPECT_FLOAT_EQ(m.at(0, 0), 1.2f);
  EXPECT_TRUE(std::isnan(m.at(0, 1)));
  EXPECT_FLOAT_EQ(io::elevation_from_points(pts, opts(1.0, 2)).at(0, 1), 5.1f);
}

TEST(PointCloudGrid, ExtentIsTheBoundingBoxSnappedToTheGridAndRowZeroIsNorth) {
  // x in [0.23, 1.07], y in [-0.45, 0.32] at 0.1 m -> x [0.2, 1.1], y [-0.5, 0.4]
  const std::vector<Point3> pts = {{0.23, 0.32, 5.0}, {1.07, -0.45, 1.0}, {0.55, 0.0, 2.0}};
  const ElevationMap m = io::elevation_from_points(pts, opts(0.1, 1));
  EXPECT_NEAR(m.x_min(), 0.2, 1e-12);
  EXPECT_NEAR(m.y_max(), 0.4, 1e-12);
  EXPECT_EQ(m.cols(), 9);
  EXPECT_EQ(m.rows(), 9);
  EXPECT_NEAR(m.x_max(), 1.1, 1e-12);
  EXPECT_NEAR(m.y_min(), -0.5, 1e-12);
  EXPECT_FLOAT_EQ(m.at(0, 0), 5.0f);  // the northern-most, western-most point
  EXPECT_FLOAT_EQ(m.at(8, 8), 1.0f);
  EXPECT_FLOAT_EQ(m.height_at({0.55, 0.0}), 2.0f);
  EXPECT_EQ(m.known_count(), 3u);
  // a point exactly on a grid line at the east or south edge gets its own column / row
  const ElevationMap e = io::elevation_from_points(std::vector<Point3>{{0.0, 0.0, 1.0}, {1.0, 1.0, 2.0}}, opts(0.5, 1));
  EXPECT_EQ(e.cols(), 3);
  EXPECT_EQ(e.rows(), 3);
  EXPECT_FLOAT_EQ(e.height_at({0.0, 0.0}), 1.0f);
  EXPECT_FLOAT_EQ(e.height_at({1.0, 1.0}), 2.0f);
}

TEST(PointCloudGrid, BoundsFixTheExtentAndDropOutsidePoints) {
  const std::vector<Point3> pts = {{0.5, 0.5, 1.0}, {1.5, 1.5, 2.0}, {9.0, 9.0, 3.0}, {kNaN, 1.0, 1.0}};
  io::PointCloudOptions o = opts(1.0, 1);
  o.bounds = Box{0.0, 0.0, 4.0, 2.0};
  const ElevationMap m = io::elevation_from_points(pts, o);
  EXPECT_EQ(m.cols(), 4);
  EXPECT_EQ(m.rows(), 2);
  EXPECT_DOUBLE_EQ(m.x_min(), 0.0);
  EXPECT_DOUBLE_EQ(m.y_max(), 2.0);
  EXPECT_EQ(m.known_count(), 2u);
  EXPECT_FLOAT_EQ(m.height_at({1.5, 1.5}), 2.0f);
  o.bounds = Box{20.0, 20.0, 30.0, 30.0};
  EXPECT_NE(error_of([&] { io::elevation_from_points(pts, o); }).find("inside the bounds"), std::string::npos);
}

TEST(PointCloudGrid, NonFinitePointsAreSkippedAndTheArrayOverloadAgrees) {
  std::vector<double> xyz = {0.1, 0.1, 1.0, kNaN, 0.2, 5.0, 0.2, 0.2, std::numeric_limits<double>::infinity(),
                             0.3, 0.3, 2.0};
  const ElevationMap m = io::elevation_from_points(xyz.data(), xyz.size() / 3, opts(1.0, 1, 0.0));
  EXPECT_EQ(m.rows(), 1);
  EXPECT_EQ(m.cols(), 1);
  EXPECT_FLOAT_EQ(m.at(0, 0), 1.0f);
}

// --- hole filling ----------------------------------------------------------------------------

TEST(PointCloudHoles, SmallHolesAreFilledLargeAndBorderRegionsStayUnknown) {
  // a 4 m x 4 m tilted plane z = 0.1 x + 0.05 y at 0.1 m (40 x 40 cells), 4 points per cell,
  // except a 2 x 3 hole, a 10 x 10 hole and a 2 x 2 notch on the west edge
  const double res = 0.1;
  const auto in = [](int r, int c, int r0, int c0, int h, int w) { return r >= r0 && r < r0 + h && c >= c0 && c < c0 + w; };
  std::vector<Point3> pts;
  for (int r = 0; r < 40; ++r)
    for (int c = 0; c < 40; ++c) {
      if (in(r, c, 5, 5, 2, 3) || in(r, c, 20, 20, 10, 10) || in(r, c, 18, 0, 2, 2)) continue;
      for (int k = 0; k < 4; ++k) {
        const double x = (c + 0.2 + 0.2 * k) * res, y = 4.0 - (r + 0.3 + 0.1 * k) * res;
        pts.push_back({x, y, 0.1 * x + 0.05 * y});
      }
    }
  const ElevationMap off = io::elevation_from_points(pts, opts(res));
  ASSERT_EQ(off.rows(), 40);
  ASSERT_EQ(off.cols(), 40);
  EXPECT_EQ(off.known_count(), 1600u - 6 - 100 - 4);

  const ElevationMap m = io::elevation_from_points(pts, opts(res, 3, 0.1, 3));
  EXPECT_EQ(m.known_count(), 1600u - 100 - 4);
  for (int r = 5; r < 7; ++r)
    for (int c = 5; c < 8; ++c) {
      const Point2 p = m.center_of({r, c});
      ASSERT_FALSE(std::isnan(m.at(r, c)));
      EXPECT_NEAR(m.at(r, c), 0.1 * p.x + 0.05 * p.y, 0.01) << r << "," << c;
    }
  for (int r = 20; r < 30; ++r)
    for (int c = 20; c < 30; ++c) EXPECT_TRUE(std::isnan(m.at(r, c)));
  for (int r = 18; r < 20; ++r)
    for (int c = 0; c < 2; ++c) EXPECT_TRUE(std::isnan(m.at(r, c)));
  // a limit of 2 cells does not fill the 2 x 3 hole; 10 fills the big one too
  EXPECT_EQ(io::elevation_from_points(pts, opts(res, 3, 0.1, 2)).known_count(), 1600u - 6 - 100 - 4);
  EXPECT_EQ(io::elevation_from_points(pts, opts(res, 3, 0.1, 10)).known_count(), 1600u - 4);
}

// --- errors ----------------------------------------------------------------------------------

TEST(PointCloudErrors, InMemoryInputsAndOptions) {
  const std::vector<Point3> one = {{0.0, 0.0, 0.0}, {1.0, 1.0, 1.0}};
  const auto msg = [&](const std::vector<Point3>& p, const io::PointCloudOptions& o) {
    return error_of([&] { io::elevation_from_points(p, o); });
  };
  EXPECT_NE(msg({}, opts(0.1)).find("no points"), std::string::npos);
  EXPECT_NE(error_of([] { io::elevation_from_points(nullptr, 0, opts(0.1)); }).find("no points"), std::string::npos);
  EXPECT_NE(msg({{kNaN, 0, 0}, {1, kNaN, 0}, {1, 1, std::numeric_limits<double>::infinity()}}, opts(0.1)).find("non-finite"),
            std::string::npos);
  // a z no float holds is skipped too (it would be an infinite height), with either method
  for (const auto method : {io::GroundMethod::Quantile, io::GroundMethod::Morphological}) {
    io::PointCloudOptions o = opts(0.5, 1);
    o.ground_method = method;
    io::PointCloudInfo info;
    const ElevationMap m = io::elevation_from_points({{0.1, 0.1, 1.0}, {0.2, 0.2, 1e39}, {0.3, 0.3, -1e300}}, o, &info);
    EXPECT_EQ(info.points, 1u);
    EXPECT_EQ(m.height_at({0.1, 0.1}), 1.0f);
    EXPECT_NE(msg({{0.2, 0.2, 1e39}}, o).find("non-finite"), std::string::npos);
  }
  EXPECT_NE(msg(one, opts(0.0)).find("resolution must be a positive"), std::string::npos);
  EXPECT_NE(msg(one, opts(-0.1)).find("resolution must be a positive"), std::string::npos);
  EXPECT_NE(msg(one, opts(kNaN)).find("resolution must be a positive"), std::string::npos);
  EXPECT_NE(msg(one, io::PointCloudOptions{}).find("resolution"), std::string::npos);  // no default resolution
  EXPECT_NE(msg(one, opts(0.1, -1)).find("min_points"), std::string::npos);
  EXPECT_NE(msg(one, opts(0.1, 3, 1.5)).find("ground_quantile"), std::string::npos);
  EXPECT_NE(msg(one, opts(0.1, 3, 0.1, -1)).find("fill_holes"), std::string::npos);
  // 1000 km at 1 cm: 1e8 x 1e8 cells
  const std::string big = msg({{0, 0, 0}, {1e6, 1e6, 0}}, opts(0.01));
  EXPECT_NE(big.find("the map would be 10000000"), std::string::npos) << big;
  EXPECT_NE(big.find("1e+06 x 1e+06 m at 0.01 m"), std::string::npos) << big;
  EXPECT_NE(big.find("limit"), std::string::npos) << big;
  EXPECT_NE(msg({{0, 0, 0}, {1e300, 0, 0}}, opts(1.0)).find("limit"), std::string::npos);
  // two points 2 km apart at 0.1 m: under the cell limit, but 4e8 mostly empty cells (3 GB while
  // binning) for two points: refused naming the points and the way out, before any allocation
  const std::string stray = msg({{0, 0, 0}, {2000, 2000, 0}}, opts(0.1));
  EXPECT_NE(stray.find("2 points span 2000 x 2000 m"), std::string::npos) << stray;
  EXPECT_NE(stray.find("cells per point, more than max_cells_per_point = 64"), std::string::npos) << stray;
  EXPECT_NE(stray.find("bounds"), std::string::npos) << stray;
  // with bounds the extent is the caller's own, and the check can be turned off (both just over
  // the 1e7-cell floor at 1 m; the quantile method keeps them at ~8 bytes a cell)
  io::PointCloudOptions b = opts(1.0, 1);
  b.ground_method = io::GroundMethod::Quantile;
  b.bounds = Box{0.0, 0.0, 5000.0, 2100.0};  // 1.05e7 cells for two points, inside the bounds asked for
  EXPECT_EQ(io::elevation_from_points({{1, 1, 0}, {4999, 2099, 0}}, b).known_count(), 2u);
  io::PointCloudOptions off = opts(1.0, 1);
  off.ground_method = io::GroundMethod::Quantile;
  EXPECT_NE(msg({{0, 0, 0}, {3200, 3200, 0}}, off).find("max_cells_per_point"), std::string::npos);
  off.max_cells_per_point = 0.0;  // the same 1.02e7 cells: made when the check is off
  EXPECT_EQ(io::elevation_from_points({{0, 0, 0}, {3200, 3200, 0}}, off).known_count(), 2u);
  off.max_cells_per_point = -1.0;
  EXPECT_NE(msg(one, off).find("max_cells_per_point"), std::string::npos);
  off.max_cells_per_point = kNaN;
  EXPECT_NE(msg(one, off).find("max_cells_per_point"), std::string::npos);
}

#ifdef TRG_HAVE_PCL
namespace {
pcl::PointCloud<pcl::PointXYZ> to_pcl(const std::vector<double>& xyz) {
  pcl::PointCloud<pcl::PointXYZ> c;
  for (std::size_t i = 0; i + 2 < xyz.size(); i += 3)
    c.push_back(pcl::PointXYZ(static_cast<float>(xyz[i]), static_cast<float>(xyz[i + 1]), static_cast<float>(xyz[i + 2])));
  return c;
}
// The cloud as the file holds it: float coordinates.
std::vector<double> from_pcl(const pcl::PointCloud<pcl::PointXYZ>& c) {
  std::vector<double> xyz;
  for (const auto& p : c) xyz.insert(xyz.end(), {p.x, p.y, p.z});
  return xyz;
}
void write_text(const std::string& f, const std::string& text) { std::ofstream(f, std::ios::binary) << text; }
std::string load_error(const std::string& f) {
  return error_of([&] { io::load_point_cloud(f, opts(0.1)); });
}
}  // namespace

TEST(PointCloudFiles, PcdAndPlyRoundTripsGiveTheInMemoryMap) {
  // a 10 m x 10 m piece of olinda at 0.1 m, with canopy, and a NaN point
  const ElevationMap piece = olinda().crop({20.0, 20.0, 30.0, 30.0});
  CloudSpec spec;
  spec.per_cell = 3;
  spec.canopy = {22.0, 22.0, 26.0, 26.0};
  std::vector<double> raw = sample_cloud(piece, spec);
  raw.insert(raw.end(), {kNaN, kNaN, kNaN});
  const pcl::PointCloud<pcl::PointXYZ> cloud = to_pcl(raw);
  const std::vector<double> xyz = from_pcl(cloud);
  const io::PointCloudOptions o = opts(0.1, 3, 0.1, 2);
  const ElevationMap want = io::elevation_from_points(xyz.data(), xyz.size() / 3, o);
  ASSERT_GT(want.known_count(), 9000u);

  pcl::PCDWriter pcd;
  ASSERT_EQ(pcd.writeBinary(tmp("b.pcd"), cloud), 0);
  ASSERT_EQ(pcd.writeBinaryCompressed(tmp("c.pcd"), cloud), 0);
  ASSERT_EQ(pcd.writeASCII(tmp("a.pcd"), cloud, 9), 0);  // 9 digits: floats round-trip exactly
  ASSERT_EQ(pcl::io::savePLYFileBinary(tmp("b.ply"), cloud), 0);
  ASSERT_EQ(pcl::io::savePLYFileASCII(tmp("a.ply"), cloud), 0);  // 8 digits
  for (const char* f : {"b.pcd", "c.pcd", "a.pcd", "b.ply"}) {
    SCOPED_TRACE(f);
    expect_same_map(io::load_point_cloud(tmp(f), o), want);
  }
  {
    SCOPED_TRACE("a.ply");
    expect_same_map(io::load_point_cloud(tmp("a.ply"), o), want, 1e-5);
  }
  // upper-case extension, and a PLY with double coordinates and extra properties
  fs::copy_file(tmp("b.pcd"), tmp("B.PCD"), fs::copy_options::overwrite_existing);
  expect_same_map(io::load_point_cloud(tmp("B.PCD"), o), want);
  write_text(tmp("d.ply"),
             "ply\nformat ascii 1.0\nelement vertex 4\nproperty uchar flags\nproperty double x\nproperty double y\n"
             "property double z\nproperty float intensity\nend_header\n"
             "1 0.123456789012 0.25 10.000000001 7\n2 0.3 0.2 10.5 7\n3 0.2 0.3 11 7\n4 1.25 0.1 -3 7\n");
  const ElevationMap d = io::load_point_cloud(tmp("d.ply"), opts(1.0, 1, 0.0));
  ASSERT_EQ(d.cols(), 2);
  EXPECT_FLOAT_EQ(d.height_at({0.5, 0.5}), 10.0f);
  EXPECT_FLOAT_EQ(d.height_at({1.5, 0.5}), -3.0f);
}

TEST(PointCloudFiles, BadFilesGiveIoErrorsNamingTheProblem) {
  EXPECT_NE(load_error(tmp("missing.pcd")).find("no such file"), std::string::npos);
  fs::create_directories(tmp("dir.pcd"));
  EXPECT_NE(load_error(tmp("dir.pcd")).find("is a directory"), std::string::npos);
  write_text(tmp("cloud.xyz"), "0 0 0\n");
  EXPECT_NE(load_error(tmp("cloud.xyz")).find("unknown point cloud format '.xyz'"), std::string::npos);
  write_text(tmp("empty.pcd"), "");
  EXPECT_NE(load_error(tmp("empty.pcd")).find("empty"), std::string::npos);

  // a text file renamed .pcd / .ply
  write_text(tmp("notes.pcd"), "These are my notes, not a point cloud.\nline two\n");
  EXPECT_NE(load_error(tmp("notes.pcd")).find("not a PCD file PCL can read"), std::string::npos) << load_error(tmp("notes.pcd"));
  write_text(tmp("notes.ply"), "These are my notes, not a point cloud.\nline two\n");
  EXPECT_NE(load_error(tmp("notes.ply")).find("not a PLY file PCL can read"), std::string::npos) << load_error(tmp("notes.ply"));

  // truncated binary PCD, binary PLY and ascii PCD
  std::vector<double> xyz;
  for (int k = 0; k < 1000; ++k) xyz.insert(xyz.end(), {0.01 * k, 0.02 * k, 0.1});
  const pcl::PointCloud<pcl::PointXYZ> cloud = to_pcl(xyz);
  pcl::PCDWriter pcd;
  ASSERT_EQ(pcd.writeBinary(tmp("t.pcd"), cloud), 0);
  fs::resize_file(tmp("t.pcd"), fs::file_size(tmp("t.pcd")) / 2);
  const std::string t = load_error(tmp("t.pcd"));
  EXPECT_NE(t.find("truncated"), std::string::npos) << t;
  EXPECT_NE(t.find("t.pcd"), std::string::npos) << t;
  ASSERT_EQ(pcl::io::savePLYFileBinary(tmp("t.ply"), cloud), 0);
  fs::resize_file(tmp("t.ply"), fs::file_size(tmp("t.ply")) / 2);
  EXPECT_NE(load_error(tmp("t.ply")).find("truncated"), std::string::npos) << load_error(tmp("t.ply"));
  ASSERT_EQ(pcd.writeASCII(tmp("ta.pcd"), cloud), 0);
  fs::resize_file(tmp("ta.pcd"), fs::file_size(tmp("ta.pcd")) / 2);
  EXPECT_NE(load_error(tmp("ta.pcd")).find("truncated"), std::string::npos) << load_error(tmp("ta.pcd"));
  // binary_compressed with a corrupt size word: refused before PCL allocates 4 GB for it
  ASSERT_EQ(pcd.writeBinaryCompressed(tmp("cz.pcd"), cloud), 0);
  {
    std::fstream io(tmp("cz.pcd"), std::ios::in | std::ios::out | std::ios::binary);
    std::string head(4096, '\0');
    io.read(head.data(), head.size());
    io.clear();
    const std::size_t data = head.find("DATA binary_compressed\n") + 23;
    io.seekp(static_cast<std::streamoff>(data + 4));
    const char big[4] = {'\xf0', '\xff', '\xff', '\xff'};
    io.write(big, 4);
  }
  const std::string cz = load_error(tmp("cz.pcd"));
  EXPECT_NE(cz.find("corrupt"), std::string::npos) << cz;
  // a header that cuts off before the data
  write_text(tmp("h.pcd"), "# .PCD v0.7\nVERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\n");
  EXPECT_NE(load_error(tmp("h.pcd")).find("header is truncated"), std::string::npos) << load_error(tmp("h.pcd"));

  // clouds without coordinates
  write_text(tmp("novertex.ply"),
             "ply\nformat ascii 1.0\nelement vertex 2\nproperty float intensity\nproperty uchar flags\nend_header\n"
             "0.5 1\n0.7 2\n");
  const std::string nv = load_error(tmp("novertex.ply"));
  EXPECT_NE(nv.find("no x, y, z fields"), std::string::npos) << nv;
  write_text(tmp("noz.pcd"),
             "VERSION 0.7\nFIELDS x y intensity\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH 2\nHEIGHT 1\n"
             "VIEWPOINT 0 0 0 1 0 0 0\nPOINTS 2\nDATA ascii\n0 0 1\n1 1 2\n");
  const std::string nz = load_error(tmp("noz.pcd"));
  EXPECT_NE(nz.find("no z field"), std::string::npos) << nz;

  // a valid file with no points, and one whose points are all NaN
  write_text(tmp("zero.pcd"),
             "VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH 0\nHEIGHT 1\n"
             "VIEWPOINT 0 0 0 1 0 0 0\nPOINTS 0\nDATA ascii\n");
  const std::string z = load_error(tmp("zero.pcd"));
  EXPECT_NE(z.find("no points"), std::string::npos) << z;
  ASSERT_EQ(pcd.writeBinary(tmp("nan.pcd"), to_pcl({kNaN, kNaN, kNaN, kNaN, 1.0, 1.0})), 0);
  const std::string nn = load_error(tmp("nan.pcd"));
  EXPECT_NE(nn.find("non-finite"), std::string::npos) << nn;
  EXPECT_NE(nn.find("nan.pcd"), std::string::npos) << nn;
}
#else
TEST(PointCloudFiles, WithoutPclLoadingSaysSo) {
  const std::string e = error_of([] { io::load_point_cloud("cloud.pcd", opts(0.1)); });
  EXPECT_NE(e.find("built without PCL"), std::string::npos) << e;
}
#endif  // TRG_HAVE_PCL

// --- a cloud sampled from olinda --------------------------------------------------------------

TEST(PointCloudOlinda, SampledCloudWithCanopyGivesBackTheTerrain) {
  const ElevationMap& truth = olinda();
  const std::vector<double>& xyz = olinda_cloud();
  const ElevationMap m = io::elevation_from_points(xyz.data(), xyz.size() / 3, opts(0.05, 3, 0.1, 3));
  ASSERT_EQ(m.rows(), truth.rows());
  ASSERT_EQ(m.cols(), truth.cols());
  EXPECT_NEAR(m.x_min(), truth.x_min(), 1e-9);
  EXPECT_NEAR(m.y_max(), truth.y_max(), 1e-9);
  // per-cell absolute error, unknown cells counted as infinitely wrong
  std::vector<double> err, canopy_err;
  for (int r = 0; r < m.rows(); ++r)
    for (int c = 0; c < m.cols(); ++c) {
      const float h = m.at(r, c);
      const double e = std::isnan(h) ? std::numeric_limits<double>::infinity() : std::abs(h - truth.at(r, c));
      err.push_back(e);
      if (CloudSpec{}.canopy.contains(m.center_of({r, c}))) canopy_err.push_back(e);
    }
  const double unknown = 1.0 - static_cast<double>(m.known_count()) / err.size();
  const double med = quantile_of(err, 0.5), p95 = quantile_of(err, 0.95), p999 = quantile_of(err, 0.999);
  const double canopy_p95 = quantile_of(canopy_err, 0.95);
  std::printf("[ olinda cloud ] %zu points, unknown %.4f %%, |error| median %.4f m, p95 %.4f m, p99.9 %.4f m, "
              "canopy p95 %.4f m\n", xyz.size() / 3, 100 * unknown, med, p95, p999, canopy_p95);
  EXPECT_LT(unknown, 0.0005);  // only dropped-out cells on the map's edge stay unknown
  EXPECT_LT(med, 0.010);
  EXPECT_LT(p95, 0.025);
  EXPECT_LT(p999, 0.045);
  EXPECT_LT(canopy_p95, 0.025);  // canopy 2-10 m up does not lift the ground
}

TEST(PointCloudOlinda, PlannedPathMatchesThePathOnTheGeoTiff) {
  const ElevationMap& truth = olinda();
  const std::vector<double>& xyz = olinda_cloud();
  const ElevationMap m = io::elevation_from_points(xyz.data(), xyz.size() / 3, opts(0.05, 3, 0.1, 3));
  const Params p;
  const Point2 s{5, 25}, g{45, 5};
  const BuildResult bt = GraphBuilder(truth, p).build(s), bm = GraphBuilder(m, p).build(s);
  ASSERT_EQ(bt.status, BuildStatus::Ok);
  ASSERT_EQ(bm.status, BuildStatus::Ok);
  Planner pt(bt.graph, truth, p), pm(bm.graph, m, p);
  const PlanResult rt = pt.plan(s, g), rm = pm.plan(s, g);
  ASSERT_TRUE(rt.found()) << rt.message;
  ASSERT_TRUE(rm.found()) << rm.message;
  const double dl = std::abs(rm.metrics.length - rt.metrics.length) / rt.metrics.length;
  const double dh = hausdorff(rt.path.points, rm.path.points);
  std::printf("[ olinda cloud ] nodes %d vs %d, length %.2f vs %.2f m (%.2f %%), W %.4f vs %.4f, Hausdorff %.2f m\n",
              bm.graph.node_count(), bt.graph.node_count(), rm.metrics.length, rt.metrics.length, 100 * dl,
              rm.metrics.normalised_risk, rt.metrics.normalised_risk, dh);
  EXPECT_LT(dl, 0.03);   // lengths within 3 %
  EXPECT_LT(dh, 2.0);    // the paths never more than 2 m apart
  EXPECT_NEAR(rm.metrics.normalised_risk, rt.metrics.normalised_risk, 0.25 * rt.metrics.normalised_risk);
}

// --- the progressive morphological filter ---------------------------------------------------

namespace {

// `per_cell` points in every cell of the res grid over [0, w] x [0, h] (uniform in the cell's
// inner 90 %, so that no point lies near a cell border), z = f(x, y) + N(0, sigma), skipping
// cells whose centre `hidden` holds (no ground return there).
template <class F, class Hidden>
std::vector<double> ground_cloud(double w, double h, double res, int per_cell, F f, Hidden hidden, unsigned seed,
                                 double sigma = 0.003) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> in_cell(0.05, 0.95);
  std::normal_distribution<double> noise(0.0, sigma);
  std::vector<double> xyz;
  const int cols = static_cast<int>(std::lround(w / res)), rows = static_cast<int>(std::lround(h / res));
  for (int r = 0; r < rows; ++r)
    for (int c = 0; c < cols; ++c) {
      if (hidden((c + 0.5) * res, (r + 0.5) * res)) continue;
      for (int k = 0; k < per_cell; ++k) {
        const double x = (c + in_cell(rng)) * res, y = (r + in_cell(rng)) * res;
        xyz.insert(xyz.end(), {x, y, f(x, y) + noise(rng)});
      }
    }
  return xyz;
}
template <class F>
std::vector<double> plane_cloud(double w, double h, double res, int per_cell, F f, unsigned seed, double sigma = 0.003) {
  return ground_cloud(w, h, res, per_cell, f, [](double, double) { return false; }, seed, sigma);
}

// `per_cell` points per cell of `box` (its corners on the res grid) at heights f(x, y) +
// [lo, hi] (canopy, roofs, overhangs).
template <class F>
void add_above(std::vector<double>& xyz, const Box& box, double res, int per_cell, F f, double lo, double hi, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> in_cell(0.05, 0.95), up(lo, hi);
  const int c0 = static_cast<int>(std::lround(box.x0 / res)), c1 = static_cast<int>(std::lround(box.x1 / res));
  const int r0 = static_cast<int>(std::lround(box.y0 / res)), r1 = static_cast<int>(std::lround(box.y1 / res));
  for (int r = r0; r < r1; ++r)
    for (int c = c0; c < c1; ++c)
      for (int k = 0; k < per_cell; ++k) {
        const double px = (c + in_cell(rng)) * res, py = (r + in_cell(rng)) * res;
        xyz.insert(xyz.end(), {px, py, f(px, py) + up(rng)});
      }
}

io::PointCloudOptions morph(double res, int min_points = 0) {
  io::PointCloudOptions o;
  o.resolution = res;
  o.min_points = min_points;
  o.ground_method = io::GroundMethod::Morphological;
  return o;
}

ElevationMap map_of(const std::vector<double>& xyz, const io::PointCloudOptions& o, io::PointCloudInfo* info = nullptr) {
  return io::elevation_from_points(xyz.data(), xyz.size() / 3, o, info);
}

bool inside(const Box& b, Point2 p) { return p.x > b.x0 && p.x < b.x1 && p.y > b.y0 && p.y < b.y1; }

}  // namespace

// A gently tilted plane with a tree crown (1 x 1 m, 3-5 m up) and a flat roof (1.2 x 0.8 m,
// 2.5 m up) over cells with no ground return. The filter drops every crown and roof point and
// keeps every ground point, so those cells are unknown: no point measured the ground there, and
// the filter classifies points, it does not invent heights (fill_holes can, from the
// neighbours). Every other cell has exactly the height the ground points alone give. The
// per-cell quantile, which cannot tell a cell of canopy from a cell of ground, puts the crown
// and the roof into the map.
TEST(PointCloudMorphological, CanopyAndRoofOverCellsWithoutGroundAreRemoved) {
  const auto plane = [](double x, double y) { return 2.0 + 0.05 * x + 0.02 * y; };
  const Box crown{3.0, 3.0, 4.0, 4.0}, roof{6.0, 6.0, 7.2, 6.8};
  const auto hidden = [&](double x, double y) { return inside(crown, {x, y}) || inside(roof, {x, y}); };
  const double res = 0.1;
  std::vector<double> xyz = ground_cloud(10, 10, res, 4, plane, hidden, 11);
  const std::size_t n_ground = xyz.size() / 3;
  const ElevationMap only_ground = map_of(xyz, opts(res, 1));
  add_above(xyz, crown, res, 8, plane, 3.0, 5.0, 12);
  add_above(xyz, roof, res, 6, plane, 2.5, 2.5, 13);

  io::PointCloudInfo info;
  const ElevationMap m = map_of(xyz, morph(res), &info);
  EXPECT_EQ(info.ground_method, io::GroundMethod::Morphological);
  EXPECT_EQ(info.points, xyz.size() / 3);
  EXPECT_EQ(info.ground_points, n_ground);  // every ground point, no crown or roof point
  EXPECT_EQ(info.min_points, 1);            // 4 points in the median cell
  ASSERT_EQ(m.rows(), only_ground.rows());
  ASSERT_EQ(m.cols(), only_ground.cols());
  int under = 0;
  for (int r = 0; r < m.rows(); ++r)
    for (int c = 0; c < m.cols(); ++c) {
      const Point2 p = m.center_of({r, c});
      if (hidden(p.x, p.y)) {
        EXPECT_TRUE(std::isnan(m.at(r, c))) << "cell " << r << "," << c << " = " << m.at(r, c);
        ++under;
      } else {
        EXPECT_EQ(m.at(r, c), only_ground.at(r, c)) << "cell " << r << "," << c;
      }
    }
  EXPECT_EQ(under, 100 + 96);

  // the quantile method takes crown and roof for ground
  const ElevationMap q = map_of(xyz, opts(res, 1));
  for (const Point2 p : {Point2{3.5, 3.5}, Point2{6.6, 6.4}}) EXPECT_GT(q.height_at(p), plane(p.x, p.y) + 2.4);

  // fill_holes fills the two holes from the ground around them
  io::PointCloudOptions filled = morph(res);
  filled.fill_holes = 12;
  const ElevationMap f = map_of(xyz, filled);
  EXPECT_EQ(f.known_count(), static_cast<std::size_t>(f.rows()) * f.cols());
  for (const Point2 p : {Point2{3.5, 3.5}, Point2{6.6, 6.4}}) EXPECT_NEAR(f.height_at(p), plane(p.x, p.y), 0.03);
}

// max_window bounds the objects the filter removes: a 3 m crown over no ground is wider than
// the default 2 m window and stays; with a 4 m window it goes.
TEST(PointCloudMorphological, ObjectsWiderThanTheLargestWindowStay) {
  const auto flat = [](double, double) { return 0.0; };
  const Box crown{4.0, 4.0, 7.0, 7.0};
  const double res = 0.1;
  std::vector<double> xyz = ground_cloud(12, 12, res, 3, flat, [&](double x, double y) { return inside(crown, {x, y}); }, 21);
  const std::size_t n_ground = xyz.size() / 3;
  add_above(xyz, crown, res, 5, flat, 3.0, 5.0, 22);
  io::PointCloudInfo info;
  const ElevationMap kept = map_of(xyz, morph(res), &info);
  EXPECT_GT(kept.height_at({5.5, 5.5}), 2.9);
  EXPECT_GT(info.ground_points, n_ground);
  io::PointCloudOptions wide = morph(res);
  wide.morphological.max_window = 4.0;
  const ElevationMap removed = map_of(xyz, wide, &info);
  EXPECT_TRUE(std::isnan(removed.height_at({5.5, 5.5})));
  EXPECT_EQ(info.ground_points, n_ground);
}

// Planes of 20, 25 and 30 deg, rising along +x, -x, +y and -y, are kept whole: every point is
// ground, every cell known, the map equals the quantile method's. An opening gives a plane back
// (the border counts as cells without points, as a hole does, so the windows do not cut the
// slope rising towards it), whatever `slope` says.
TEST(PointCloudMorphological, SlopedPlanesAreKeptWhole) {
  const double res = 0.1, w = 8.0;
  for (const double deg : {20.0, 25.0, 30.0})
    for (int dir = 0; dir < 4; ++dir)
      for (const double slope : {1.0, 0.1}) {
        SCOPED_TRACE(std::to_string(deg) + " deg, direction " + std::to_string(dir) + ", slope " + std::to_string(slope));
        const double t = std::tan(deg * M_PI / 180.0);
        const auto plane = [&](double x, double y) {
          return dir == 0 ? t * x : dir == 1 ? t * (w - x) : dir == 2 ? t * y : t * (w - y);
        };
        const std::vector<double> xyz = plane_cloud(w, w, res, 4, plane, 31 + dir);
        io::PointCloudOptions o = morph(res);
        o.morphological.slope = slope;
        io::PointCloudInfo info;
        const ElevationMap m = map_of(xyz, o, &info);
        EXPECT_EQ(info.ground_points, xyz.size() / 3);
        EXPECT_EQ(m.known_count(), static_cast<std::size_t>(m.rows()) * m.cols());
        expect_same_map(m, map_of(xyz, opts(res, 1)));
      }
}

// Where `slope` matters: a ridge narrower than the largest window. The opening with half-width h
// cuts a crest between flanks of gradient t by up to t h res, and dh_k = slope (w_k - w_(k-1))
// res + initial_distance = slope h_k res + initial_distance makes up for exactly that when slope
// >= t. Ridges of 20 and 25 deg (crest 3 m wide at the base... a tent over the whole map, x in
// [0, 6]) are kept whole with the default slope 1; with slope 0.1 the crest loses ground points
// and cells, and only the crest: the filter trusts no more slope than it is told.
TEST(PointCloudMorphological, SlopeKeepsARidgeNarrowerThanTheWindow) {
  const double res = 0.1, w = 6.0;
  for (const double deg : {20.0, 25.0}) {
    SCOPED_TRACE(std::to_string(deg) + " deg");
    const double t = std::tan(deg * M_PI / 180.0);
    const auto ridge = [&](double x, double) { return t * (w / 2 - std::abs(x - w / 2)); };
    const std::vector<double> xyz = plane_cloud(w, 4.0, res, 4, ridge, 91);
    io::PointCloudInfo info;
    const ElevationMap m = map_of(xyz, morph(res), &info);
    EXPECT_EQ(info.ground_points, xyz.size() / 3);
    expect_same_map(m, map_of(xyz, opts(res, 1)));

    io::PointCloudOptions flat = morph(res);
    flat.morphological.slope = 0.1;
    const ElevationMap cut = map_of(xyz, flat, &info);
    EXPECT_LT(info.ground_points, xyz.size() / 3);
    std::size_t lost = 0;
    for (int r = 0; r < cut.rows(); ++r)
      for (int c = 0; c < cut.cols(); ++c) {
        if (!std::isnan(cut.at(r, c))) continue;
        ++lost;
        const Point2 p = cut.center_of({r, c});
        EXPECT_LT(std::abs(p.x - w / 2), 0.5) << "lost cell " << r << "," << c << " away from the crest";
      }
    EXPECT_GT(lost, 0u);
  }
}

// Ground features below the threshold stay: a 0.1 m kerb 0.4 m wide (narrower than every
// window, lower than initial_distance) and a 0.3 m step to a wide terrace (the opening keeps
// steps; it removes what is narrower than the window and higher than the threshold). A 0.6 m
// wall as narrow as the kerb is removed (removed at the 5-cell window, whose threshold is 1 x
// 0.2 + 0.15 = 0.35 m): its cells become unknown, not ground.
TEST(PointCloudMorphological, LowKerbAndStepAreKeptANarrowWallIsNot) {
  const double res = 0.1;
  const auto ground = [](double x, double y) {
    double z = x > 6.0 ? 0.3 : 0.0;                    // step up to the terrace at x = 6
    if (x > 2.0 && x < 2.4 && y < 5.0) z += 0.10;      // kerb
    if (x > 4.0 && x < 4.4 && y < 5.0) z += 0.60;      // narrow wall
    return z;
  };
  const std::vector<double> xyz = plane_cloud(10, 8, res, 4, ground, 41);
  const ElevationMap m = map_of(xyz, morph(res));
  const ElevationMap all = map_of(xyz, opts(res, 1));
  for (int r = 0; r < m.rows(); ++r)
    for (int c = 0; c < m.cols(); ++c) {
      const Point2 p = m.center_of({r, c});
      if (p.x > 4.0 && p.x < 4.4 && p.y < 5.0)
        EXPECT_TRUE(std::isnan(m.at(r, c))) << "wall cell " << r << "," << c << " = " << m.at(r, c);
      else
        EXPECT_EQ(m.at(r, c), all.at(r, c)) << "cell " << r << "," << c << " at (" << p.x << ", " << p.y << ")";
    }
  EXPECT_NEAR(m.height_at({2.2, 2.0}), 0.10, 0.01);  // the kerb
  EXPECT_NEAR(m.height_at({8.0, 4.0}), 0.30, 0.01);  // the terrace
  EXPECT_NEAR(m.height_at({4.2, 6.0}), 0.0, 0.01);   // past the wall's end
}

// Overhang and canopy points above cells that do have ground returns are never ground, however
// wide the overhang: a 4 x 4 m slab 1-2 m up with 9 points per cell over 1 ground point per
// cell. The quantile method (0.1 quantile of ten points interpolates between the ground point
// and the lowest slab point) lifts those cells by most of a metre; the filter gives exactly the
// ground-only map.
TEST(PointCloudMorphological, OverhangOverGroundReturnsIsIgnored) {
  const auto plane = [](double x, double y) { return 0.1 * x - 0.05 * y; };
  const Box slab{3.0, 3.0, 7.0, 7.0};
  const double res = 0.1;
  std::vector<double> xyz = plane_cloud(10, 10, res, 1, plane, 51);
  const ElevationMap only_ground = map_of(xyz, opts(res, 1));
  add_above(xyz, slab, res, 9, plane, 1.0, 2.0, 52);
  io::PointCloudInfo info;
  const ElevationMap m = map_of(xyz, morph(res, 1), &info);
  EXPECT_EQ(info.ground_points, 10000u);
  expect_same_map(m, only_ground);
  const ElevationMap q = map_of(xyz, opts(res, 1));
  EXPECT_GT(q.height_at({5.05, 5.05}), plane(5.05, 5.05) + 0.5);
}

// min_points = 0 follows the density: floor(m / 4) clamped to [1, 3], m the points in the
// median occupied cell. At 1, 2 and 5 points per cell a cell needs one point, at 20 three. The
// 1-point cloud is a voxel-filtered map: min_points 3 (trg's old command-line default) leaves
// it wholly unknown, the density's rule wholly known.
TEST(PointCloudMorphological, MinPointsFollowsTheDensity) {
  EXPECT_EQ(io::min_points_for_density(0.0), 1);
  EXPECT_EQ(io::min_points_for_density(kNaN), 1);
  EXPECT_EQ(io::min_points_for_density(3.9), 1);
  EXPECT_EQ(io::min_points_for_density(7.9), 1);
  EXPECT_EQ(io::min_points_for_density(8.0), 2);
  EXPECT_EQ(io::min_points_for_density(12.0), 3);
  EXPECT_EQ(io::min_points_for_density(1e9), 3);
  const auto flat = [](double x, double) { return 0.02 * x; };
  for (const auto& [d, expected] : std::vector<std::pair<int, int>>{{1, 1}, {2, 1}, {5, 1}, {20, 3}}) {
    SCOPED_TRACE(std::to_string(d) + " points per cell");
    std::vector<double> xyz = plane_cloud(4, 4, 0.1, d, flat, 61 + d);
    for (const auto method : {io::GroundMethod::Morphological, io::GroundMethod::Quantile}) {
      io::PointCloudOptions o = morph(0.1);
      o.ground_method = method;
      io::PointCloudInfo info;
      const ElevationMap m = map_of(xyz, o, &info);
      EXPECT_EQ(info.median_points_per_cell, d);
      EXPECT_EQ(info.max_points_per_cell, static_cast<std::size_t>(d));
      EXPECT_EQ(info.occupied_cells, 1600u);
      EXPECT_EQ(info.min_points, expected);
      EXPECT_EQ(m.known_count(), 1600u);
    }
    // a cell with fewer points than the rule asks is unknown; the others are not
    if (d == 20) {
      std::vector<double> sparse = xyz;
      sparse.resize(sparse.size() - 3 * 18);  // the last cell keeps 2 of its 20 points
      const ElevationMap m = map_of(sparse, morph(0.1));
      EXPECT_EQ(m.known_count(), 1599u);
    }
    if (d == 1) EXPECT_EQ(map_of(xyz, morph(0.1, 3)).known_count(), 0u);
  }
}

// Every option out of range is refused with a PointCloudOptionError that names the field (the
// morphological ones for the Quantile method too: a typo must not pass unseen).
TEST(PointCloudMorphological, OptionsOutOfRangeAreRefusedNamingTheField) {
  const std::vector<double> xyz = {0, 0, 0, 1, 1, 0.1};
  const double inf = std::numeric_limits<double>::infinity();
  using Set = std::function<void(io::PointCloudOptions&)>;
  const std::vector<std::pair<std::string, Set>> cases = {
      {"resolution", [](auto& o) { o.resolution = 0; }},
      {"resolution", [](auto& o) { o.resolution = -1; }},
      {"resolution", [&](auto& o) { o.resolution = inf; }},
      {"ground_method", [](auto& o) { o.ground_method = static_cast<io::GroundMethod>(7); }},
      {"min_points", [](auto& o) { o.min_points = -1; }},
      {"ground_quantile", [](auto& o) { o.ground_quantile = -0.01; }},
      {"ground_quantile", [](auto& o) { o.ground_quantile = 1.01; }},
      {"ground_quantile", [](auto& o) { o.ground_quantile = kNaN; }},
      {"fill_holes", [](auto& o) { o.fill_holes = -1; }},
      {"morphological.max_window", [](auto& o) { o.morphological.max_window = 0; }},
      {"morphological.max_window", [&](auto& o) { o.morphological.max_window = inf; }},
      {"morphological.max_window", [](auto& o) { o.morphological.max_window = kNaN; }},
      {"morphological.slope", [](auto& o) { o.morphological.slope = -0.1; }},
      {"morphological.slope", [&](auto& o) { o.morphological.slope = inf; }},
      {"morphological.initial_distance", [](auto& o) { o.morphological.initial_distance = 0; }},
      {"morphological.initial_distance", [](auto& o) { o.morphological.initial_distance = kNaN; }},
      {"morphological.max_distance", [](auto& o) { o.morphological.max_distance = 0.1; }},  // < initial 0.15
      {"morphological.max_distance", [&](auto& o) { o.morphological.max_distance = inf; }},
      {"bounds", [](auto& o) { o.bounds = Box{1, 0, 0, 1}; }},
      {"bounds", [](auto& o) { o.bounds = Box{0, 0, kNaN, 1}; }},
  };
  for (const auto method : {io::GroundMethod::Morphological, io::GroundMethod::Quantile})
    for (const auto& [field, set] : cases) {
      io::PointCloudOptions o = morph(0.1);
      o.ground_method = method;
      set(o);
      SCOPED_TRACE(field + " (method " + io::to_string(method) + ")");
      try {
        map_of(xyz, o);
        ADD_FAILURE() << "accepted";
      } catch (const io::PointCloudOptionError& e) {
        EXPECT_EQ(e.field(), field);
        EXPECT_NE(std::string(e.what()).find(field), std::string::npos) << e.what();
      }
    }
  // and the check alone, before any point is read, agrees
  io::PointCloudOptions o = morph(0.1);
  o.morphological.slope = -1;
  EXPECT_THROW(io::check_point_cloud_options(o), io::PointCloudOptionError);
  EXPECT_NO_THROW(io::check_point_cloud_options(morph(0.1)));
}

// With require_known_cell, a map without a known cell says which option to change and to what,
// and the advice works.
TEST(PointCloudMorphological, NoKnownCellSaysWhatToChange) {
  const std::vector<double> xyz = plane_cloud(2, 2, 0.1, 2, [](double, double) { return 0.0; }, 71);
  for (const auto method : {io::GroundMethod::Morphological, io::GroundMethod::Quantile}) {
    io::PointCloudOptions o = morph(0.1, 5);
    o.ground_method = method;
    EXPECT_EQ(map_of(xyz, o).known_count(), 0u);  // without require_known_cell: an unknown map
    o.require_known_cell = true;
    try {
      map_of(xyz, o);
      ADD_FAILURE() << "no error";
    } catch (const io::PointCloudOptionError& e) {
      const std::string msg = e.what();
      EXPECT_EQ(e.field(), "min_points");
      EXPECT_NE(msg.find("no cell has 5 or more"), std::string::npos) << msg;
      EXPECT_NE(msg.find("2 in the median cell"), std::string::npos) << msg;
      EXPECT_NE(msg.find("set min_points to 1 (or 0 to follow the cloud's density)"), std::string::npos) << msg;
    }
    o.min_points = 1;
    EXPECT_EQ(map_of(xyz, o).known_count(), 400u);
  }
}

// One cloud gives one map: the same call twice, and the points in another order, give the same
// heights bit for bit and the same counts.
TEST(PointCloudMorphological, Deterministic) {
  const auto plane = [](double x, double y) { return 0.2 * x + 0.1 * std::sin(y); };
  std::vector<double> xyz = plane_cloud(6, 6, 0.1, 3, plane, 81, 0.01);
  add_above(xyz, {1, 1, 2, 2}, 0.1, 4, plane, 0.5, 3.0, 82);
  add_above(xyz, {3, 3, 5, 4}, 0.1, 2, plane, 1.0, 1.5, 83);
  io::PointCloudOptions o = morph(0.1);
  o.fill_holes = 4;
  io::PointCloudInfo a, b, c;
  const ElevationMap m1 = map_of(xyz, o, &a), m2 = map_of(xyz, o, &b);
  std::vector<std::size_t> order(xyz.size() / 3);
  for (std::size_t i = 0; i < order.size(); ++i) order[i] = i;
  std::shuffle(order.begin(), order.end(), std::mt19937(84));
  std::vector<double> shuffled;
  for (const std::size_t i : order) shuffled.insert(shuffled.end(), {xyz[3 * i], xyz[3 * i + 1], xyz[3 * i + 2]});
  const ElevationMap m3 = map_of(shuffled, o, &c);
  for (const ElevationMap* m : {&m2, &m3}) {
    ASSERT_EQ(m->heights().size(), m1.heights().size());
    EXPECT_EQ(std::memcmp(m->heights().data(), m1.heights().data(), m1.heights().size() * sizeof(float)), 0);
  }
  for (const io::PointCloudInfo* i : {&b, &c}) {
    EXPECT_EQ(i->ground_points, a.ground_points);
    EXPECT_EQ(i->known_cells, a.known_cells);
  }
  EXPECT_LT(a.ground_points, xyz.size() / 3);
}

#ifdef TRG_HAVE_PCL_SEGMENTATION
// The filter against PCL's ApproximateProgressiveMorphologicalFilter with the same parameters,
// point by point, on a 10 x 10 m piece of olinda (5 cm cells, 3 ground points per cell, slopes up
// to 30 deg) with tree crowns over no ground and a slab over ground. The grids coincide (a ground
// point 10 um inside the piece's corner puts PCL's grid origin on trg's; every other point lies
// inside its cell's inner 90 %). They differ only where trg
// treats the border as cells without points, and in float rounding: both must call the same
// points ground nearly everywhere, and trg must keep at least the ground PCL keeps.
TEST(PointCloudMorphological, AgreesWithPclsApproximateFilter) {
#if defined(__SANITIZE_ADDRESS__)
  // Eigen's aligned allocation differs by build: under ASan our code uses Eigen's handmade
  // aligned malloc/free (Eigen/src/Core/util/Memory.h: no EIGEN_GLIBC_MALLOC_ALREADY_ALIGNED with
  // __SANITIZE_ADDRESS__) while Debian's unsanitized libpcl_segmentation uses plain malloc, so a
  // cloud PCL resizes is freed the wrong way. Not a defect of either outside ASan; `make test` runs this.
  GTEST_SKIP() << "PCL's library and an ASan build disagree on Eigen's aligned allocation";
#endif
  const ElevationMap& m = olinda();
  const double res = m.resolution(), x0 = 20.0, y0 = 20.0, side = 10.0;
  const auto g = [&](double x, double y) { return dem_surface(m, x0 + x, y0 + y); };
  const auto crowns = std::vector<std::pair<Point2, double>>{{{2.0, 2.5}, 0.6}, {{6.5, 7.0}, 0.8}, {{8.0, 2.0}, 0.5}};
  const auto in_crown = [&](double x, double y) {
    for (const auto& [o, r] : crowns)
      if (std::hypot(x - o.x, y - o.y) < r) return true;
    return false;
  };
  std::vector<double> local = ground_cloud(side, side, res, 3, g, in_crown, 101, 0.005);
  const std::size_t n_ground = local.size() / 3 + 1;
  local.insert(local.end(), {1e-5, 1e-5, g(0.0, 0.0)});  // inside trg's corner cell, its (x, y) PCL's minimum
  std::mt19937 rng(102);
  std::uniform_real_distribution<double> u(-1.0, 1.0), up(1.0, 4.0);
  for (const auto& [o, r] : crowns)
    for (int k = 0; k < static_cast<int>(6 * M_PI * r * r / (res * res)); ++k) {
      const double x = o.x + r * u(rng), y = o.y + r * u(rng);
      if (std::hypot(x - o.x, y - o.y) < r * 0.95) local.insert(local.end(), {x, y, g(x, y) + up(rng)});
    }
  add_above(local, {4.0, 5.0, 5.5, 6.0}, res, 4, g, 1.2, 1.8, 103);
  std::vector<double> xyz = local;  // in olinda's frame
  for (std::size_t i = 0; i < xyz.size(); i += 3) xyz[i] += x0, xyz[i + 1] += y0;
  const std::size_t n = xyz.size() / 3;

  io::PointCloudOptions o = morph(res, 1);
  o.bounds = Box{x0, y0, x0 + side, y0 + side};
  std::vector<std::uint8_t> ours;
  io::PointCloudInfo info;
  io::elevation_from_points(xyz.data(), n, o, &info, &ours);
  ASSERT_EQ(ours.size(), n);

  pcl::PointCloud<pcl::PointXYZ>::Ptr cloud(new pcl::PointCloud<pcl::PointXYZ>);
  for (std::size_t i = 0; i < n; ++i)  // PCL's cells from its own minimum: the local frame keeps floats exact enough
    cloud->push_back(pcl::PointXYZ(static_cast<float>(local[3 * i]), static_cast<float>(local[3 * i + 1]),
                                   static_cast<float>(local[3 * i + 2])));
  pcl::ApproximateProgressiveMorphologicalFilter<pcl::PointXYZ> f;
  f.setInputCloud(cloud);
  f.setCellSize(static_cast<float>(res));
  f.setMaxWindowSize(33);  // windows 3, 5, 9, 17, 33 as trg's for 2 m at 5 cm
  f.setSlope(static_cast<float>(o.morphological.slope));
  f.setInitialDistance(static_cast<float>(o.morphological.initial_distance));
  f.setMaxDistance(static_cast<float>(o.morphological.max_distance));
  f.setBase(2.0f);
  f.setExponential(true);
  f.setNumberOfThreads(1);
  pcl::Indices ground;
  f.extract(ground);
  std::vector<std::uint8_t> theirs(n, 0);
  for (const auto i : ground) theirs[static_cast<std::size_t>(i)] = 1;

  std::size_t both = 0, only_ours = 0, only_theirs = 0, either = 0, ours_ground = 0, pcl_true_ground = 0;
  std::size_t interior_disagree = 0;
  for (std::size_t i = 0; i < n; ++i) {
    both += ours[i] && theirs[i];
    only_ours += ours[i] && !theirs[i];
    only_theirs += !ours[i] && theirs[i];
    either += ours[i] || theirs[i];
    ours_ground += ours[i] && i < n_ground;
    pcl_true_ground += theirs[i] && i < n_ground;
    const double x = local[3 * i], y = local[3 * i + 1];
    const bool interior = x > 1.0 && y > 1.0 && x < side - 1.0 && y < side - 1.0;
    if (interior && ours[i] != theirs[i]) ++interior_disagree;
  }
  std::printf("[ vs PCL APMF ] %zu points (%zu ground): both ground %zu, only trg %zu, only PCL %zu; "
              "true ground kept: trg %zu, PCL %zu; disagreements over 1 m from the border %zu\n",
              n, n_ground, both, only_ours, only_theirs, ours_ground, pcl_true_ground, interior_disagree);
  EXPECT_EQ(info.ground_points, static_cast<std::size_t>(std::count(ours.begin(), ours.end(), 1)));
  EXPECT_GT(static_cast<double>(both) / either, 0.995);   // the share of points both call ground
  EXPECT_LT(only_theirs, n / 2000);                       // PCL keeps almost nothing trg drops
  EXPECT_LT(interior_disagree, n / 5000);                 // away from the border they agree
  EXPECT_GE(ours_ground, pcl_true_ground);
  // no crown or slab point is ground for either
  for (std::size_t i = n_ground; i < n; ++i) {
    EXPECT_EQ(ours[i], 0) << "point " << i;
    EXPECT_EQ(theirs[i], 0) << "point " << i;
  }
}
#endif
