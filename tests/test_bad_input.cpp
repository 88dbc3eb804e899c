// One test per row of docs/robustness.md: every kind of bad input gets a clear error naming what
// is wrong, or a documented status; none crashes, hangs or allocates without bound.
#include <gdal_priv.h>
#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "terrains.hpp"
#include "trg/io.hpp"
#include "trg/pointcloud.hpp"
#include "trg/trg.hpp"

using namespace trg;
namespace fs = std::filesystem;

namespace {
const std::string kOlinda = std::string(TRG_DATA_DIR) + "/olinda_50m.tif";

std::string tmp(const std::string& name) {
  const fs::path d = fs::temp_directory_path() / ("trg_bad_input_" + std::to_string(::getpid()));
  fs::create_directories(d);
  return (d / name).string();
}

std::string slurp(const std::string& f) {
  std::ifstream in(f, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

void spit(const std::string& f, const std::string& bytes) { std::ofstream(f, std::ios::binary) << bytes; }

/// The message of the IoError load_raster throws ("" if it does not throw).
std::string raster_error(const std::string& f, const io::RasterOptions& o = {}) {
  try {
    io::load_raster(f, o);
  } catch (const io::IoError& e) {
    return e.what();
  }
  return "";
}

#define EXPECT_HAS(msg, what) EXPECT_NE(std::string(msg).find(what), std::string::npos) << (msg)

template <class F>
std::string param_error(F&& set) {
  Params p;
  set(p);
  try {
    p.validate();
  } catch (const ParamError& e) {
    return e.what();
  }
  return "";
}

/// A 10 m map: flat, with a 1 m wall across x = 5, NaN in [2, 2.5]^2 and inf in [7, 7.5]^2.
ElevationMap mixed_map() {
  ElevationMap m = test::wall(1.0, 5.0, 0.3, 10.0, 0.05);
  for (int r = 0; r < m.rows(); ++r)
    for (int c = 0; c < m.cols(); ++c) {
      const Point2 p{(c + 0.5) * 0.05, 10.0 - (r + 0.5) * 0.05};
      if (p.x >= 2 && p.x <= 2.5 && p.y >= 2 && p.y <= 2.5) m.at(r, c) = std::nanf("");
    }
  std::vector<float> h = m.heights();
  for (int r = 0; r < m.rows(); ++r)
    for (int c = 0; c < m.cols(); ++c) {
      const Point2 p{(c + 0.5) * 0.05, 10.0 - (r + 0.5) * 0.05};
      if (p.x >= 7 && p.x <= 7.5 && p.y >= 7 && p.y <= 7.5) h[static_cast<std::size_t>(r) * m.cols() + c] = INFINITY;
    }
  return ElevationMap(m.rows(), m.cols(), 0.05, 0.0, 10.0, std::move(h));  // inf becomes unknown here
}

PlanResult plan_on(const ElevationMap& m, Point2 s, Point2 g, double safety = 3.0) {
  const BuildResult b = GraphBuilder(m, Params{}).build({1, 1});
  Planner p(b.graph, m, Params{});
  return p.plan(s, g, safety);
}
}  // namespace

// ---- maps ------------------------------------------------------------------------------------

TEST(BadInput, MapMissingFile) { EXPECT_HAS(raster_error(tmp("nope.tif")), "no such file"); }

TEST(BadInput, MapIsADirectory) { EXPECT_HAS(raster_error(fs::temp_directory_path().string()), "is a directory"); }

TEST(BadInput, MapEmptyFile) {
  spit(tmp("empty.tif"), "");
  EXPECT_HAS(raster_error(tmp("empty.tif")), "not a raster");
}

TEST(BadInput, MapNotARaster) {
  spit(tmp("text.tif"), "elevation: high\n");
  EXPECT_HAS(raster_error(tmp("text.tif")), "not a raster");
}

TEST(BadInput, MapTruncatedGeoTiff) {
  const std::string bytes = slurp(kOlinda);
  for (std::size_t n : {std::size_t{16}, std::size_t{400}, bytes.size() / 2}) {
    spit(tmp("cut.tif"), bytes.substr(0, n));
    EXPECT_FALSE(raster_error(tmp("cut.tif")).empty()) << "cut at " << n;
  }
}

TEST(BadInput, MapTruncatedPng) {
  GDALAllRegister();
  GDALDataset* src = GDALDataset::Open(kOlinda.c_str(), GDAL_OF_RASTER);
  ASSERT_TRUE(src);
  GDALDriver* png = GetGDALDriverManager()->GetDriverByName("PNG");
  GDALDataset* mem = GetGDALDriverManager()->GetDriverByName("MEM")->Create("", 64, 64, 1, GDT_UInt16, nullptr);
  std::vector<std::uint16_t> v(64 * 64, 1000);
  ASSERT_EQ(mem->GetRasterBand(1)->RasterIO(GF_Write, 0, 0, 64, 64, v.data(), 64, 64, GDT_UInt16, 0, 0), CE_None);
  GDALClose(png->CreateCopy(tmp("h.png").c_str(), mem, FALSE, nullptr, nullptr, nullptr));
  GDALClose(mem);
  GDALClose(src);
  io::RasterOptions o;
  o.resolution = 0.05;
  o.z_min = 0;
  o.z_max = 2;
  ASSERT_EQ(raster_error(tmp("h.png"), o), "");  // the intact file loads
  const std::string bytes = slurp(tmp("h.png"));
  spit(tmp("h_cut.png"), bytes.substr(0, bytes.size() - 40));
  EXPECT_FALSE(raster_error(tmp("h_cut.png"), o).empty());
}

TEST(BadInput, MapEnormousDeclaredSize) {
  // a few hundred bytes declaring 50000 x 50000 cells (sparse tiles): refused before reading
  GDALAllRegister();
  char** opts = nullptr;
  opts = CSLSetNameValue(opts, "SPARSE_OK", "TRUE");
  opts = CSLSetNameValue(opts, "TILED", "YES");
  GDALDataset* ds = GetGDALDriverManager()->GetDriverByName("GTiff")->Create(tmp("huge.tif").c_str(), 50000, 50000, 1,
                                                                              GDT_Float32, opts);
  CSLDestroy(opts);
  double gt[6] = {0, 0.05, 0, 2500, 0, -0.05};
  ds->SetGeoTransform(gt);
  GDALClose(ds);
  EXPECT_LT(fs::file_size(tmp("huge.tif")), 1000000u);  // 10 GB declared in under 1 MB
  EXPECT_HAS(raster_error(tmp("huge.tif")), "more than the limit");
  io::RasterOptions small;
  small.max_cells = 5e5;  // a robot-side memory budget
  EXPECT_HAS(raster_error(kOlinda, small), "1000 x 1000 cells is more than the limit (500000 cells)");
}

TEST(BadInput, MapComplexBand) {
  GDALAllRegister();
  GDALDataset* ds = GetGDALDriverManager()->GetDriverByName("GTiff")->Create(tmp("cplx.tif").c_str(), 8, 8, 1, GDT_CFloat32, nullptr);
  double gt[6] = {0, 0.05, 0, 0.4, 0, -0.05};
  ds->SetGeoTransform(gt);
  GDALClose(ds);
  EXPECT_HAS(raster_error(tmp("cplx.tif")), "complex");
}

TEST(BadInput, MapIntegerBandIsMetresAndZRangeNeedsAnImageType) {
  GDALAllRegister();
  GDALDataset* ds = GetGDALDriverManager()->GetDriverByName("GTiff")->Create(tmp("int32.tif").c_str(), 8, 8, 1, GDT_Int32, nullptr);
  double gt[6] = {0, 0.05, 0, 0.4, 0, -0.05};
  ds->SetGeoTransform(gt);
  std::vector<std::int32_t> v(64, 12);
  ASSERT_EQ(ds->GetRasterBand(1)->RasterIO(GF_Write, 0, 0, 8, 8, v.data(), 8, 8, GDT_Int32, 0, 0), CE_None);
  GDALClose(ds);
  EXPECT_FLOAT_EQ(io::load_raster(tmp("int32.tif")).at(3, 3), 12.0f);  // integer DEMs (SRTM) are metres
  io::RasterOptions o;
  o.z_min = 0;
  o.z_max = 1;
  EXPECT_HAS(raster_error(tmp("int32.tif"), o), "8- or 16-bit");
}

TEST(BadInput, MapBadResolutionOption) {
  io::RasterOptions o;
  for (double r : {0.0, -0.05, std::nan("")}) {
    o.resolution = r;
    EXPECT_HAS(raster_error(kOlinda, o), "resolution must be a positive number");
  }
  EXPECT_THROW(ElevationMap(10, 10, 0.0), std::invalid_argument);
  EXPECT_THROW(ElevationMap(10, 10, -1.0), std::invalid_argument);
}

TEST(BadInput, MapResolutionCoarserThanTheRobot) {
  const ElevationMap coarse(20, 20, 10.0, 0.0, 200.0, std::vector<float>(400, 0.0f));  // 10 m cells
  try {
    GraphBuilder b(coarse, Params{});
    ADD_FAILURE() << "a 10 m map was accepted for a 0.3 m robot";
  } catch (const ParamError& e) {
    EXPECT_HAS(e.what(), "map resolution");
  }
}

TEST(BadInput, MapEmpty) {
  EXPECT_THROW(ElevationMap(0, 0, 0.05), std::invalid_argument);
  const ElevationMap none;
  EXPECT_THROW(GraphBuilder(none, Params{}), ParamError);
}

TEST(BadInput, MapOneCell) {
  const ElevationMap one(1, 1, 0.05, 0.0, 0.05, {0.0f});
  const BuildResult b = GraphBuilder(one, Params{}).build({0.025, 0.025});
  EXPECT_EQ(b.status, BuildStatus::StartUnknown);
  EXPECT_EQ(b.graph.node_count(), 0);
}

TEST(BadInput, MapAllUnknown) {
  const ElevationMap nan(200, 200, 0.05, 0.0, 10.0);  // all NaN
  EXPECT_EQ(nan.known_count(), 0u);
  const BuildResult b = GraphBuilder(nan, Params{}).build({5, 5});
  EXPECT_EQ(b.status, BuildStatus::StartUnknown);
  Planner p(b.graph, nan, Params{});
  EXPECT_EQ(p.plan({5, 5}, {6, 6}).status, PlanStatus::StartUnknown);
}

TEST(BadInput, MapNanAndInfMixedIn) {
  const ElevationMap m = mixed_map();
  EXPECT_TRUE(std::isnan(m.height_at({7.25, 7.25})));  // inf is unknown, like NaN
  EXPECT_EQ(plan_on(m, {1, 1}, {2.25, 2.25}).status, PlanStatus::GoalUnknown);
  EXPECT_EQ(plan_on(m, {1, 1}, {7.25, 7.25}).status, PlanStatus::GoalUnknown);
  EXPECT_TRUE(plan_on(m, {1, 1}, {4, 8}).found());  // the rest plans normally
}

// ---- parameters ------------------------------------------------------------------------------

TEST(BadInput, ParamGammaOutOfRange) {
  EXPECT_HAS(param_error([](Params& p) { p.gamma = -0.1; }), "gamma");
  EXPECT_HAS(param_error([](Params& p) { p.gamma = 1.5; }), "gamma");
}

TEST(BadInput, ParamSafetyFactorNegative) { EXPECT_HAS(param_error([](Params& p) { p.safety_factor = -1; }), "safety_factor"); }

TEST(BadInput, ParamRobotRadiusNotPositive) {
  EXPECT_HAS(param_error([](Params& p) { p.r_robot = 0; }), "r_robot");
  EXPECT_HAS(param_error([](Params& p) { p.r_robot = NAN; }), "r_robot");
}

TEST(BadInput, ParamExpansionRadiusNotAboveRobot) { EXPECT_HAS(param_error([](Params& p) { p.r_exp = 0.3; }), "r_exp"); }

TEST(BadInput, ParamStepHeightNotPositive) { EXPECT_HAS(param_error([](Params& p) { p.h_max = 0; }), "h_max"); }

TEST(BadInput, ParamZeroSamples) { EXPECT_HAS(param_error([](Params& p) { p.samples_per_expansion = 0; }), "samples_per_expansion"); }

TEST(BadInput, ParamUnknownYamlKeyWarnsWithItsName) {
  std::vector<std::string> w;
  const Params p = io::parse_params_yaml("r_robot: 0.25\nspeed_limit: 2\n", &w);
  EXPECT_EQ(p.r_robot, 0.25);
  ASSERT_EQ(w.size(), 1u);
  EXPECT_HAS(w[0], "speed_limit");
}

TEST(BadInput, ParamWrongYamlType) {
  try {
    io::parse_params_yaml("h_max: high\n");
    ADD_FAILURE();
  } catch (const ParamError& e) {
    EXPECT_HAS(e.what(), "h_max");
    EXPECT_HAS(e.what(), "expected a number");
  }
  EXPECT_THROW(io::parse_params_yaml("r_exp: [1, 2]\n"), ParamError);
  EXPECT_THROW(io::parse_params_yaml("- a list\n"), io::IoError);
  EXPECT_THROW(io::parse_params_yaml("r_robot: .nan\n"), ParamError);
}

// ---- requests --------------------------------------------------------------------------------

TEST(BadInput, RequestOffTheMap) {
  const ElevationMap m = mixed_map();
  EXPECT_EQ(plan_on(m, {-1, 1}, {4, 8}).status, PlanStatus::StartOffMap);
  EXPECT_EQ(plan_on(m, {1, 1}, {4, 80}).status, PlanStatus::GoalOffMap);
}

TEST(BadInput, RequestOnUnknownCells) {
  const ElevationMap m = mixed_map();
  EXPECT_EQ(plan_on(m, {2.25, 2.25}, {4, 8}).status, PlanStatus::StartUnknown);
}

TEST(BadInput, RequestOnUnstandableTerrain) {
  const ElevationMap m = mixed_map();  // the wall's edge at x = 5 - 5.3
  EXPECT_EQ(plan_on(m, {1, 1}, {5.0, 5}).status, PlanStatus::GoalNotStandable);
  EXPECT_EQ(plan_on(m, {5.0, 5}, {1, 1}).status, PlanStatus::StartNotStandable);
}

TEST(BadInput, RequestStartEqualsGoal) {
  const PlanResult r = plan_on(mixed_map(), {1, 1}, {1, 1});
  EXPECT_TRUE(r.found());
  EXPECT_EQ(r.metrics.length, 0.0);
}

TEST(BadInput, RequestGoalUnreachable) {
  const PlanResult r = plan_on(mixed_map(), {1, 1}, {8, 1});  // behind the wall, which spans the map
  EXPECT_EQ(r.status, PlanStatus::GoalNotOnGraph);
  EXPECT_HAS(r.message, "goal");
}

TEST(BadInput, RequestNotFiniteOrNegativeSafety) {
  const ElevationMap m = mixed_map();
  EXPECT_EQ(plan_on(m, {1, NAN}, {4, 8}).status, PlanStatus::InvalidRequest);
  EXPECT_EQ(plan_on(m, {1, 1}, {INFINITY, 8}).status, PlanStatus::InvalidRequest);
  EXPECT_EQ(plan_on(m, {1, 1}, {4, 8}, -1.0).status, PlanStatus::InvalidRequest);
}

TEST(BadInput, ParamYamlKeyThatIsNotAName) {
  // found by fuzz_params_yaml: a mapping used as a key made yaml-cpp throw past the loader
  EXPECT_THROW(io::parse_params_yaml("? {a: 1}\n: 2\n"), io::IoError);
  EXPECT_THROW(io::parse_params_yaml("? [r_robot]\n: 0.3\n"), io::IoError);
}

TEST(BadInput, PointCloudPcdHeaderGivenTwice) {
  // found by fuzz_pcd (valgrind: PCL 1.13's readBodyASCII writes into memory readHeader freed
  // when FIELDS comes twice with different counts): refused before PCL reads the body
  const std::string head1 = "VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH 2\nHEIGHT 1\nPOINTS 2\n";
  spit(tmp("twice.pcd"), head1 + "FIELDS x y z i\nDATA ascii\n0 0 0\n1 1 1\n");
  io::PointCloudOptions o;
  o.resolution = 0.5;
  o.min_points = 1;
  try {
    io::load_point_cloud(tmp("twice.pcd"), o);
    ADD_FAILURE() << "a PCD header with FIELDS twice was read";
  } catch (const io::IoError& e) {
    EXPECT_HAS(e.what(), "FIELDS given twice");
  }
  spit(tmp("sizes.pcd"), "FIELDS x y z\nSIZE 4 4\nTYPE F F F\nWIDTH 1\nHEIGHT 1\nPOINTS 1\nDATA ascii\n0 0 0\n");
  EXPECT_THROW(io::load_point_cloud(tmp("sizes.pcd"), o), io::IoError);
  spit(tmp("ok.pcd"), head1 + "DATA ascii\n0 0 0\n1 1 1\n");
  EXPECT_EQ(io::load_point_cloud(tmp("ok.pcd"), o).known_count(), 2u);
}

TEST(BadInput, MapWithHugeStorageBlocks) {
  // found by fuzz_geotiff: few cells, but pixel-interleaved blocks of thousands of bands, which
  // GDAL would read as one allocation of gigabytes
  GDALAllRegister();
  char** opts = nullptr;
  opts = CSLSetNameValue(opts, "SPARSE_OK", "TRUE");
  opts = CSLSetNameValue(opts, "INTERLEAVE", "PIXEL");
  opts = CSLSetNameValue(opts, "BLOCKYSIZE", "1");
  GDALDataset* ds = GetGDALDriverManager()->GetDriverByName("GTiff")->Create(tmp("bands.tif").c_str(), 65535, 2, 2000,
                                                                              GDT_Float64, opts);
  CSLDestroy(opts);
  ASSERT_TRUE(ds);
  double gt[6] = {0, 0.05, 0, 0.1, 0, -0.05};
  ds->SetGeoTransform(gt);
  GDALClose(ds);
  EXPECT_HAS(raster_error(tmp("bands.tif")), "storage blocks need");
}

TEST(BadInput, PointCloudHeaderClaimsMorePointsThanTheFileHolds) {
  // a 240 KB file whose header claims 1e8 points: PCL's readHeader zero-filled 1.2 GB (30 s)
  // before the claim was refused; now the claim is checked against the file size first
  io::PointCloudOptions o;
  o.resolution = 0.1;
  o.min_points = 1;
  const std::string pcd_head = "VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH 100000000\nHEIGHT 1\nPOINTS 100000000\n";
  const auto error_of = [&](const std::string& file) {
    try {
      io::load_point_cloud(file, o);
    } catch (const io::IoError& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  spit(tmp("claim_bin.pcd"), pcd_head + "DATA binary\n" + std::string(240000, '\0'));
  EXPECT_HAS(error_of(tmp("claim_bin.pcd")), "announces 100000000 points, which need at least 1200000000 bytes");
  std::string ascii;
  for (int k = 0; k < 40000; ++k) ascii += "1 2 3\n";
  spit(tmp("claim_ascii.pcd"), pcd_head + "DATA ascii\n" + ascii);
  EXPECT_HAS(error_of(tmp("claim_ascii.pcd")), "announces 100000000 points");
  spit(tmp("claim_lzf.pcd"), pcd_head + "DATA binary_compressed\n" + std::string(1000, '\0'));
  EXPECT_HAS(error_of(tmp("claim_lzf.pcd")), "announces 100000000 points");
  const std::string ply_head = "ply\nformat binary_little_endian 1.0\nelement vertex 100000000\nproperty float x\nproperty float y\nproperty float z\nend_header\n";
  spit(tmp("claim.ply"), ply_head + std::string(240000, '\0'));
  EXPECT_HAS(error_of(tmp("claim.ply")), "announces 100000000 element records, which need at least 1200000000 bytes");
  // the same headers with the data they announce still load
  const std::string small_head = "VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH 3\nHEIGHT 1\nPOINTS 3\n";
  const float xyz[9] = {0, 0, 0, 1, 0, 0, 0, 1, 0};
  spit(tmp("ok_bin.pcd"), small_head + "DATA binary\n" + std::string(reinterpret_cast<const char*>(xyz), sizeof xyz));
  EXPECT_EQ(io::load_point_cloud(tmp("ok_bin.pcd"), o).known_count(), 3u);
  spit(tmp("ok.ply"), "ply\nformat binary_little_endian 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\nend_header\n" +
                          std::string(reinterpret_cast<const char*>(xyz), sizeof xyz));
  EXPECT_EQ(io::load_point_cloud(tmp("ok.ply"), o).known_count(), 3u);
}

TEST(BadInput, ParamsThatSizeTheWorkBeyondReason) {
  // smoothing_step 1e-6 passed validation and took 40 s and 2.5 GB for one path
  EXPECT_HAS(param_error([](Params& p) { p.smoothing_step = 1e-6; }), "smoothing_step");
  EXPECT_HAS(param_error([](Params& p) { p.safety_factor = 1e300; }), "safety_factor");
  EXPECT_HAS(param_error([](Params& p) { p.max_nodes = 2'000'000'000; }), "max_nodes");
  EXPECT_HAS(param_error([](Params& p) { p.goal_tolerance = 1e12; }), "goal_tolerance");
  // against the map: a step under a tenth of a cell, radii far beyond the map or the cell size
  const ElevationMap m = test::flat(10.0, 0.05);
  const auto map_error = [&](auto set) {
    Params p;
    set(p);
    try {
      GraphBuilder(m, p);
    } catch (const ParamError& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  EXPECT_HAS(map_error([](Params& p) { p.smoothing_step = 0.002; }), "smoothing_step");
  EXPECT_HAS(map_error([](Params& p) { p.r_robot = 20.0, p.r_exp = 40.0; }), "r_robot");  // 400 cells
  EXPECT_HAS(map_error([](Params& p) { p.r_exp = 13.0; }), "r_exp");
  EXPECT_EQ(map_error([](Params& p) { p.smoothing_step = 0.005, p.r_robot = 2.0, p.r_exp = 4.0; }), "");
}

TEST(BadInput, MapWithImpossibleHeights) {
  // heights a corrupt file decodes to: infinite, or 3.4e38 (found with a flipped byte in a
  // DEFLATE GeoTIFF, which libtiff decodes without an error). NaN and nodata stay "unknown".
  GDALAllRegister();
  GDALDataset* ds = GetGDALDriverManager()->GetDriverByName("GTiff")->Create(tmp("wild.tif").c_str(), 40, 30, 1, GDT_Float32, nullptr);
  ASSERT_TRUE(ds);
  double gt[6] = {0, 0.1, 0, 3.0, 0, -0.1};
  ds->SetGeoTransform(gt);
  std::vector<float> z(40 * 30, 1.0f);
  z[5] = std::nanf("");  // unknown, fine
  z[7 * 40 + 3] = 3.4e38f;
  z[8 * 40 + 9] = INFINITY;
  z[9 * 40 + 1] = -2e5f;
  ASSERT_EQ(ds->GetRasterBand(1)->RasterIO(GF_Write, 0, 0, 40, 30, z.data(), 40, 30, GDT_Float32, 0, 0), CE_None);
  GDALClose(ds);
  const std::string e = raster_error(tmp("wild.tif"));
  EXPECT_HAS(e, "3 cells hold heights that are infinite or beyond +-100000 m");
  EXPECT_HAS(e, "row 7 column 3");
  io::RasterOptions o;
  o.max_abs_height = 1e39;  // a looser bound still refuses infinity
  EXPECT_HAS(raster_error(tmp("wild.tif"), o), "1 cell holds");
  o.max_abs_height = 0;
  EXPECT_HAS(raster_error(tmp("wild.tif"), o), "max_abs_height");
}

TEST(BadInput, MapDeflateGeoTiffWithFlippedBytes) {
  // olinda as a DEFLATE GeoTIFF with one byte flipped in the middle: refused one way or the
  // other (a decoding error, or heights no terrain has), never loaded as garbage
  GDALAllRegister();
  GDALDataset* src = static_cast<GDALDataset*>(GDALOpen(kOlinda.c_str(), GA_ReadOnly));
  ASSERT_TRUE(src);
  char** opts = CSLSetNameValue(nullptr, "COMPRESS", "DEFLATE");
  GDALDataset* out = GetGDALDriverManager()->GetDriverByName("GTiff")->CreateCopy(tmp("deflate.tif").c_str(), src, FALSE, opts, nullptr, nullptr);
  CSLDestroy(opts);
  GDALClose(src);
  ASSERT_TRUE(out);
  GDALClose(out);
  const std::string good = slurp(tmp("deflate.tif"));
  EXPECT_EQ(raster_error(tmp("deflate.tif")), "");
  int refused = 0, tried = 0;
  for (const double at : {0.5, 0.37, 0.61, 0.83}) {
    std::string bad = good;
    bad[static_cast<std::size_t>(at * bad.size())] ^= 0x10;
    spit(tmp("flipped.tif"), bad);
    ++tried;
    try {
      const ElevationMap m = io::load_raster(tmp("flipped.tif"));
      // loaded: then every height is one the original has a neighbour of (no garbage range)
      const auto [lo, hi] = m.height_range();
      EXPECT_GE(lo, -1e5);
      EXPECT_LE(hi, 1e5);
    } catch (const io::IoError& e) {
      ++refused;
      const std::string msg = e.what();
      EXPECT_TRUE(msg.find("decoding") != std::string::npos || msg.find("reading the heights failed") != std::string::npos ||
                  msg.find("beyond") != std::string::npos)
          << msg;
    }
  }
  EXPECT_GT(refused, 0) << "of " << tried;
}
