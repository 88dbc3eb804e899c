// Zones from files (issue 16): GeoJSON polygons in the map frame and in longitude/latitude on a
// UTM map, raster masks, and every kind of bad input refused with one line naming it.
#include <gdal_priv.h>
#include <ogr_geometry.h>
#include <cpl_string.h>
#include <gdal_alg.h>
#include <gtest/gtest.h>
#include <ogr_spatialref.h>
#include <unistd.h>

#include <cmath>
#include <cstring>
#include <iterator>
#include <filesystem>
#include <fstream>
#include <functional>
#include <string>
#include <random>

#include "trg/io.hpp"
#include "trg/load_map.hpp"
#include "trg/zones_io.hpp"

using namespace trg;
namespace fs = std::filesystem;

namespace {
std::string tmp_path(const std::string& name) {
  const fs::path dir = fs::temp_directory_path() / ("trg_zones_io_tests_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  return (dir / name).string();
}

std::string write(const std::string& name, const std::string& text) {
  const std::string f = tmp_path(name);
  std::ofstream(f) << text;
  return f;
}

/// A GeoJSON Polygon feature collection with one ring.
std::string polygon(const std::vector<std::pair<double, double>>& ring, const std::string& crs_member = "") {
  std::string s = "{\"type\":\"FeatureCollection\"," + crs_member +
                  "\"features\":[{\"type\":\"Feature\",\"properties\":{},\"geometry\":{\"type\":\"Polygon\",\"coordinates\":[[";
  char buf[96];
  for (std::size_t k = 0; k < ring.size(); ++k) {
    std::snprintf(buf, sizeof buf, "%s[%.10f,%.10f]", k ? "," : "", ring[k].first, ring[k].second);
    s += buf;
  }
  return s + "]]}}]}";
}

std::vector<std::pair<double, double>> square(double x0, double y0, double x1, double y1) {
  return {{x0, y0}, {x1, y0}, {x1, y1}, {x0, y1}, {x0, y0}};
}

const std::string kOlinda = std::string(TRG_DATA_DIR) + "/olinda_50m.tif";

// Olinda (Brazil) in UTM zone 25 south (EPSG:32725), as test_georef.cpp places it
constexpr double kEast = 295000.0, kNorth = 9116000.0;

const std::string& utm_tif() {
  static const std::string file = [] {
    const ElevationMap m = io::load_raster(kOlinda);
    GDALAllRegister();
    const std::string f = tmp_path("olinda_utm25s.tif");
    GDALDriver* drv = GetGDALDriverManager()->GetDriverByName("GTiff");
    GDALDataset* ds = drv->Create(f.c_str(), m.cols(), m.rows(), 1, GDT_Float32, nullptr);
    double gt[6] = {kEast, m.resolution(), 0.0, kNorth + m.rows() * m.resolution(), 0.0, -m.resolution()};
    ds->SetGeoTransform(gt);
    OGRSpatialReference srs;
    srs.importFromEPSG(32725);
    ds->SetSpatialRef(&srs);
    EXPECT_EQ(ds->GetRasterBand(1)->RasterIO(GF_Write, 0, 0, m.cols(), m.rows(), const_cast<float*>(m.heights().data()),
                                             m.cols(), m.rows(), GDT_Float32, 0, 0),
              CE_None);
    GDALClose(ds);
    return f;
  }();
  return file;
}

/// A one-band Byte GeoTIFF of `cols` x `rows` cells of `res` with north-west corner (x0, y1),
/// value f(col, row); `epsg` 0: no CRS; no geotransform when res <= 0.
std::string mask_tif(const std::string& name, int cols, int rows, double x0, double y1, double res, int epsg,
                     const std::function<int(int, int)>& f, const char* wkt = nullptr) {
  GDALAllRegister();
  const std::string file = tmp_path(name);
  GDALDataset* ds = GetGDALDriverManager()->GetDriverByName("GTiff")->Create(file.c_str(), cols, rows, 1, GDT_Byte, nullptr);
  if (res > 0) {
    double gt[6] = {x0, res, 0.0, y1, 0.0, -res};
    ds->SetGeoTransform(gt);
  }
  OGRSpatialReference srs;
  if (epsg) {
    srs.importFromEPSG(epsg);
    ds->SetSpatialRef(&srs);
  } else if (wkt) {
    srs.importFromWkt(wkt);
    ds->SetSpatialRef(&srs);
  }
  std::vector<unsigned char> v(static_cast<std::size_t>(cols) * rows);
  for (int r = 0; r < rows; ++r)
    for (int c = 0; c < cols; ++c) v[static_cast<std::size_t>(r) * cols + c] = static_cast<unsigned char>(f(c, r));
  EXPECT_EQ(ds->GetRasterBand(1)->RasterIO(GF_Write, 0, 0, cols, rows, v.data(), cols, rows, GDT_Byte, 0, 0), CE_None);
  GDALClose(ds);
  return file;
}

/// The IoError message of `f` ("" when it does not throw one).
std::string error_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const io::IoError& e) {
    return e.what();
  }
  return "";
}

bool in_zone(const ZoneMask& z, const ElevationMap& m, Point2 p, ZoneKind k) {
  const Cell c = m.cell_of(p);
  switch (k) {
    case ZoneKind::KeepOut: return z.keep_out(c.row, c.col);
    case ZoneKind::Allowed: return z.allowed(c.row, c.col);
    case ZoneKind::Avoid: return z.avoid(c.row, c.col) > 0.0f;
  }
  return false;
}
}  // namespace

TEST(ZonesIo, APolygonInTheMapFrameMarksTheCellsItTouches) {
  const io::LoadedMap lm = io::load_map(kOlinda);
  ASSERT_TRUE(lm.crs.empty());  // plain metres
  // a square off the cell boundaries: [20.02, 29.98] covers cells 400..599 whole, touches none beyond
  const std::string f = write("square.geojson", polygon(square(20.02, 20.02, 29.98, 29.98)));
  const ZoneMask z = io::load_zones(lm.map, lm.crs, {{ZoneKind::KeepOut, f, 0.0}});
  EXPECT_EQ(z.keep_out_cells(), 200u * 200u);
  EXPECT_TRUE(in_zone(z, lm.map, {25.0, 25.0}, ZoneKind::KeepOut));
  EXPECT_TRUE(in_zone(z, lm.map, {20.01, 29.99}, ZoneKind::KeepOut));  // touched corner cells count
  EXPECT_FALSE(in_zone(z, lm.map, {19.99, 25.0}, ZoneKind::KeepOut));
  EXPECT_FALSE(in_zone(z, lm.map, {25.0, 30.01}, ZoneKind::KeepOut));
  // a sliver thinner than a cell still marks every cell it crosses (all touched)
  const std::string thin = write("thin.geojson", polygon(square(10.01, 5.01, 39.99, 5.02)));
  const ZoneMask t = io::load_zones(lm.map, lm.crs, {{ZoneKind::Avoid, thin, 2.5}});
  EXPECT_EQ(t.avoid_cells(), 600u);
  EXPECT_FLOAT_EQ(t.avoid(lm.map.cell_of({25.0, 5.015}).row, lm.map.cell_of({25.0, 5.015}).col), 2.5f);
  // a MultiPolygon with a hole: the hole's cells stay out
  const std::string holed = write("holed.geojson", R"({"type":"Feature","properties":{},"geometry":{"type":"MultiPolygon",
    "coordinates":[[[[5.02,5.02],[14.98,5.02],[14.98,14.98],[5.02,14.98],[5.02,5.02]],[[8.02,8.02],[11.98,8.02],[11.98,11.98],[8.02,11.98],[8.02,8.02]]],
                   [[[40.02,40.02],[44.98,40.02],[44.98,44.98],[40.02,44.98],[40.02,40.02]]]]}})");
  const ZoneMask h = io::load_zones(lm.map, lm.crs, {{ZoneKind::Allowed, holed, 0.0}});
  EXPECT_TRUE(h.has_allowed());
  EXPECT_TRUE(in_zone(h, lm.map, {6.0, 6.0}, ZoneKind::Allowed));
  EXPECT_FALSE(in_zone(h, lm.map, {10.0, 10.0}, ZoneKind::Allowed));
  EXPECT_TRUE(in_zone(h, lm.map, {42.0, 42.0}, ZoneKind::Allowed));
  // 200^2 cells less the hole's inside (its ring runs through cells 160 and 239, which stay touched), and 100^2
  EXPECT_EQ(h.allowed_cells(), 200u * 200u - 78u * 78u + 100u * 100u);
  // zones of several files add up on one mask
  const ZoneMask both = io::load_zones(lm.map, lm.crs, {{ZoneKind::KeepOut, f, 0.0}, {ZoneKind::Avoid, thin, 2.5}});
  EXPECT_EQ(both.keep_out_cells(), z.keep_out_cells());
  EXPECT_EQ(both.avoid_cells(), t.avoid_cells());
  EXPECT_NE(both.signature(), z.signature());
  // the same from GeoJSON text
  ZoneMask text(lm.map);
  io::add_zone_geojson(text, lm.map, lm.crs, polygon(square(20.02, 20.02, 29.98, 29.98)), ZoneKind::KeepOut);
  EXPECT_EQ(text.signature(), z.signature());
}

TEST(ZonesIo, ALonLatPolygonLandsWhereItsUtmSquareIsOnAUtmMap) {
  const io::LoadedMap lm = io::load_map(utm_tif());
  ASSERT_EQ(lm.crs.epsg, 32725);
  const io::LonLatTransform tf(lm.crs);
  // the UTM square [E+20, E+30] x [N+20, N+30] as a lon/lat ring (densified: a UTM square is not
  // straight-sided in lon/lat, but over 10 m the difference is far below a cell)
  std::vector<std::pair<double, double>> ring;
  for (const auto& [x, y] : square(kEast + 20.0, kNorth + 20.0, kEast + 30.0, kNorth + 30.0)) {
    const Point2 ll = tf.to_lonlat({x, y});
    ring.emplace_back(ll.x, ll.y);
  }
  ASSERT_LT(ring[0].first, -34.0);  // Olinda: about 34.9 W, 8.0 S
  ASSERT_LT(ring[0].second, -7.0);
  const std::string f = write("lonlat.geojson", polygon(ring));  // RFC 7946: no crs member
  const ZoneMask z = io::load_zones(lm.map, lm.crs, {{ZoneKind::KeepOut, f, 0.0}});
  EXPECT_TRUE(in_zone(z, lm.map, {kEast + 25.0, kNorth + 25.0}, ZoneKind::KeepOut));
  EXPECT_TRUE(in_zone(z, lm.map, {kEast + 20.1, kNorth + 29.9}, ZoneKind::KeepOut));
  EXPECT_FALSE(in_zone(z, lm.map, {kEast + 19.8, kNorth + 25.0}, ZoneKind::KeepOut));
  EXPECT_FALSE(in_zone(z, lm.map, {kEast + 25.0, kNorth + 30.2}, ZoneKind::KeepOut));
  // 200 x 200 cells, and the touched cells of the boundary (corners land on cell edges up to PROJ's rounding)
  EXPECT_GE(z.keep_out_cells(), 200u * 200u);
  EXPECT_LE(z.keep_out_cells(), 202u * 202u);
  // the same square in UTM coordinates with a crs member naming the map's CRS
  const std::string utm = write("utm.geojson", polygon(square(kEast + 20.0, kNorth + 20.0, kEast + 30.0, kNorth + 30.0),
                                                       R"("crs":{"type":"name","properties":{"name":"urn:ogc:def:crs:EPSG::32725"}},)"));
  const ZoneMask u = io::load_zones(lm.map, lm.crs, {{ZoneKind::KeepOut, utm, 0.0}});
  EXPECT_TRUE(in_zone(u, lm.map, {kEast + 25.0, kNorth + 25.0}, ZoneKind::KeepOut));
  EXPECT_NEAR(static_cast<double>(u.keep_out_cells()), static_cast<double>(z.keep_out_cells()), 802.0);
  // UTM coordinates without a crs member are not longitude/latitude: refused, with what to do
  const std::string bare = write("bare.geojson", polygon(square(kEast + 20.0, kNorth + 20.0, kEast + 30.0, kNorth + 30.0)));
  const std::string e = error_of([&] { io::load_zones(lm.map, lm.crs, {{ZoneKind::KeepOut, bare, 0.0}}); });
  EXPECT_NE(e.find("not longitude/latitude"), std::string::npos) << e;
  EXPECT_NE(e.find("crs"), std::string::npos) << e;
  // ... unless the caller says they are map coordinates
  io::ZoneLoadOptions map_frame;
  map_frame.frame = io::ZoneFrame::Map;
  const ZoneMask m = io::load_zones(lm.map, lm.crs, {{ZoneKind::KeepOut, bare, 0.0}}, map_frame);
  EXPECT_EQ(m.signature(), u.signature());
  // a lon/lat polygon elsewhere on Earth is wholly off the map
  const std::string far = write("far.geojson", polygon(square(10.0, 50.0, 10.001, 50.001)));
  const std::string e2 = error_of([&] { io::load_zones(lm.map, lm.crs, {{ZoneKind::KeepOut, far, 0.0}}); });
  EXPECT_NE(e2.find("off the map"), std::string::npos) << e2;
}

TEST(ZonesIo, ARasterMaskIsResampledOntoTheMapsGrid) {
  const io::LoadedMap lm = io::load_map(utm_tif());
  // 0.5 m cells over the map's west half, nonzero in the block x in [E+10, E+15), y in (N+35, N+40]
  const std::string f = mask_tif("mask.tif", 50, 100, kEast, kNorth + 50.0, 0.5, 32725, [](int c, int r) {
    return (c >= 20 && c < 30 && r >= 20 && r < 30) ? 255 : 0;
  });
  const ZoneMask z = io::load_zones(lm.map, lm.crs, {{ZoneKind::KeepOut, f, 0.0}});
  EXPECT_EQ(z.keep_out_cells(), 100u * 100u);
  EXPECT_TRUE(in_zone(z, lm.map, {kEast + 12.5, kNorth + 37.5}, ZoneKind::KeepOut));
  EXPECT_FALSE(in_zone(z, lm.map, {kEast + 15.1, kNorth + 37.5}, ZoneKind::KeepOut));
  // the same mask in lon/lat degrees (EPSG:4326) is reprojected: roughly the same block
  const io::LonLatTransform tf(lm.crs);
  const Point2 nw = tf.to_lonlat({kEast, kNorth + 50.0}), se = tf.to_lonlat({kEast + 50.0, kNorth});
  const int n = 500;
  const double dx = (se.x - nw.x) / n, dy = (nw.y - se.y) / n;
  ASSERT_GT(dx, 0);
  const std::string g = mask_tif("mask4326.tif", n, n, nw.x, nw.y, dx, 4326, [&](int c, int r) {
    const Point2 p = tf.from_lonlat({nw.x + (c + 0.5) * dx, nw.y - (r + 0.5) * dy});
    return (p.x >= kEast + 10 && p.x < kEast + 15 && p.y > kNorth + 35 && p.y <= kNorth + 40) ? 1 : 0;
  });
  (void)dy;
  // (square pixels in degrees: the rows cover the height up to the ratio of the two sizes)
  const ZoneMask zg = io::load_zones(lm.map, lm.crs, {{ZoneKind::KeepOut, g, 0.0}});
  EXPECT_TRUE(in_zone(zg, lm.map, {kEast + 12.5, kNorth + 37.5}, ZoneKind::KeepOut));
  EXPECT_FALSE(in_zone(zg, lm.map, {kEast + 16.0, kNorth + 37.5}, ZoneKind::KeepOut));
  EXPECT_NEAR(static_cast<double>(zg.keep_out_cells()), 1e4, 1500.0);
  // without a geotransform: pixel for pixel, and only of the map's size
  const std::string same = mask_tif("same.tif", 1000, 1000, 0, 0, 0.0, 0, [](int c, int r) { return c < 10 && r < 5; });
  EXPECT_EQ(io::load_zones(lm.map, lm.crs, {{ZoneKind::Avoid, same, 1.0}}).avoid_cells(), 50u);
  const std::string small = mask_tif("small.tif", 10, 10, 0, 0, 0.0, 0, [](int, int) { return 1; });
  const std::string e = error_of([&] { io::load_zones(lm.map, lm.crs, {{ZoneKind::KeepOut, small, 0.0}}); });
  EXPECT_NE(e.find("the map's size"), std::string::npos) << e;
  // all zero on the map: nothing in the zone
  const std::string zero = mask_tif("zero.tif", 10, 10, kEast, kNorth + 50.0, 0.5, 32725, [](int, int) { return 0; });
  const std::string e2 = error_of([&] { io::load_zones(lm.map, lm.crs, {{ZoneKind::KeepOut, zero, 0.0}}); });
  EXPECT_NE(e2.find("no cell"), std::string::npos) << e2;
}

TEST(ZonesIo, PolygonsRasteriseOnTheirWindowAsOnTheWholeGrid) {
  // the loader rasterises a polygon on the window of the grid round it: every cell equals GDAL's
  // all-touched rasterisation of the same polygon on the whole map grid (triangles inside,
  // across the map's edge and along cell lines)
  const io::LoadedMap lm = io::load_map(kOlinda);
  const ElevationMap& m = lm.map;
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> u(-5.0, 55.0);
  for (int k = 0; k < 12; ++k) {
    std::vector<std::pair<double, double>> ring = {{u(rng), u(rng)}, {u(rng), u(rng)}, {u(rng), u(rng)}};
    if (k == 0) ring = {{10.0, 10.0}, {20.0, 10.0}, {10.0, 20.0}};  // corners on cell lines
    ring.push_back(ring.front());
    const std::string file = write("tri" + std::to_string(k) + ".geojson", polygon(ring));
    ZoneMask z;
    try {
      z = io::load_zones(m, lm.crs, {{ZoneKind::KeepOut, file, 0.0}});
    } catch (const io::IoError& e) {
      continue;  // a thin triangle wholly off the map or on no cell: nothing to compare
    }
    GDALAllRegister();
    GDALDataset* grid = GetGDALDriverManager()->GetDriverByName("MEM")->Create("", m.cols(), m.rows(), 1, GDT_Byte, nullptr);
    double gt[6] = {m.x_min(), m.resolution(), 0.0, m.y_max(), 0.0, -m.resolution()};
    grid->SetGeoTransform(gt);
    OGRPolygon poly;
    OGRLinearRing lr;
    for (const auto& [x, y] : ring) lr.addPoint(x, y);
    poly.addRing(&lr);
    OGRGeometryH h = OGRGeometry::ToHandle(&poly);
    int band = 1;
    double burn = 1.0;
    char** ro = CSLSetNameValue(nullptr, "ALL_TOUCHED", "TRUE");
    ASSERT_EQ(GDALRasterizeGeometries(GDALDataset::ToHandle(grid), 1, &band, 1, &h, nullptr, nullptr, &burn, ro, nullptr, nullptr), CE_None);
    CSLDestroy(ro);
    std::vector<std::uint8_t> ref(static_cast<std::size_t>(m.rows()) * m.cols());
    ASSERT_EQ(grid->GetRasterBand(1)->RasterIO(GF_Read, 0, 0, m.cols(), m.rows(), ref.data(), m.cols(), m.rows(), GDT_Byte, 0, 0), CE_None);
    GDALClose(grid);
    std::size_t differ = 0, marked = 0;
    for (int r = 0; r < m.rows(); ++r)
      for (int c = 0; c < m.cols(); ++c) {
        const bool want = ref[static_cast<std::size_t>(r) * m.cols() + c] != 0;
        differ += want != z.keep_out(r, c);
        marked += want;
      }
    EXPECT_EQ(differ, 0u) << "triangle " << k << " (" << marked << " cells)";
    EXPECT_EQ(z.keep_out_cells(), marked) << "triangle " << k;
  }
}

TEST(ZonesIo, BadZonesAreRefusedWithOneLineNamingTheProblem) {
  const io::LoadedMap lm = io::load_map(kOlinda);
  const auto refused = [&](const std::string& file, const std::string& want, ZoneKind k = ZoneKind::KeepOut,
                           double factor = 0.0, const io::ZoneLoadOptions& opt = {}) {
    const std::string e = error_of([&] { io::load_zones(lm.map, lm.crs, {{k, file, factor}}, opt); });
    EXPECT_NE(e.find(want), std::string::npos) << "wanted '" << want << "', got '" << e << "'";
    EXPECT_EQ(e.find('\n'), std::string::npos) << e;
    if (!e.empty()) EXPECT_NE(e.find(to_string(k)), std::string::npos) << e;
  };
  // a bow tie: self-intersecting
  refused(write("bowtie.geojson", polygon({{10, 10}, {20, 20}, {20, 10}, {10, 20}, {10, 10}})), "not valid");
  refused(write("empty.geojson", R"({"type":"Feature","properties":{},"geometry":{"type":"Polygon","coordinates":[]}})"), "empty");
  refused(write("line.geojson", R"({"type":"Feature","properties":{},"geometry":{"type":"LineString","coordinates":[[1,1],[2,2]]}})"),
          "LINESTRING");
  refused(write("nofeature.geojson", R"({"type":"FeatureCollection","features":[]})"), "no polygon");
  refused(write("off.geojson", polygon(square(100, 100, 110, 110))), "wholly off the map");
  refused(tmp_path("missing.geojson"), "no such file");
  refused(write("garbage.geojson", "{\"type\": \"Feat"), "neither polygons");
  refused(fs::temp_directory_path().string(), "not a regular file");
  // a raster mask in a format that follows references (VRT: other files; a FIFO hung GDAL)
  refused(write("mask.vrt", "<VRTDataset rasterXSize=\"4\" rasterYSize=\"4\"><VRTRasterBand dataType=\"Byte\" band=\"1\">"
                            "<SimpleSource><SourceFilename>/dev/zero</SourceFilename></SimpleSource></VRTRasterBand></VRTDataset>"),
          "VRT");
  // the avoid factor
  const std::string sq = write("sq.geojson", polygon(square(20.02, 20.02, 29.98, 29.98)));
  refused(sq, "avoid factor", ZoneKind::Avoid, 0.0);
  refused(sq, "avoid factor", ZoneKind::Avoid, -1.0);
  refused(sq, "avoid factor", ZoneKind::Avoid, std::nan(""));
  refused(sq, "avoid factor", ZoneKind::Avoid, 1e7);
  // hostile sizes: bounded before the work
  io::ZoneLoadOptions tight;
  tight.limits.max_vertices = 4;
  refused(sq, "vertices", ZoneKind::KeepOut, 0.0, tight);
  io::ZoneLoadOptions tiny;
  tiny.limits.max_file_bytes = 100;
  refused(sq, "bytes", ZoneKind::KeepOut, 0.0, tiny);
  io::ZoneLoadOptions few;
  few.limits.max_features = 1;
  refused(write("two.geojson", R"({"type":"FeatureCollection","features":[
    {"type":"Feature","properties":{},"geometry":{"type":"Polygon","coordinates":[[[1,1],[2,1],[2,2],[1,1]]]}},
    {"type":"Feature","properties":{},"geometry":{"type":"Polygon","coordinates":[[[3,3],[4,3],[4,4],[3,3]]]}}]})"),
          "features", ZoneKind::KeepOut, 0.0, few);
  io::ZoneLoadOptions cells;
  cells.limits.max_raster_cells = 100;
  refused(mask_tif("big.tif", 20, 20, 0, 50, 2.5, 0, [](int, int) { return 1; }), "cells", ZoneKind::KeepOut, 0.0, cells);
}

TEST(ZonesIo, PolygonsFarBeyondTheMapAreClippedToIt) {
  const io::LoadedMap lm = io::load_map(kOlinda);
  const std::size_t all = static_cast<std::size_t>(lm.map.rows()) * lm.map.cols();
  // triangles holding the whole map with corners at +-1e300 m and +-1e15 m: GDAL's rasteriser
  // hung on the first and marked no cell for the second ("covers no cell")
  for (const std::string big : {"1e300", "1e15"}) {
    const std::string f = write("huge.geojson", R"({"type":"Feature","properties":{},"geometry":{"type":"Polygon","coordinates":[[[-)" +
                                                    big + ",-" + big + "],[" + big + ",-" + big + "],[0," + big + "],[-" + big + ",-" +
                                                    big + "]]]}}");
    const ZoneMask z = io::load_zones(lm.map, lm.crs, {{ZoneKind::KeepOut, f, 0.0}});
    EXPECT_EQ(z.keep_out_cells(), all) << big;
  }
  // a far square plus one on the map: only the one on the map's cells, as when given alone
  const std::string two = write("far_and_near.geojson", R"({"type":"Feature","properties":{},"geometry":{"type":"MultiPolygon",
    "coordinates":[[[[1e12,1e12],[2e12,1e12],[2e12,2e12],[1e12,2e12],[1e12,1e12]]],
                   [[[20.02,20.02],[29.98,20.02],[29.98,29.98],[20.02,29.98],[20.02,20.02]]]]}})");
  EXPECT_EQ(io::load_zones(lm.map, lm.crs, {{ZoneKind::KeepOut, two, 0.0}}).keep_out_cells(), 200u * 200u);
  // a frame round the map with the map in its hole: nothing on the map
  const std::string frame = write("frame.geojson", R"({"type":"Feature","properties":{},"geometry":{"type":"Polygon",
    "coordinates":[[[-1e6,-1e6],[1e6,-1e6],[1e6,1e6],[-1e6,1e6],[-1e6,-1e6]],[[-10,-10],[60,-10],[60,60],[-10,60],[-10,-10]]]}})");
  const std::string e = error_of([&] { io::load_zones(lm.map, lm.crs, {{ZoneKind::KeepOut, frame, 0.0}}); });
  EXPECT_NE(e.find("covers no cell"), std::string::npos) << e;
  // a JSON text over the size limit is refused by its size, before GDAL parses it (it is not even GeoJSON)
  io::ZoneLoadOptions tiny;
  tiny.limits.max_file_bytes = 100;
  const std::string junk = write("junk.geojson", "\xEF\xBB\xBF  {" + std::string(200, ' ') + "\"not geojson\"");
  const std::string j = error_of([&] { io::load_zones(lm.map, lm.crs, {{ZoneKind::KeepOut, junk, 0.0}}, tiny); });
  EXPECT_NE(j.find("bytes, more than the limit"), std::string::npos) << j;
}

TEST(ZonesIo, ACrsThatCannotBeTransformedIsRefused) {
  const io::LoadedMap lm = io::load_map(utm_tif());
  // an engineering (local) CRS has no relation PROJ knows to UTM
  const char* local = R"(LOCAL_CS["site grid",LOCAL_DATUM["site",0],UNIT["metre",1],AXIS["X",EAST],AXIS["Y",NORTH]])";
  const std::string f = mask_tif("local.tif", 10, 10, 0, 50, 1.0, 0, [](int, int) { return 1; }, local);
  const std::string e = error_of([&] { io::load_zones(lm.map, lm.crs, {{ZoneKind::KeepOut, f, 0.0}}); });
  EXPECT_NE(e.find("cannot transform"), std::string::npos) << e;
}

TEST(ZonesIo, AvoidSpecsAreFileColonFactor) {
  const io::ZoneFile f = io::parse_avoid_spec("dir/meadow.geojson:2.5");
  EXPECT_EQ(f.kind, ZoneKind::Avoid);
  EXPECT_EQ(f.path, "dir/meadow.geojson");
  EXPECT_DOUBLE_EQ(f.factor, 2.5);
  EXPECT_EQ(io::parse_avoid_spec("a:b.geojson:1e3").path, "a:b.geojson");
  for (const char* bad : {"meadow.geojson", "meadow.geojson:", ":2", "meadow.geojson:two", "m.geojson:0", "m.geojson:-1",
                          "m.geojson:inf", "m.geojson:nan", "m.geojson:2000000", "m.geojson:2x"})
    EXPECT_THROW(io::parse_avoid_spec(bad), io::IoError) << bad;
  // below float range: 1e-320 reached ZoneMask::mark as 0 and failed there without naming the file
  const std::string tiny = error_of([] { io::parse_avoid_spec("m.geojson:1e-320"); });
  EXPECT_NE(tiny.find("too small"), std::string::npos) << tiny;
  const std::string huge = error_of([] { io::parse_avoid_spec("m.geojson:1e309"); });
  EXPECT_NE(huge.find("out of range"), std::string::npos) << huge;
  const io::LoadedMap lm = io::load_map(kOlinda);
  const std::string sq = write("tiny_factor.geojson", polygon(square(20.02, 20.02, 29.98, 29.98)));
  const std::string e = error_of([&] { io::load_zones(lm.map, lm.crs, {{ZoneKind::Avoid, sq, 1e-40}}); });
  EXPECT_NE(e.find("too small"), std::string::npos) << e;
  EXPECT_NE(e.find(sq), std::string::npos) << e;
}

// ---- graph files record the zones (format version 2) ----------------------------------------
#include <zlib.h>

#include "trg/builder.hpp"
#include "trg/graph_file.hpp"

namespace {
std::string slurp(const std::string& f) {
  std::ifstream in(f, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), {});
}
void put_u32(std::string& b, std::size_t at, std::uint32_t v) { std::memcpy(b.data() + at, &v, 4); }
}  // namespace

TEST(ZonesGraphFile, AGraphFileRecordsItsZonesAndAvoidFactorsAndReadsVersionOneAsWithout) {
  const io::LoadedMap lm = io::load_map(kOlinda);
  const ElevationMap& map = lm.map;
  const Params p;
  const std::string keep = write("gf_keep.geojson", polygon(square(20.0, 20.0, 30.0, 30.0)));
  const std::string soft = write("gf_soft.geojson", polygon(square(5.0, 5.0, 45.0, 15.0)));
  const ZoneMask z = io::load_zones(map, lm.crs, {{ZoneKind::KeepOut, keep, 0.0}, {ZoneKind::Avoid, soft, 2.0}});
  const BuildResult b = GraphBuilder(map, p, &z).build({10, 40});
  ASSERT_EQ(b.status, BuildStatus::Ok);
  int with_avoid = 0;
  for (const Edge& e : b.graph.edges()) with_avoid += e.alive && e.avoid > 0.0f;
  ASSERT_GT(with_avoid, 100);
  const std::string f = tmp_path("zoned.trg");
  io::save_graph(f, b.graph, p, map, {}, z.signature());
  io::GraphFile g = io::load_graph(f);
  EXPECT_EQ(g.version, 2u);
  EXPECT_EQ(g.zones, z.signature());
  ASSERT_EQ(g.graph.edge_count(), b.graph.edge_count());
  for (int e = 0; e < b.graph.edge_count(); ++e) EXPECT_EQ(g.graph.edge(e).avoid, b.graph.edge(e).avoid);
  // the same zones: used as it is; other zones or none: refused, naming both, unless re-checked
  EXPECT_TRUE(io::fit_graph_to_map(g, map, false, f, &z).same_map);
  const ZoneMask only_keep = io::load_zones(map, lm.crs, {{ZoneKind::KeepOut, keep, 0.0}});
  std::string msg;
  try {
    io::fit_graph_to_map(g, map, false, f, &only_keep);
  } catch (const io::MapMismatchError& e) {
    msg = e.what();
  }
  EXPECT_NE(msg.find("with zones of signature"), std::string::npos) << msg;
  EXPECT_NE(msg.find("--allow-map-mismatch"), std::string::npos) << msg;
  EXPECT_THROW(io::fit_graph_to_map(g, map, false, f, nullptr), io::MapMismatchError);
  // re-checked against the keep-out only: the avoid factors go, the keep-out stays honoured
  const io::MapFit fit = io::fit_graph_to_map(g, map, true, f, &only_keep);
  EXPECT_FALSE(fit.same_map);
  EXPECT_GT(fit.recheck.edges_reweighted, 100);
  EXPECT_EQ(g.zones, only_keep.signature());
  for (const Edge& e : g.graph.edges()) EXPECT_TRUE(!e.alive || e.avoid == 0.0f);
  // a graph with a larger keep-out than it was built with drops what the new zone forbids
  const std::string bigger = write("gf_big.geojson", polygon(square(15.0, 15.0, 35.0, 35.0)));
  const ZoneMask big = io::load_zones(map, lm.crs, {{ZoneKind::KeepOut, bigger, 0.0}});
  io::GraphFile g2 = io::load_graph(f);
  const io::MapFit fit2 = io::fit_graph_to_map(g2, map, true, f, &big);
  EXPECT_GT(fit2.recheck.nodes_dropped, 50);
  const RiskModel risk(map, p, &big);
  for (const Node& n : g2.graph.nodes())
    if (n.state != NodeState::Invalid) EXPECT_TRUE(risk.evaluate_node({n.p.x, n.p.y}).stable);

  // version 1 (no zone signature, no avoid factors): the same file without them, resealed
  const BuildResult plain = GraphBuilder(map, p).build({10, 40});
  const std::uint64_t marker = 0x0123456789abcdefull;
  const std::string f1 = tmp_path("v1.trg");
  io::save_graph(f1, plain.graph, p, map, {}, marker);
  std::string bytes = slurp(f1);
  const std::size_t at = bytes.find(std::string(reinterpret_cast<const char*>(&marker), 8));
  ASSERT_NE(at, std::string::npos);
  ASSERT_EQ(bytes[at + 8], 0);  // no avoid array
  bytes.erase(at, 9);
  put_u32(bytes, 8, 1);
  const std::uint64_t payload = bytes.size() - 32;
  std::memcpy(bytes.data() + 16, &payload, 8);
  put_u32(bytes, 24, static_cast<std::uint32_t>(crc32(0, reinterpret_cast<const Bytef*>(bytes.data() + 32), payload)));
  put_u32(bytes, 28, static_cast<std::uint32_t>(crc32(0, reinterpret_cast<const Bytef*>(bytes.data()), 28)));
  const io::GraphFile v1 = io::parse_graph(bytes, "v1");
  EXPECT_EQ(v1.version, 1u);
  EXPECT_EQ(v1.zones, 0u);
  EXPECT_EQ(v1.graph.live_edge_count(), plain.graph.live_edge_count());
  for (const Edge& e : v1.graph.edges()) EXPECT_EQ(e.avoid, 0.0f);
  // a damaged avoid factor is refused: the last f32 of the zoned file set to -1
  std::string dam = slurp(f);
  const float neg = -1.0f;
  std::memcpy(dam.data() + dam.size() - 4, &neg, 4);
  put_u32(dam, 24, static_cast<std::uint32_t>(crc32(0, reinterpret_cast<const Bytef*>(dam.data() + 32), dam.size() - 32)));
  put_u32(dam, 28, static_cast<std::uint32_t>(crc32(0, reinterpret_cast<const Bytef*>(dam.data()), 28)));
  std::string err;
  try {
    io::parse_graph(dam, "dam");
  } catch (const io::IoError& e) {
    err = e.what();
  }
  EXPECT_NE(err.find("avoid factor"), std::string::npos) << err;
}
