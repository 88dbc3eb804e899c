// The front door for map files (trg/load_map.hpp): one set of rules for every caller.
#include <gdal_priv.h>
#include <gdal_utils.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <limits>

#include "io/gdal_raster.hpp"
#include "trg/load_map.hpp"

namespace trg::io {

namespace {

std::string num(double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%g", v);
  return buf;
}

std::string count(double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.0f", v);
  return buf;
}

/// The largest value of an integer band type, for the message that asks for a z range.
const char* integer_range(const std::string& type) {
  if (type == "Byte") return "0 to 255";
  if (type == "UInt16") return "0 to 65535";
  if (type == "Int16") return "0 to 32767";
  return "its integers";
}

/// `src` (the file's heights, NaN = unknown) on cells of `res` over the same extent, with GDAL's
/// warper (bilinear; unknown cells are left out of each interpolation and a cell none of whose
/// inputs is known stays unknown). The north-west corner, and so the geotransform's origin, is
/// kept; the extent grows or shrinks by less than half a new cell.
ElevationMap resample(const ElevationMap& src, const OGRSpatialReference* srs, double res, double max_cells,
                      const std::string& path) {
  const double width = src.x_max() - src.x_min(), height = src.y_max() - src.y_min();
  const double cols_d = std::max(1.0, std::round(width / res)), rows_d = std::max(1.0, std::round(height / res));
  if (cols_d * rows_d > std::min(max_cells, 2.0e9))
    throw MapOptionError("resolution", "map '" + path + "': resampled to " + num(res) + " m it would have " + count(cols_d) +
                                           " x " + count(rows_d) + " cells, more than the limit (" + count(std::min(max_cells, 2.0e9)) +
                                           " cells); choose a coarser resolution");
  const int cols = static_cast<int>(cols_d), rows = static_cast<int>(rows_d);
  GDALDriver* mem = GetGDALDriverManager()->GetDriverByName("MEM");
  if (!mem) throw IoError("map '" + path + "': GDAL has no in-memory driver (MEM) to resample with");
  const float nan = std::numeric_limits<float>::quiet_NaN();
  const auto make = [&](int c, int r, double cell) {
    gdal::Dataset ds(mem->Create("", c, r, 1, GDT_Float32, nullptr));
    if (!ds) throw IoError("map '" + path + "': not enough memory to resample (" + std::to_string(c) + " x " + std::to_string(r) + " cells)");
    double gt[6] = {src.x_min(), cell, 0.0, src.y_max(), 0.0, -cell};
    ds->SetGeoTransform(gt);
    if (srs) ds->SetSpatialRef(srs);
    ds->GetRasterBand(1)->SetNoDataValue(nan);
    return ds;
  };
  gdal::Dataset in = make(src.cols(), src.rows(), src.resolution());
  std::vector<float> h = src.heights();
  if (in->GetRasterBand(1)->RasterIO(GF_Write, 0, 0, src.cols(), src.rows(), h.data(), src.cols(), src.rows(), GDT_Float32, 0,
                                     0) != CE_None)
    throw IoError("map '" + path + "': cannot copy the heights to resample them" + gdal::last_error());
  gdal::Dataset out = make(cols, rows, res);
  out->GetRasterBand(1)->Fill(nan);
  const char* args[] = {"-r", "bilinear", "-srcnodata", "nan", "-dstnodata", "nan", "-et", "0", nullptr};
  GDALWarpAppOptions* wo = GDALWarpAppOptionsNew(const_cast<char**>(args), nullptr);
  GDALDatasetH sources[1] = {GDALDataset::ToHandle(in.get())};
  int usage_error = 0;
  CPLErrorReset();
  const GDALDatasetH done = GDALWarp(nullptr, GDALDataset::ToHandle(out.get()), 1, sources, wo, &usage_error);
  GDALWarpAppOptionsFree(wo);
  if (!done) throw IoError("map '" + path + "': GDAL could not resample it to " + num(res) + " m" + gdal::last_error());
  try {
    h.assign(static_cast<std::size_t>(rows) * cols, nan);
  } catch (const std::bad_alloc&) {
    throw IoError("map '" + path + "': not enough memory for " + std::to_string(cols) + " x " + std::to_string(rows) + " cells");
  }
  if (out->GetRasterBand(1)->RasterIO(GF_Read, 0, 0, cols, rows, h.data(), cols, rows, GDT_Float32, 0, 0) != CE_None)
    throw IoError("map '" + path + "': reading the resampled heights failed" + gdal::last_error());
  return ElevationMap(rows, cols, res, src.x_min(), src.y_max(), std::move(h));
}

void check_numbers(const std::string& path, const MapLoadOptions& o) {
  if (o.resolution && !(*o.resolution > 0.0 && std::isfinite(*o.resolution)))
    throw MapOptionError("resolution", "map '" + path + "': the resolution must be a positive number of metres, got " + num(*o.resolution));
  if (o.z_range && !(std::isfinite(o.z_range->first) && std::isfinite(o.z_range->second) && o.z_range->second > o.z_range->first))
    throw MapOptionError("z_range", "map '" + path + "': the z range must be ZMIN,ZMAX with ZMAX > ZMIN, got " +
                                        num(o.z_range->first) + "," + num(o.z_range->second));
  if (o.band && *o.band < 1) throw MapOptionError("band", "map '" + path + "': bands count from 1, got " + std::to_string(*o.band));
  if (!(o.max_cells >= 1.0)) throw IoError("map '" + path + "': the cell limit (max_cells) must be at least 1");
}

LoadedMap load_cloud(const std::string& path, const MapLoadOptions& o) {
  if (o.z_range)
    throw MapOptionError("z_range", "map '" + path + "': a z range is for 8/16-bit heightmap images, not point clouds (their z is metres)");
  if (o.band) throw MapOptionError("band", "map '" + path + "': a point cloud has no bands");
  if (!o.resolution)
    throw MapOptionError("resolution", "map '" + path + "': a point-cloud map needs a resolution (the cell size in metres)");
  LoadedMap out;
  out.kind = MapKind::PointCloud;
  PointCloudOptions pc = o.cloud;
  pc.resolution = *o.resolution;
  pc.max_cells = std::min(pc.max_cells, o.max_cells);
  pc.require_known_cell = true;  // no known cell: a PointCloudOptionError saying what to change
  check_point_cloud_options(pc);  // before the file is read
  PointCloudInfo info;
  out.map = load_point_cloud(path, pc, &info);
  out.cloud = info;
  std::string ground = pc.ground_method == GroundMethod::Morphological
                           ? "ground: morphological filter (windows up to " + num(pc.morphological.max_window) + " m, slope " +
                                 num(pc.morphological.slope) + ", threshold " + num(pc.morphological.initial_distance) + "-" +
                                 num(pc.morphological.max_distance) + " m): "
                           : std::string("ground: per-cell quantile (no filter): ");
  char share[32];
  std::snprintf(share, sizeof share, "%.1f", info.points ? 100.0 * static_cast<double>(info.ground_points) / static_cast<double>(info.points) : 0.0);
  ground += std::to_string(info.ground_points) + " of " + std::to_string(info.points) + " points (" + share +
            " %) ground, height their " + num(pc.ground_quantile) + " quantile; min_points " + std::to_string(info.min_points) +
            (pc.min_points > 0 ? std::string(" (set)") : " (from the density: " + num(info.median_points_per_cell) + " points in the median cell)");
  out.notes.push_back(ground);
  return out;
}

LoadedMap load_raster_map(const std::string& path, const MapLoadOptions& o) {
  const gdal::Dataset ds = gdal::open(path);
  LoadedMap out;
  out.kind = MapKind::Raster;
  out.band = o.band.value_or(1);
  gdal::RasterFacts f;
  try {
    f = gdal::facts(*ds, path, out.band);
  } catch (const IoError& e) {
    throw MapOptionError("band", e.what());
  }
  out.bands = f.bands;
  if (f.integer && !f.has_geotransform && !o.z_range)
    throw MapOptionError("z_range", "map '" + path + "': a " + f.type + " image without a geotransform holds no heights in metres; " +
                                        "give the heights its values " + integer_range(f.type) +
                                        " stand for (z range ZMIN,ZMAX), and its cell size (resolution)");
  if (o.z_range && f.type != "Byte" && f.type != "UInt16" && f.type != "Int16")
    throw MapOptionError("z_range", "map '" + path + "': a z range applies to 8- or 16-bit heightmaps; this band is " + f.type +
                                        ", whose values are heights already");
  if (!f.has_geotransform && !o.resolution)
    throw MapOptionError("resolution", "map '" + path + "': has no geotransform; give the cell size in metres (resolution) of this heightmap image");
  RasterOptions ro;
  ro.band = out.band;
  if (!f.has_geotransform) ro.resolution = o.resolution;
  if (o.z_range) {
    ro.z_min = o.z_range->first;
    ro.z_max = o.z_range->second;
  }
  ro.max_cells = o.max_cells;
  ro.max_abs_height = o.max_abs_height;
  out.map = gdal::read_heights(*ds, path, ro);
  out.crs = gdal::crs_of(*ds);
  if (f.bands > 1) out.notes.push_back("band " + std::to_string(out.band) + " of " + std::to_string(f.bands) + " read");
  if (f.integer && f.has_geotransform && !o.z_range)
    out.notes.push_back("its " + f.type + " heights are read as metres (a z range maps them onto other heights)");
  if (out.map.known_count() == 0)
    throw IoError("map '" + path + "': every height is unknown (NaN or the band's nodata value)");
  if (f.has_geotransform && o.resolution && *o.resolution != out.map.resolution()) {
    const double from = out.map.resolution();
    out.map = resample(out.map, ds->GetSpatialRef(), *o.resolution, o.max_cells, path);
    out.resampled_from = from;
    out.notes.push_back("resampled from " + num(from) + " m to " + num(*o.resolution) +
                        " m cells (GDAL warp, bilinear; the georeference is kept)");
    if (out.map.known_count() == 0)
      throw IoError("map '" + path + "': every height is unknown after resampling to " + num(*o.resolution) + " m");
  }
  return out;
}

}  // namespace

const char* to_string(MapKind k) { return k == MapKind::PointCloud ? "point cloud" : "raster"; }

MapKind map_kind_of(const std::string& path) {
  std::string ext = std::filesystem::path(path).extension().string();
  for (char& c : ext) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return ext == ".pcd" || ext == ".ply" ? MapKind::PointCloud : MapKind::Raster;
}

LoadedMap load_map(const std::string& path, const MapLoadOptions& options) {
  check_numbers(path, options);
  // a FIFO (or a socket, a device) would be waited on for ever by GDAL's and the clouds' readers
  std::error_code ec;
  const auto st = std::filesystem::status(path, ec);
  if (!ec && std::filesystem::exists(st) && !std::filesystem::is_regular_file(st) && !std::filesystem::is_directory(st))
    throw IoError("map '" + path + "': not a regular file (a FIFO, socket or device); give a raster or point-cloud file");
  return map_kind_of(path) == MapKind::PointCloud ? load_cloud(path, options) : load_raster_map(path, options);
}

}  // namespace trg::io
