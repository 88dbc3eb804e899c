// Raster loading through GDAL (GeoTIFF, PNG heightmaps, anything GDAL reads): the dataset is
// opened once (gdal::open) and its heights read by gdal::read_heights, for load_raster and
// load_map alike.
#include <gdal_priv.h>

#include <algorithm>
#include <cctype>
#include <cstdio>
#include <cmath>
#include <filesystem>
#include <limits>
#include <memory>
#include <mutex>

#include "io/gdal_raster.hpp"
#include "trg/io.hpp"

namespace trg::io {

namespace gdal {

void register_once() {
  static std::once_flag once;
  std::call_once(once, [] {
    GDALAllRegister();
    CPLSetErrorHandler(CPLQuietErrorHandler);  // errors are reported through exceptions
  });
}

std::string last_error() {
  const char* msg = CPLGetLastErrorMsg();
  return (msg && *msg) ? std::string(": ") + msg : std::string();
}

Dataset open(const std::string& path) {
  namespace fs = std::filesystem;
  std::error_code ec;
  if (!fs::exists(path, ec)) throw IoError("map '" + path + "': no such file");
  if (fs::is_directory(path, ec)) throw IoError("map '" + path + "': is a directory, not a raster file");
  if (!fs::is_regular_file(path, ec))  // a FIFO: GDAL would wait on it for ever
    throw IoError("map '" + path + "': not a regular file (a FIFO, socket or device)");
  return open_raster(path, "map '" + path + "'");
}

const char* const* raster_drivers() {
  static const char* const drivers[] = {
      "GTiff", "PNG", "JPEG", "GIF", "BMP", "AAIGrid", "GRASSASCIIGrid", "XYZ", "HFA", "ENVI", "EHdr",
      "GSAG", "GSBG", "GS7BG", "USGSDEM", "SRTMHGT", "BT", "netCDF", "JP2OpenJPEG", "RST",
      "NITF", "PNM", nullptr};
  // not ERS, ISIS3, PDS4, PCIDSK: their headers name the data file (any path: /etc/passwd was
  // read as heights, a FIFO hung), as a VRT does
  return drivers;
}

void check_sidecars(const std::string& path, const std::string& what) {
  namespace fs = std::filesystem;
  const fs::path p(path);
  const auto lower = [](std::string s) {
    std::transform(s.begin(), s.end(), s.begin(), [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
    return s;
  };
  const std::string name = lower(p.filename().string()), stem = lower(p.stem().string());
  const auto sidecar = [&](const std::string& n) {
    return n != name && ((n.size() > name.size() && n.compare(0, name.size(), name) == 0 && n[name.size()] == '.') ||
                         (!stem.empty() && n.size() > stem.size() && n.compare(0, stem.size(), stem) == 0 && n[stem.size()] == '.'));
  };
  std::error_code ec;
  const fs::path dir = p.has_parent_path() ? p.parent_path() : fs::path(".");
  for (fs::directory_iterator it(dir, ec), end; !ec && it != end; it.increment(ec)) {
    const std::string n = it->path().filename().string();
    if (!sidecar(lower(n))) continue;
    std::error_code sec;
    const fs::file_status st = fs::status(it->path(), sec);  // through symlinks
    if (sec || !fs::exists(st) || fs::is_regular_file(st) || fs::is_directory(st)) continue;
    throw IoError(what + ": '" + it->path().string() +
                  "' next to it is not a regular file (a FIFO, socket or device) and GDAL may read it as a sidecar; "
                  "move the file to a folder of its own");
  }
}

Dataset open_raster(const std::string& path, const std::string& what, const std::string& unreadable) {
  check_sidecars(path, what);
  register_once();
  CPLErrorReset();
  Dataset ds(GDALDataset::FromHandle(GDALOpenEx(path.c_str(), GDAL_OF_RASTER | GDAL_OF_READONLY, raster_drivers(), nullptr, nullptr)));
  if (ds) return ds;
  const std::string err = last_error();
  // a format GDAL knows but trg does not open: say which, and how to get a plain file
  CPLErrorReset();
  if (GDALDriverH any = GDALIdentifyDriverEx(path.c_str(), GDAL_OF_RASTER, nullptr, nullptr)) {
    const std::string driver = GDALGetDriverShortName(any);
    for (const char* const* d = raster_drivers(); *d; ++d)
      if (driver == *d)  // a format trg opens, that GDAL could not read: say why
        throw IoError(what + ": GDAL takes it for " + driver + " but cannot read it" + err);
    throw IoError(what + ": GDAL reads it as " + driver +
                  ", a format trg does not open (it can read other files or the network); "
                  "convert it to a GeoTIFF first (gdal_translate IN OUT.tif)");
  }
  throw IoError(what + ": " + unreadable + err);
}

RasterFacts facts(GDALDataset& ds, const std::string& path, int band) {
  RasterFacts f;
  f.bands = ds.GetRasterCount();
  if (f.bands < 1) throw IoError("map '" + path + "': holds no raster band");
  if (band < 1 || band > f.bands)
    throw IoError("map '" + path + "': has " + std::to_string(f.bands) + " band(s), band " + std::to_string(band) + " requested");
  double gt[6];
  f.has_geotransform = ds.GetGeoTransform(gt) == CE_None;
  const GDALDataType type = ds.GetRasterBand(band)->GetRasterDataType();
  f.integer = !GDALDataTypeIsFloating(type) && !GDALDataTypeIsComplex(type);
  f.type = GDALGetDataTypeName(type);
  return f;
}

ElevationMap read_heights(GDALDataset& dataset, const std::string& path, const RasterOptions& opt) {
  GDALDataset* ds = &dataset;
  if (opt.z_min.has_value() != opt.z_max.has_value())
    throw IoError("map '" + path + "': give both z_min and z_max, or neither");
  if (opt.z_min && !(*opt.z_max > *opt.z_min && std::isfinite(*opt.z_min) && std::isfinite(*opt.z_max)))
    throw IoError("map '" + path + "': z_max must be larger than z_min");
  if (opt.resolution && !(*opt.resolution > 0.0 && std::isfinite(*opt.resolution)))
    throw IoError("map '" + path + "': resolution must be a positive number of metres");
  if (!(opt.max_abs_height > 0.0))
    throw IoError("map '" + path + "': the largest plausible height (max_abs_height) must be a positive number of metres");

  const int cols = ds->GetRasterXSize(), rows = ds->GetRasterYSize();
  if (rows <= 0 || cols <= 0) throw IoError("map '" + path + "': the raster has no cells");
  const double max_cells = std::min(opt.max_cells, 2.0e9);
  if (static_cast<double>(rows) * cols > max_cells)
    throw IoError("map '" + path + "': " + std::to_string(cols) + " x " + std::to_string(rows) + " cells is more than the limit (" +
                  std::to_string(static_cast<long long>(max_cells)) + " cells)");
  if (opt.band < 1 || opt.band > ds->GetRasterCount())
    throw IoError("map '" + path + "': has " + std::to_string(ds->GetRasterCount()) +
                  " band(s), band " + std::to_string(opt.band) + " requested");
  GDALRasterBand* band = ds->GetRasterBand(opt.band);
  const GDALDataType type = band->GetRasterDataType();
  if (GDALDataTypeIsComplex(type)) throw IoError("map '" + path + "': complex-valued bands are not heights");
  {
    // GDAL reads whole blocks, and a pixel-interleaved block holds every band: a small file can
    // declare one that needs gigabytes (found by fuzz_geotiff: 65535 x 1 blocks of 42,000 bands)
    int bx = 0, by = 0;
    band->GetBlockSize(&bx, &by);
    const char* il = ds->GetMetadataItem("INTERLEAVE", "IMAGE_STRUCTURE");
    const double bands = (il && std::string(il) == "BAND") ? 1.0 : static_cast<double>(ds->GetRasterCount());
    const double block_bytes = static_cast<double>(bx) * by * GDALGetDataTypeSizeBytes(type) * bands;
    if (!(block_bytes <= 512e6))
      throw IoError("map '" + path + "': its storage blocks need " + std::to_string(static_cast<long long>(block_bytes / 1e6)) +
                    " MB each (" + std::to_string(bx) + " x " + std::to_string(by) + " cells x " +
                    std::to_string(static_cast<long long>(bands)) + " bands); rewrite it with gdal_translate");
  }
  if (const GDALDriver* drv = ds->GetDriver(); drv && std::string(drv->GetDescription()) == "XYZ") {
    // XYZ text is points on a grid the points span: four lines 300 m apart at 1 cm made 9e8
    // cells (4 GB) from 38 bytes. A line is at least "x y z\n": as for point clouds, over 1e7
    // cells no more than 64 per line (kept by the file size)
    std::error_code ec;
    const double lines = static_cast<double>(std::filesystem::file_size(path, ec)) / 6.0;
    const double cells = static_cast<double>(rows) * cols;
    if (!ec && cells > 1e7 && cells > 64.0 * lines)
      throw IoError("map '" + path + "': XYZ text of " + std::to_string(static_cast<long long>(lines * 6.0)) + " bytes spans " +
                    std::to_string(cols) + " x " + std::to_string(rows) +
                    " cells, more than 64 per line it can hold: stray points far from the rest? crop it or grid it with gdal_grid");
  }

  double res = 0, x_min = 0, y_max = 0;
  double gt[6];
  const bool has_gt = ds->GetGeoTransform(gt) == CE_None;
  if (opt.resolution && has_gt) {
    char cell[64];
    std::snprintf(cell, sizeof cell, "%g", gt[1]);
    throw IoError("map '" + path + "': has a geotransform (" + cell +
                  " m cells placed in its frame): a resolution for it would misplace the map; load_map resamples it");
  }
  if (opt.resolution) {
    res = *opt.resolution;
    x_min = 0.0;
    y_max = rows * res;
  } else {
    if (!has_gt)
      throw IoError("map '" + path + "': has no geotransform; give the resolution (e.g. --resolution) for a heightmap image");
    if (gt[2] != 0.0 || gt[4] != 0.0)
      throw IoError("map '" + path + "': rotated rasters are not supported (geotransform has rotation terms)");
    if (!(gt[1] > 0.0) || !(gt[5] < 0.0))
      throw IoError("map '" + path + "': pixels must be north-up (positive width, negative height in the geotransform)");
    if (std::abs(gt[1] + gt[5]) > 1e-6 * gt[1])
      throw IoError("map '" + path + "': pixels are not square (" + std::to_string(gt[1]) + " x " +
                    std::to_string(-gt[5]) + "); resample the raster first");
    res = gt[1];
    x_min = gt[0];
    y_max = gt[3];
  }

  std::vector<float> h;
  try {
    h.reserve(static_cast<std::size_t>(rows) * cols);  // address space only: pages are touched as strips are read
  } catch (const std::bad_alloc&) {
    throw IoError("map '" + path + "': not enough memory for " + std::to_string(cols) + " x " + std::to_string(rows) + " cells");
  }
  // read in strips of whole blocks (about 16 M cells): a file that ends early fails having filled
  // the memory its data covers, not the whole declared grid (a 118-byte PNG declaring 40000 x
  // 40000 pixels took 6.4 GB and 50 s to be found truncated)
  int block_w = 0, block_h = 0;
  band->GetBlockSize(&block_w, &block_h);
  block_h = std::clamp(block_h, 1, rows);
  const int strip = std::min(rows, std::max(block_h, static_cast<int>((16 << 20) / cols) / block_h * block_h));
  CPLErrorReset();
  for (int r0 = 0; r0 < rows; r0 += strip) {
    const int n = std::min(strip, rows - r0);
    h.resize(static_cast<std::size_t>(r0 + n) * cols);
    float* at = h.data() + static_cast<std::size_t>(r0) * cols;
    if (band->RasterIO(GF_Read, 0, r0, cols, n, at, cols, n, GDT_Float32, 0, 0) != CE_None)
      throw IoError("map '" + path + "': reading the heights failed (corrupt or truncated file?)" + last_error());
    // a decoder that recovers from damage reports it as a warning: the heights are not the file's
    if (CPLGetLastErrorType() != CE_None)
      throw IoError("map '" + path + "': GDAL reported a problem while decoding the heights (corrupt file?)" + last_error());
  }

  int has_nodata = 0;
  const double nodata = band->GetNoDataValue(&has_nodata);
  const float nan = std::numeric_limits<float>::quiet_NaN();
  if (opt.z_min) {
    // integer heightmap: [0, type max] -> [z_min, z_max]
    double type_max = 255.0;
    switch (type) {
      case GDT_Byte: type_max = 255.0; break;
      case GDT_UInt16: type_max = 65535.0; break;
      case GDT_Int16: type_max = 32767.0; break;
      default:
        throw IoError("map '" + path + "': a z range applies to 8- or 16-bit heightmaps, this band is " +
                      GDALGetDataTypeName(type));
    }
    const double scale = (*opt.z_max - *opt.z_min) / type_max;
    for (float& v : h) {
      if (has_nodata && v == static_cast<float>(nodata)) v = nan;
      else v = static_cast<float>(*opt.z_min + scale * v);
    }
  } else {
    for (float& v : h)
      if (std::isnan(v) || (has_nodata && v == static_cast<float>(nodata))) v = nan;
  }
  // heights no terrain has: infinite, or beyond +-max_abs_height (a corrupt file)
  std::size_t bad = 0, first_bad = 0;
  for (std::size_t k = 0; k < h.size(); ++k)
    if (!std::isnan(h[k]) && !(std::abs(h[k]) <= opt.max_abs_height)) {
      if (bad++ == 0) first_bad = k;
    }
  if (bad > 0) {
    char buf[320];
    std::snprintf(buf, sizeof buf,
                  ": %zu cell%s hold%s heights that are infinite or beyond +-%g m (the first, %g, at row %zu column %zu): a corrupt file? "
                  "(unknown cells should be NaN or the band's nodata value)",
                  bad, bad == 1 ? "" : "s", bad == 1 ? "s" : "", opt.max_abs_height, static_cast<double>(h[first_bad]),
                  first_bad / static_cast<std::size_t>(cols), first_bad % static_cast<std::size_t>(cols));
    throw IoError("map '" + path + "'" + buf);
  }
  return ElevationMap(rows, cols, res, x_min, y_max, std::move(h));
}

}  // namespace gdal

ElevationMap load_raster(const std::string& path, const RasterOptions& options) {
  const gdal::Dataset ds = gdal::open(path);
  return gdal::read_heights(*ds, path, options);
}

}  // namespace trg::io
