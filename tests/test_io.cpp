#include <gdal_priv.h>
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <nlohmann/json.hpp>

#include "terrains.hpp"
#include "trg/builder.hpp"
#include "trg/io.hpp"
#include "trg/planner.hpp"

using namespace trg;
namespace fs = std::filesystem;

namespace {
std::string tmp(const std::string& name) { return (fs::path(::testing::TempDir()) / ("trg_io_" + name)).string(); }

// Writes a raster with GDAL: `driver` GTiff or PNG, band type, geotransform optional.
void write_raster(const std::string& file, const char* driver, GDALDataType type, int cols, int rows,
                  const std::vector<double>& values, const double* gt, std::optional<double> nodata = {}) {
  GDALAllRegister();
  GDALDriver* mem = GetGDALDriverManager()->GetDriverByName("MEM");
  GDALDataset* ds = mem->Create("", cols, rows, 1, type, nullptr);
  if (gt) ds->SetGeoTransform(const_cast<double*>(gt));
  GDALRasterBand* b = ds->GetRasterBand(1);
  if (nodata) b->SetNoDataValue(*nodata);
  std::vector<double> v = values;
  ASSERT_EQ(b->RasterIO(GF_Write, 0, 0, cols, rows, v.data(), cols, rows, GDT_Float64, 0, 0), CE_None);
  GDALDriver* out = GetGDALDriverManager()->GetDriverByName(driver);
  GDALDataset* copy = out->CreateCopy(file.c_str(), ds, FALSE, nullptr, nullptr, nullptr);
  ASSERT_NE(copy, nullptr);
  GDALClose(copy);
  GDALClose(ds);
}

std::string load_error(const std::string& file, const io::RasterOptions& o = {}) {
  try {
    io::load_raster(file, o);
  } catch (const io::IoError& e) {
    return e.what();
  }
  return "";
}
}  // namespace

TEST(LoadRaster, BundledGeoTiffKeepsItsGeotransformAndHeights) {
  const ElevationMap m = io::load_raster(std::string(TRG_DATA_DIR) + "/olinda_50m.tif");
  EXPECT_EQ(m.rows(), 1000);
  EXPECT_EQ(m.cols(), 1000);
  EXPECT_DOUBLE_EQ(m.resolution(), 0.05);
  EXPECT_DOUBLE_EQ(m.x_min(), 0.0);
  EXPECT_DOUBLE_EQ(m.y_max(), 50.0);
  EXPECT_EQ(m.known_count(), 1000000u);
  const auto [lo, hi] = m.height_range();
  EXPECT_NEAR(lo, 0.0, 1e-3);
  EXPECT_NEAR(hi, 1.371, 1e-3);
}

TEST(LoadRaster, NodataBecomesUnknownAndOriginIsKept) {
  const double gt[6] = {500000.0, 0.5, 0.0, 4100000.0, 0.0, -0.5};
  std::vector<double> v = {1, 2, 3, -9999, 5, 6};
  const std::string f = tmp("nodata.tif");
  write_raster(f, "GTiff", GDT_Float32, 3, 2, v, gt, -9999.0);
  const ElevationMap m = io::load_raster(f);
  EXPECT_DOUBLE_EQ(m.x_min(), 500000.0);
  EXPECT_DOUBLE_EQ(m.y_max(), 4100000.0);
  EXPECT_DOUBLE_EQ(m.resolution(), 0.5);
  EXPECT_FLOAT_EQ(m.at(0, 2), 3.0f);
  EXPECT_TRUE(std::isnan(m.at(1, 0)));
  EXPECT_EQ(m.known_count(), 5u);
  // world coordinates are in the raster's own frame
  EXPECT_FLOAT_EQ(m.height_at({500001.2, 4099999.2}), 6.0f);
}

TEST(LoadRaster, PngHeightmapWithResolutionAndZRange) {
  std::vector<double> v = {0, 255, 51, 102};
  const std::string f = tmp("height.png");
  write_raster(f, "PNG", GDT_Byte, 2, 2, v, nullptr);
  io::RasterOptions o;
  o.resolution = 0.1;
  o.z_min = -1.0;
  o.z_max = 1.55;
  const ElevationMap m = io::load_raster(f, o);
  EXPECT_DOUBLE_EQ(m.resolution(), 0.1);
  EXPECT_DOUBLE_EQ(m.x_min(), 0.0);
  EXPECT_DOUBLE_EQ(m.y_max(), 0.2);
  EXPECT_NEAR(m.at(0, 0), -1.0, 1e-6);
  EXPECT_NEAR(m.at(0, 1), 1.55, 1e-6);
  EXPECT_NEAR(m.at(1, 0), -1.0 + 0.2 * 2.55, 1e-5);
  // without a resolution a PNG has no metric frame
  EXPECT_NE(load_error(f).find("resolution"), std::string::npos);
}

TEST(LoadRaster, BadFilesGiveErrorsNamingTheFileAndTheProblem) {
  const std::string missing = tmp("does_not_exist.tif");
  EXPECT_NE(load_error(missing).find("no such file"), std::string::npos);
  EXPECT_NE(load_error(::testing::TempDir()).find("directory"), std::string::npos);
  const std::string text = tmp("garbage.tif");
  std::ofstream(text) << "this is not a raster\n";
  const std::string e = load_error(text);
  EXPECT_NE(e.find(text), std::string::npos);
  EXPECT_NE(e.find("not a raster"), std::string::npos);
  // a truncated GeoTIFF: the header survives, the data do not
  const std::string trunc = tmp("truncated.tif");
  {
    std::ifstream in(std::string(TRG_DATA_DIR) + "/olinda_50m.tif", std::ios::binary);
    std::vector<char> head(200000);
    in.read(head.data(), head.size());
    std::ofstream(trunc, std::ios::binary).write(head.data(), head.size());
  }
  EXPECT_FALSE(load_error(trunc).empty());
  const std::string empty = tmp("empty.tif");
  std::ofstream(empty).close();
  EXPECT_FALSE(load_error(empty).empty());
  // rotated and non-square pixels
  const double rot[6] = {0, 1, 0.1, 10, 0.0, -1};
  write_raster(tmp("rot.tif"), "GTiff", GDT_Float32, 2, 2, {1, 2, 3, 4}, rot);
  EXPECT_NE(load_error(tmp("rot.tif")).find("rotat"), std::string::npos);
  const double rect[6] = {0, 1, 0, 10, 0.0, -2};
  write_raster(tmp("rect.tif"), "GTiff", GDT_Float32, 2, 2, {1, 2, 3, 4}, rect);
  EXPECT_NE(load_error(tmp("rect.tif")).find("square"), std::string::npos);
  io::RasterOptions bad;
  bad.band = 2;
  EXPECT_NE(load_error(std::string(TRG_DATA_DIR) + "/olinda_50m.tif", bad).find("band"), std::string::npos);
}

TEST(ParamsYaml, ReadsFieldsWarnsOnUnknownKeysAndNamesBadOnes) {
  std::vector<std::string> warnings;
  const Params p = io::parse_params_yaml("r_robot: 0.25\nr_exp: 0.5\nGamma: 10\nseed: 99\nbogus_key: 1\n", &warnings);
  EXPECT_DOUBLE_EQ(p.r_robot, 0.25);
  EXPECT_DOUBLE_EQ(p.r_exp, 0.5);
  EXPECT_DOUBLE_EQ(p.safety_factor, 10.0);
  EXPECT_EQ(p.seed, 99u);
  EXPECT_DOUBLE_EQ(p.h_max, 0.16);  // unspecified fields keep the defaults
  ASSERT_EQ(warnings.size(), 1u);
  EXPECT_NE(warnings[0].find("bogus_key"), std::string::npos);
  const auto error = [](const std::string& text) -> std::string {
    try {
      io::parse_params_yaml(text);
    } catch (const std::exception& e) {
      return e.what();
    }
    return "";
  };
  EXPECT_NE(error("h_max: tall\n").find("h_max"), std::string::npos);
  EXPECT_NE(error("samples_per_expansion: 2.5\n").find("samples_per_expansion"), std::string::npos);
  EXPECT_NE(error("gamma: 3\n").find("gamma"), std::string::npos);
  EXPECT_NE(error("r_exp: [1, 2]\n").find("r_exp"), std::string::npos);
  EXPECT_NE(error("r_robot: 0.3\n  bad indent: [\n").find("YAML"), std::string::npos);
  EXPECT_NE(error("- 1\n- 2\n").find("mapping"), std::string::npos);
  EXPECT_NO_THROW(io::parse_params_yaml(""));
  try {
    io::load_params_yaml(tmp("missing.yaml"));
    FAIL();
  } catch (const io::IoError& e) {
    EXPECT_NE(std::string(e.what()).find("missing.yaml"), std::string::npos);
  }
}

TEST(Export, PathCsvJsonAndGeoJsonCarryThePathAndMetrics) {
  const ElevationMap m = test::sine_hills(0.3, 6.0, 10.0);
  const Params p;
  const BuildResult b = GraphBuilder(m, p).build({2, 2});
  Planner pl(b.graph, m, p);
  const PlanResult r = pl.plan({2, 2}, {8, 7});
  ASSERT_TRUE(r.found());
  io::write_plan(tmp("p.csv"), r, 3.0);
  io::write_plan(tmp("p.json"), r, 3.0);
  io::write_plan(tmp("p.geojson"), r, 3.0);
  EXPECT_THROW(io::write_plan(tmp("p.txt"), r, 3.0), io::IoError);
  EXPECT_THROW(io::write_plan("/nonexistent_dir/p.csv", r, 3.0), io::IoError);
  std::ifstream csv(tmp("p.csv"));
  std::string line;
  std::getline(csv, line);
  EXPECT_EQ(line, "x,y,z,s,w,r_lon,r_lat,slope_deg,zone,margin");  // the plan's per-segment risk after w
  int rows = 0;
  double last_s = 0;
  while (std::getline(csv, line)) {
    ++rows;
    double x, y, z, s, w;
    ASSERT_EQ(std::sscanf(line.c_str(), "%lf,%lf,%lf,%lf,%lf", &x, &y, &z, &s, &w), 5);
    last_s = s;
  }
  EXPECT_EQ(rows, static_cast<int>(r.path.points.size()));
  EXPECT_NEAR(last_s, r.metrics.length, 1e-3);
  const auto j = nlohmann::json::parse(std::ifstream(tmp("p.json")));
  EXPECT_EQ(j["status"], "found");
  EXPECT_NEAR(j["normalised_risk"].get<double>(), r.metrics.normalised_risk, 1e-12);
  EXPECT_EQ(j["path"].size(), r.path.points.size());
  const auto gj = nlohmann::json::parse(std::ifstream(tmp("p.geojson")));
  EXPECT_EQ(gj["type"], "FeatureCollection");
  EXPECT_EQ(gj["features"][0]["geometry"]["type"], "LineString");
  EXPECT_DOUBLE_EQ(gj["features"][0]["geometry"]["coordinates"][0][0].get<double>(), 2.0);
  io::write_graph_json(tmp("g.json"), b.graph);
  const auto gg = nlohmann::json::parse(std::ifstream(tmp("g.json")));
  EXPECT_EQ(gg["nodes"].size(), static_cast<std::size_t>(b.graph.node_count()));
  EXPECT_EQ(gg["edges"].size(), static_cast<std::size_t>(b.graph.edge_count()));
  EXPECT_EQ(gg["nodes"][0][3], "valid");
}

TEST(ParamsYaml, EveryFieldRoundTripsThroughYaml) {
  // the one field list (for_each_param) drives the loader: a YAML naming every field with a
  // non-default value must set every one of them
  Params want;
  want.r_robot = 0.25, want.r_exp = 0.55, want.h_max = 0.12, want.gamma = 0.3, want.safety_factor = 7;
  want.samples_per_expansion = 9, want.seed = 1234, want.min_known_fraction = 0.7, want.step_check = false;
  want.max_nodes = 777, want.goal_tolerance = 0.4, want.subgoal_tolerance = 0.6, want.smoothing_window = 7;
  want.smoothing_step = 0.2;
  std::string yaml;
  int fields = 0;
  for_each_param(want, [&](const char* name, const auto& v) {
    std::ostringstream line;
    line << std::boolalpha << name << ": " << v << "\n";
    yaml += line.str();
    ++fields;
  });
  const Params got = io::parse_params_yaml(yaml);
  int same = 0;
  for_each_param(got, [&](const char* name, const auto& v) {
    bool match = false;
    for_each_param(want, [&](const char* n2, const auto& w) {
      if (std::string(name) == n2) match = static_cast<double>(v) == static_cast<double>(w);
    });
    EXPECT_TRUE(match) << name;
    same += match;
  });
  EXPECT_EQ(same, fields);
  EXPECT_EQ(fields, 15);
}
