// The front door for map files (trg/load_map.hpp): one set of rules for the CLI, Python, serve
// and ROS, each rule tested on a real file.
#include <cpl_string.h>
#include <cpl_vsi.h>
#include <gdal_priv.h>
#include <gtest/gtest.h>
#include <ogr_spatialref.h>
#include <sys/resource.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <zlib.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <functional>
#include <limits>
#include <optional>

#include "trg/io.hpp"
#include "trg/load_map.hpp"
#include "trg/traversability_tif.hpp"

using namespace trg;
namespace fs = std::filesystem;

namespace {
const std::string kOlinda = std::string(TRG_DATA_DIR) + "/olinda_50m.tif";

std::string tmp(const std::string& name) {
  return (fs::path(::testing::TempDir()) / ("trg_load_map_" + std::to_string(::getpid()) + "_" + name)).string();
}

/// A raster written with GDAL: `bands` bands of `type`, band b's value at (row, col) from
/// value(b, row, col); geotransform and EPSG code optional; nodata optional.
void write(const std::string& file, const char* driver, GDALDataType type, int cols, int rows, int bands,
           const std::function<double(int, int, int)>& value, const double* gt = nullptr, int epsg = 0,
           std::optional<double> nodata = {}) {
  GDALAllRegister();
  GDALDataset* mem = GetGDALDriverManager()->GetDriverByName("MEM")->Create("", cols, rows, bands, type, nullptr);
  ASSERT_NE(mem, nullptr);
  if (gt) mem->SetGeoTransform(const_cast<double*>(gt));
  if (epsg) {
    OGRSpatialReference srs;
    srs.importFromEPSG(epsg);
    mem->SetSpatialRef(&srs);
  }
  for (int b = 1; b <= bands; ++b) {
    std::vector<double> v(static_cast<std::size_t>(rows) * cols);
    for (int r = 0; r < rows; ++r)
      for (int c = 0; c < cols; ++c) v[static_cast<std::size_t>(r) * cols + c] = value(b, r, c);
    GDALRasterBand* band = mem->GetRasterBand(b);
    if (nodata) band->SetNoDataValue(*nodata);
    ASSERT_EQ(band->RasterIO(GF_Write, 0, 0, cols, rows, v.data(), cols, rows, GDT_Float64, 0, 0), CE_None);
  }
  GDALDataset* out = GetGDALDriverManager()->GetDriverByName(driver)->CreateCopy(file.c_str(), mem, FALSE, nullptr, nullptr, nullptr);
  ASSERT_NE(out, nullptr);
  GDALClose(out);
  GDALClose(mem);
}

/// The field of the MapOptionError load_map throws ("" for another error, "none" for none) and its message.
std::pair<std::string, std::string> option_error(const std::string& file, const io::MapLoadOptions& o) {
  try {
    io::load_map(file, o);
  } catch (const io::MapOptionError& e) {
    return {e.field(), e.what()};
  } catch (const std::exception& e) {
    return {"", e.what()};
  }
  return {"none", ""};
}

bool has(const std::string& s, const std::string& part) { return s.find(part) != std::string::npos; }
}  // namespace

TEST(LoadMap, GeoTiffReadOnceWithItsHeightsAndCrs) {
  const io::LoadedMap m = io::load_map(kOlinda);
  EXPECT_EQ(m.kind, io::MapKind::Raster);
  EXPECT_EQ(m.band, 1);
  EXPECT_EQ(m.bands, 1);
  EXPECT_TRUE(m.crs.empty());
  EXPECT_TRUE(m.notes.empty());
  const ElevationMap r = io::load_raster(kOlinda);
  EXPECT_EQ(m.map.heights(), r.heights());
  EXPECT_DOUBLE_EQ(m.map.resolution(), 0.05);
  // a georeferenced copy in UTM zone 25S keeps its frame and its CRS
  const double gt[6] = {295000.0, 0.5, 0.0, 9116050.0, 0.0, -0.5};
  write(tmp("utm.tif"), "GTiff", GDT_Float32, 100, 100, 1, [](int, int r, int c) { return 0.01 * (r + c); }, gt, 32725);
  const io::LoadedMap u = io::load_map(tmp("utm.tif"));
  EXPECT_EQ(u.crs.epsg, 32725);
  EXPECT_DOUBLE_EQ(u.map.x_min(), 295000.0);
  EXPECT_DOUBLE_EQ(u.map.y_max(), 9116050.0);
}

TEST(LoadMap, AResolutionResamplesAGeoreferencedRasterKeepingItsFrame) {
  // z = 0.02 x + 0.01 y on 0.5 m cells in UTM zone 25S, with an unknown block; resampled to 1 m
  const double x0 = 295000.0, y1 = 9116050.0, res = 0.5;
  const double gt[6] = {x0, res, 0.0, y1, 0.0, -res};
  const auto plane = [&](double x, double y) { return 0.02 * (x - x0) + 0.01 * (y - (y1 - 50.0)); };
  write(tmp("plane.tif"), "GTiff", GDT_Float32, 100, 100, 1,
        [&](int, int r, int c) {
          if (r >= 40 && r < 60 && c >= 40 && c < 60) return -9999.0;  // 10 m x 10 m unknown
          return plane(x0 + (c + 0.5) * res, y1 - (r + 0.5) * res);
        },
        gt, 32725, -9999.0);
  io::MapLoadOptions o;
  o.resolution = 1.0;
  const io::LoadedMap m = io::load_map(tmp("plane.tif"), o);
  EXPECT_EQ(m.map.rows(), 50);
  EXPECT_EQ(m.map.cols(), 50);
  EXPECT_DOUBLE_EQ(m.map.resolution(), 1.0);
  EXPECT_DOUBLE_EQ(m.map.x_min(), x0);  // the frame, not (0, 0): the GeoJSON path stays where the map is
  EXPECT_DOUBLE_EQ(m.map.y_max(), y1);
  EXPECT_EQ(m.crs.epsg, 32725);
  EXPECT_DOUBLE_EQ(m.resampled_from, 0.5);
  ASSERT_EQ(m.notes.size(), 1u);
  EXPECT_TRUE(has(m.notes[0], "resampled from 0.5 m to 1 m")) << m.notes[0];
  // bilinear reproduces a plane exactly away from the unknown block
  for (const Point2 p : {Point2{x0 + 5.5, y1 - 5.5}, Point2{x0 + 44.5, y1 - 30.5}, Point2{x0 + 12.5, y1 - 47.5}})
    EXPECT_NEAR(m.map.height_at(p), plane(p.x, p.y), 1e-4) << p.x << ", " << p.y;
  // the unknown block stays unknown (its middle; its rim may take its known neighbours)
  for (const Point2 p : {Point2{x0 + 25.5, y1 - 25.5}, Point2{x0 + 22.5, y1 - 27.5}})
    EXPECT_TRUE(std::isnan(m.map.height_at(p))) << p.x << ", " << p.y;
  // olinda at 0.1 m is still the 50 m map (the issue: it became 100 m)
  o.resolution = 0.1;
  const io::LoadedMap ol = io::load_map(kOlinda, o);
  EXPECT_EQ(ol.map.cols(), 500);
  EXPECT_DOUBLE_EQ(ol.map.x_max(), 50.0);
  EXPECT_DOUBLE_EQ(ol.map.y_min(), 0.0);
  // a resolution that would make a huge map is refused before any memory is taken
  o.resolution = 1e-5;
  const auto [field, msg] = option_error(kOlinda, o);
  EXPECT_EQ(field, "resolution") << msg;
  EXPECT_TRUE(has(msg, "more than the limit")) << msg;
  // load_raster no longer lets a resolution misplace a georeferenced raster
  io::RasterOptions ro;
  ro.resolution = 0.1;
  try {
    io::load_raster(kOlinda, ro);
    ADD_FAILURE() << "a resolution on a georeferenced raster was taken";
  } catch (const io::IoError& e) {
    EXPECT_TRUE(has(e.what(), "geotransform")) << e.what();
  }
}

TEST(LoadMap, AnIntegerImageWithoutGeotransformNeedsAZRange) {
  write(tmp("h16.png"), "PNG", GDT_UInt16, 40, 30, 1, [](int, int r, int c) { return 100.0 * (r + c); });
  io::MapLoadOptions o;
  o.resolution = 0.1;
  auto [field, msg] = option_error(tmp("h16.png"), o);
  EXPECT_EQ(field, "z_range") << msg;
  EXPECT_TRUE(has(msg, "UInt16 image without a geotransform")) << msg;
  EXPECT_TRUE(has(msg, "0 to 65535")) << msg;
  o.z_range = std::pair{0.0, 6.5535};
  const io::LoadedMap m = io::load_map(tmp("h16.png"), o);
  EXPECT_NEAR(m.map.at(2, 3), 0.05, 1e-6);  // 500 of 65535 on [0, 6.5535] m
  EXPECT_DOUBLE_EQ(m.map.resolution(), 0.1);
  // the same image without a resolution
  o.resolution.reset();
  std::tie(field, msg) = option_error(tmp("h16.png"), o);
  EXPECT_EQ(field, "resolution") << msg;
  // a z range on heights that are metres already
  io::MapLoadOptions z;
  z.z_range = std::pair{0.0, 1.0};
  std::tie(field, msg) = option_error(kOlinda, z);
  EXPECT_EQ(field, "z_range") << msg;
  EXPECT_TRUE(has(msg, "Float32")) << msg;
  z.z_range = std::pair{1.0, 1.0};
  EXPECT_EQ(option_error(kOlinda, z).first, "z_range");
}

TEST(LoadMap, AMultiBandRasterReadsTheBandAskedForAndSaysWhich) {
  const double gt[6] = {0.0, 0.1, 0.0, 5.0, 0.0, -0.1};
  write(tmp("bands.tif"), "GTiff", GDT_Float32, 50, 50, 3, [](int b, int, int) { return 10.0 * b; }, gt);
  const io::LoadedMap one = io::load_map(tmp("bands.tif"));
  EXPECT_EQ(one.band, 1);
  EXPECT_EQ(one.bands, 3);
  EXPECT_FLOAT_EQ(one.map.at(10, 10), 10.0f);
  ASSERT_EQ(one.notes.size(), 1u);
  EXPECT_EQ(one.notes[0], "band 1 of 3 read");
  io::MapLoadOptions o;
  o.band = 3;
  const io::LoadedMap three = io::load_map(tmp("bands.tif"), o);
  EXPECT_FLOAT_EQ(three.map.at(10, 10), 30.0f);
  EXPECT_EQ(three.notes[0], "band 3 of 3 read");
  o.band = 4;
  const auto [field, msg] = option_error(tmp("bands.tif"), o);
  EXPECT_EQ(field, "band") << msg;
  EXPECT_TRUE(has(msg, "has 3 band(s), band 4 requested")) << msg;
}

TEST(LoadMap, AMapWithNoKnownHeightIsRefused) {
  const double gt[6] = {0.0, 0.1, 0.0, 5.0, 0.0, -0.1};
  write(tmp("void.tif"), "GTiff", GDT_Float32, 20, 20, 1, [](int, int, int) { return -9999.0; }, gt, 0, -9999.0);
  const auto [field, msg] = option_error(tmp("void.tif"), {});
  EXPECT_EQ(field, "") << msg;
  EXPECT_TRUE(has(msg, "every height is unknown")) << msg;
  EXPECT_TRUE(has(msg, tmp("void.tif"))) << msg;
}

TEST(LoadMap, AFifoInAMapsPlaceIsRefusedNotWaitedOn) {
  // GDAL and the cloud readers opened a FIFO and waited for a writer for ever (trg build --map fifo.tif hung)
  for (const std::string name : {"fifo.tif", "fifo.pcd", "fifo.ply"}) {
    const std::string f = tmp(name);
    fs::remove(f);
    ASSERT_EQ(::mkfifo(f.c_str(), 0600), 0) << f;
    io::MapLoadOptions o;
    o.resolution = 0.1;
    const auto [field, msg] = option_error(f, o);
    EXPECT_EQ(field, "") << msg;
    EXPECT_TRUE(has(msg, "not a regular file")) << msg;
    EXPECT_TRUE(has(msg, f)) << msg;
    // the raster reader behind io::load_raster too
    std::string raster;
    try {
      io::load_raster(f);
    } catch (const io::IoError& e) {
      raster = e.what();
    }
    EXPECT_TRUE(has(raster, "not a regular file")) << raster;
    fs::remove(f);
  }
}

TEST(LoadMap, FormatsThatFollowReferencesAreNotOpened) {
  // a .vrt names other files (here a FIFO: GDAL waited on it for ever), a GDAL_WMS file makes
  // network requests: neither is opened, and the error names the format and the way out
  const std::string fifo = tmp("source.fifo"), vrt = tmp("hang.vrt"), wms = tmp("remote.xml");
  fs::remove(fifo);
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
  std::ofstream(vrt) << "<VRTDataset rasterXSize=\"10\" rasterYSize=\"10\"><VRTRasterBand dataType=\"Float32\" band=\"1\">"
                        "<SimpleSource><SourceFilename relativeToVRT=\"0\">" << fifo
                     << "</SourceFilename><SourceBand>1</SourceBand></SimpleSource></VRTRasterBand></VRTDataset>\n";
  std::ofstream(wms) << "<GDAL_WMS><Service name=\"TMS\"><ServerUrl>http://192.0.2.1/${z}/${x}/${y}.png</ServerUrl></Service>"
                        "<DataWindow><UpperLeftX>-180</UpperLeftX><UpperLeftY>90</UpperLeftY><LowerRightX>180</LowerRightX>"
                        "<LowerRightY>-90</LowerRightY><TileLevel>1</TileLevel><TileCountX>1</TileCountX><TileCountY>1</TileCountY>"
                        "</DataWindow></GDAL_WMS>\n";
  for (const auto& [file, format] : {std::pair{vrt, "VRT"}, std::pair{wms, "WMS"}}) {
    const auto [field, msg] = option_error(file, {});
    EXPECT_TRUE(has(msg, format)) << msg;
    EXPECT_TRUE(has(msg, "gdal_translate")) << msg;
    EXPECT_TRUE(has(msg, file)) << msg;
  }
  // a plain VRT of the bundled map is refused too (the rule is the format, not its content),
  // and the same map as a GeoTIFF opens
  const std::string plain = tmp("olinda.vrt");
  GDALAllRegister();
  GDALDataset* src = static_cast<GDALDataset*>(GDALOpen(kOlinda.c_str(), GA_ReadOnly));
  ASSERT_NE(src, nullptr);
  GDALClose(GetGDALDriverManager()->GetDriverByName("VRT")->CreateCopy(plain.c_str(), src, FALSE, nullptr, nullptr, nullptr));
  GDALClose(src);
  EXPECT_TRUE(has(option_error(plain, {}).second, "VRT"));
  EXPECT_GT(io::load_map(kOlinda).map.known_count(), 0u);
  for (const auto& f : {fifo, vrt, wms, plain}) fs::remove(f);
}

TEST(LoadMap, ATruncatedImageFailsBeforeFillingItsDeclaredGrid) {
#if defined(__SANITIZE_ADDRESS__)
  // ASan's allocator and shadow memory make a child's peak RSS say nothing about what the reader
  // touches (1 GB under ASan for this file); `make test` measures it
  GTEST_SKIP() << "peak memory is not the reader's under AddressSanitizer";
#endif
  // a 118-byte PNG declaring 20000 x 20000 grey pixels with one row of data: the reader zero-filled
  // the whole 1.6 GB grid before GDAL found the data missing; now it reads strip by strip
  const auto be32 = [](std::string& s, std::uint32_t v) {
    for (int k = 3; k >= 0; --k) s += static_cast<char>((v >> (8 * k)) & 0xFF);
  };
  const auto chunk = [&](std::string& png, const std::string& type, const std::string& data) {
    be32(png, static_cast<std::uint32_t>(data.size()));
    const std::string td = type + data;
    png += td;
    be32(png, static_cast<std::uint32_t>(crc32(0, reinterpret_cast<const Bytef*>(td.data()), static_cast<uInt>(td.size()))));
  };
  constexpr std::uint32_t side = 20000;
  std::string png = "\x89PNG\r\n\x1a\n", ihdr, row(side + 1, '\x80');
  be32(ihdr, side);
  be32(ihdr, side);
  ihdr += std::string("\x08\x00\x00\x00\x00", 5);  // 8-bit grey
  chunk(png, "IHDR", ihdr);
  row[0] = '\0';  // filter type of the row
  std::vector<Bytef> z(compressBound(static_cast<uLong>(row.size())));
  uLongf zn = static_cast<uLongf>(z.size());
  ASSERT_EQ(compress(z.data(), &zn, reinterpret_cast<const Bytef*>(row.data()), static_cast<uLong>(row.size())), Z_OK);
  chunk(png, "IDAT", std::string(reinterpret_cast<const char*>(z.data()), zn));
  chunk(png, "IEND", "");
  const std::string f = tmp("truncated.png");
  std::ofstream(f, std::ios::binary) << png;
  // in a child process, whose peak resident memory the kernel reports
  int fds[2];
  ASSERT_EQ(::pipe(fds), 0);
  const pid_t child = ::fork();
  ASSERT_GE(child, 0);
  if (child == 0) {
    ::close(fds[0]);
    io::MapLoadOptions o;
    o.resolution = 0.1;
    o.z_range = std::make_pair(0.0, 1.0);
    std::string msg = "no error";
    try {
      io::load_map(f, o);
    } catch (const std::exception& e) {
      msg = e.what();
    }
    (void)!::write(fds[1], msg.data(), msg.size());
    ::_exit(0);
  }
  ::close(fds[1]);
  std::string msg;
  char buf[512];
  for (ssize_t n; (n = ::read(fds[0], buf, sizeof buf)) > 0;) msg.append(buf, static_cast<std::size_t>(n));
  ::close(fds[0]);
  int status = 0;
  struct rusage use {};
  ASSERT_EQ(::wait4(child, &status, 0, &use), child);
  EXPECT_TRUE(has(msg, "truncated") || has(msg, "reading the heights failed")) << msg;
  EXPECT_LT(use.ru_maxrss, 400L * 1024) << "peak resident memory " << use.ru_maxrss / 1024 << " MB for a " << png.size() << "-byte file";
}

TEST(LoadMap, PointCloudsTakeAResolutionAndNoRasterOptions) {
  const std::string pcd = tmp("cloud.PCD");  // the extension in any case
  {
    std::ofstream f(pcd);
    f << "# .PCD v0.7\nVERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH 400\nHEIGHT 1\n"
         "VIEWPOINT 0 0 0 1 0 0 0\nPOINTS 400\nDATA ascii\n";
    for (int i = 0; i < 20; ++i)
      for (int j = 0; j < 20; ++j) f << 0.05 + 0.1 * i << ' ' << 0.05 + 0.1 * j << ' ' << 0.5 << '\n';
  }
  EXPECT_EQ(io::map_kind_of(pcd), io::MapKind::PointCloud);
  EXPECT_EQ(io::map_kind_of("a.ply"), io::MapKind::PointCloud);
  EXPECT_EQ(io::map_kind_of("a.tif"), io::MapKind::Raster);
  io::MapLoadOptions o;
  EXPECT_EQ(option_error(pcd, o).first, "resolution");
  o.resolution = 0.1;
  o.z_range = std::pair{0.0, 1.0};
  EXPECT_EQ(option_error(pcd, o).first, "z_range");
  o.z_range.reset();
  o.band = 1;
  EXPECT_EQ(option_error(pcd, o).first, "band");
  o.band.reset();
#ifdef TRG_HAVE_PCL
  o.cloud.min_points = 1;
  const io::LoadedMap m = io::load_map(pcd, o);
  EXPECT_EQ(m.kind, io::MapKind::PointCloud);
  EXPECT_TRUE(m.crs.empty());
  EXPECT_EQ(m.band, 0);
  EXPECT_NEAR(m.map.height_at({1.0, 1.0}), 0.5, 1e-6);
  // no cell with enough points: refused, saying what to change
  o.cloud.min_points = 5;
  const auto [field, msg] = option_error(pcd, o);
  EXPECT_EQ(field, "") << msg;
  EXPECT_TRUE(has(msg, "min_points")) << msg;
#endif
}

// write_elevation_tif (bench scale --save-terrain) writes a map that loads back cell for cell:
// heights, unknown cells, frame and resolution.
TEST(LoadMap, AnElevationGeoTiffWrittenByTrgLoadsBackCellForCell) {
  ElevationMap m(40, 30, 0.25, 12.5, 107.0);
  for (int r = 0; r < m.rows(); ++r)
    for (int c = 0; c < m.cols(); ++c) m.at(r, c) = static_cast<float>(0.013 * r - 0.007 * c * c);
  m.at(3, 4) = std::numeric_limits<float>::quiet_NaN();
  m.at(39, 29) = std::numeric_limits<float>::quiet_NaN();
  io::write_elevation_tif(tmp("elev.tif"), m);
  const io::LoadedMap back = io::load_map(tmp("elev.tif"));
  ASSERT_EQ(back.map.rows(), m.rows());
  ASSERT_EQ(back.map.cols(), m.cols());
  EXPECT_DOUBLE_EQ(back.map.resolution(), 0.25);
  EXPECT_DOUBLE_EQ(back.map.x_min(), 12.5);
  EXPECT_DOUBLE_EQ(back.map.y_max(), 107.0);
  for (int r = 0; r < m.rows(); ++r)
    for (int c = 0; c < m.cols(); ++c) {
      if (std::isnan(m.at(r, c))) {
        EXPECT_TRUE(std::isnan(back.map.at(r, c))) << r << ", " << c;
      } else {
        EXPECT_EQ(back.map.at(r, c), m.at(r, c)) << r << ", " << c;
      }
    }
  EXPECT_THROW(io::write_elevation_tif(tmp("empty.tif"), ElevationMap()), io::IoError);
  // a CRS that is not WKT: one line naming it, no file (GDAL's own reason is empty here)
  io::Crs garbage;
  garbage.wkt = "not a CRS";
  try {
    io::write_elevation_tif(tmp("bad_crs.tif"), m, garbage);
    ADD_FAILURE() << "a CRS that is not WKT was written";
  } catch (const io::IoError& e) {
    EXPECT_NE(std::string(e.what()).find("does not take the CRS"), std::string::npos) << e.what();
  }
  EXPECT_FALSE(fs::exists(tmp("bad_crs.tif")));
  // and neither the failure nor the writes before it left their in-memory file behind
  char** mem = VSIReadDir("/vsimem/");
  for (char** f = mem; f && *f; ++f) EXPECT_NE(std::string(*f).rfind("trg_traversability_", 0), 0u) << "/vsimem/" << *f << " left";
  CSLDestroy(mem);
  fs::remove(tmp("elev.tif"));
}

// A file in a format trg opens that GDAL cannot read (an XYZ whose points are not on a grid) is
// reported with GDAL's reason, not as a format trg does not open.
TEST(LoadMap, AnAllowedFormatGdalCannotReadSaysWhy) {
  {
    std::ofstream f(tmp("ungridded.xyz"));
    f << "0 0 1\n1 0 2\n2.5 0 3\n0 1 1\n";
  }
  const auto [field, message] = option_error(tmp("ungridded.xyz"), {});
  EXPECT_EQ(field, "");
  EXPECT_NE(message.find("GDAL takes it for XYZ but cannot read it"), std::string::npos) << message;
  EXPECT_NE(message.find("spacing"), std::string::npos) << message;
  EXPECT_EQ(message.find("does not open"), std::string::npos) << message;
  fs::remove(tmp("ungridded.xyz"));
}

// write_elevation_tif under memory pressure: GDAL writes the tiles when the dataset closes, and
// a tile that cannot be flushed there used to leave a short in-memory file that was installed
// as a success (attack pass: 2.6 MB of 14.4 MB, read back with most cells NaN). With the
// address space limited from below to above what the process uses, every write either
// throws (and leaves nothing) or gives the whole file.
TEST(LoadMap, AnElevationGeoTiffIsWrittenWholeOrNotAtAll) {
#if defined(__SANITIZE_ADDRESS__)
  GTEST_SKIP() << "AddressSanitizer reserves address space: RLIMIT_AS says nothing about the writer";
#endif
  ElevationMap m(1000, 1000, 0.1);
  for (int r = 0; r < m.rows(); ++r)
    for (int c = 0; c < m.cols(); ++c) m.at(r, c) = static_cast<float>(std::sin(0.01 * r * c) + 1e-4 * r);
  const std::string full = tmp("whole.tif");
  io::write_elevation_tif(full, m);
  const auto size_of = [](const std::string& f) {
    std::error_code ec;
    const auto s = fs::file_size(f, ec);
    return ec ? -1L : static_cast<long>(s);
  };
  const long full_size = size_of(full);
  ASSERT_GT(full_size, 0);
  const auto vm_kb = [] {  // this process's address space [kB]
    std::ifstream st("/proc/self/status");
    for (std::string line; std::getline(st, line);)
      if (line.rfind("VmSize:", 0) == 0) return std::stol(line.substr(7));
    return 0L;
  };
  int threw = 0, whole = 0;
  // one write under a limit `extra_kb` off the process's size: true when it returned normally
  const auto attempt = [&](long extra_kb) {
    const std::string out = tmp("limited_" + std::to_string(extra_kb) + ".tif");
    const pid_t child = ::fork();
    if (child < 0) return false;
    if (child == 0) {
      const rlim_t limit = static_cast<rlim_t>(std::max(vm_kb() + extra_kb, 1024L)) * 1024;
      rlimit rl{limit, limit};
      ::setrlimit(RLIMIT_AS, &rl);
      // however the write ends, its in-memory file is gone (an exception thrown inside GDAL
      // once leaked it and the dataset)
      const auto left_in_memory = [] {
        char** mem = VSIReadDir("/vsimem/");
        bool left = false;
        for (char** f = mem; f && *f; ++f) left = left || std::string(*f).rfind("trg_traversability_", 0) == 0;
        CSLDestroy(mem);
        return left;
      };
      int code = 0;
      try {
        io::write_elevation_tif(out, m);
      } catch (const io::IoError&) {
        code = 3;
      } catch (...) {
        code = 4;  // bad_alloc: also no file
      }
      ::_exit(left_in_memory() ? 5 : code);
    }
    int status = 0;
    ::waitpid(child, &status, 0);
    const long got = size_of(out);
    EXPECT_FALSE(WIFEXITED(status) && WEXITSTATUS(status) == 5) << "a write left its in-memory file (limit " << extra_kb << " kB off)";
    const bool ok = WIFEXITED(status) && WEXITSTATUS(status) == 0;
    if (ok) {
      ++whole;
      EXPECT_EQ(got, full_size) << "a write that returned normally left " << got << " of " << full_size << " bytes (limit " << extra_kb << " kB off)";
    } else {
      ++threw;
      EXPECT_EQ(got, -1) << "a failed write left a file (limit " << extra_kb << " kB off)";
    }
    fs::remove(out);
    return ok;
  };
  // the process may keep much freed heap (it counts in its size and is reused): find the first
  // limit that lets the write through in steps of 8 MB, then go over the 8 MB below it finely
  long first = -512 * 1024;
  if (attempt(first)) {
    fs::remove(full);
    GTEST_SKIP() << "this process keeps so much reusable address space (earlier tests in it) that RLIMIT_AS does not "
                    "bite; run the test on its own (as ctest does)";
  }
  while (first <= 64 * 1024 && !attempt(first)) first += 8 * 1024;
  for (long extra_kb = first - 8 * 1024; extra_kb < first; extra_kb += 256) attempt(extra_kb);
  EXPECT_GT(threw, 0) << "no limit was tight enough to make the write fail";
  EXPECT_GT(whole, 0) << "no limit was loose enough for the write";
  fs::remove(full);
}
