// trg: one front door for map files. The `trg` command, the Python module, `trg serve` and the
// ROS node's map file all load through load_map(), so that every one of them applies the same
// rules (docs/maps.md has them with the reasons). A separate header from io.hpp because the
// options hold point-cloud options (trg/pointcloud.hpp includes io.hpp).
#pragma once

#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "trg/io.hpp"
#include "trg/pointcloud.hpp"
#include "trg/terrain.hpp"

namespace trg::io {

/// What a map file holds.
enum class MapKind {
  Raster,      ///< a raster GDAL reads (GeoTIFF, ESRI ASCII grid, PNG heightmap, ...)
  PointCloud,  ///< a .pcd or .ply point cloud (PCL)
};
/// "raster" or "point cloud".
const char* to_string(MapKind k);

/// The kind a file is loaded as, by its extension (case-insensitive): .pcd and .ply are point
/// clouds, everything else a raster.
MapKind map_kind_of(const std::string& path);

/// How to load a map file. Every field has the same meaning for every caller.
struct MapLoadOptions {
  /// Cell size [m]. Point clouds: required (the map's cells). Rasters without a geotransform
  /// (PNG heightmaps): required, the north-west corner goes to (0, rows * resolution).
  /// Georeferenced rasters: the map is resampled to this cell size with GDAL (bilinear; the
  /// geotransform's origin and the CRS are kept; unknown cells stay unknown).
  std::optional<double> resolution;
  /// Integer rasters: the heights [m] that the data type's value range [0, max] stands for
  /// (z_min, z_max). Required for an integer raster without a geotransform (an 8/16-bit image
  /// holds no metres); refused for point clouds.
  std::optional<std::pair<double, double>> z_range;
  /// Rasters: the band to read (1-based; default 1). Refused for point clouds.
  std::optional<int> band;
  /// Point clouds: how cells get heights (resolution is taken from `resolution` above; every
  /// other field is passed through, max_cells lowered to max_cells below when that is lower).
  PointCloudOptions cloud;
  /// Refuse maps of more cells than this (at most 2e9): after resampling too.
  double max_cells = 2.0e9;
  /// Rasters: heights beyond +-max_abs_height [m] are refused (a corrupt file).
  double max_abs_height = 1e5;
};

/// An option that does not fit the file (a point cloud without a resolution, an 8/16-bit image
/// without a z range, a band the file lacks, ...): an IoError that names the MapLoadOptions
/// field to change, so that a command line can name its own option for it.
class MapOptionError : public IoError {
 public:
  MapOptionError(std::string field, const std::string& message) : IoError(message), field_(std::move(field)) {}
  /// "resolution", "z_range" or "band".
  const std::string& field() const { return field_; }

 private:
  std::string field_;
};

/// A loaded map and what the file said about it.
struct LoadedMap {
  ElevationMap map;
  Crs crs;  ///< empty for point clouds and rasters without one
  MapKind kind = MapKind::Raster;
  int band = 0;   ///< rasters: the band read (1-based); 0 for point clouds
  int bands = 0;  ///< rasters: bands in the file
  /// Georeferenced rasters loaded with a resolution: the file's own cell size [m] (0: not resampled).
  double resampled_from = 0.0;
  /// Point clouds: what the cloud held and how its ground was found (the method, the min_points
  /// used, the ground points); empty for rasters.
  std::optional<PointCloudInfo> cloud;
  /// One line each on how the file was read, for the user ("band 2 of 3", "resampled ...",
  /// "ground: morphological filter ..., min_points 1 (from ...)").
  std::vector<std::string> notes;
};

/// Loads a map file, opening it once (a raster's heights and CRS come from one GDAL dataset).
/// Throws MapOptionError (naming the field) for options that do not fit the file: a point cloud
/// without a resolution, or with a z range or a band; an integer raster without a geotransform
/// and without a z range; a band the file does not have; a resolution that is not a positive
/// number, or one that would resample to more than max_cells cells. Throws PointCloudOptionError
/// (naming the PointCloudOptions field, before the file is read) for a point-cloud option out of
/// range, and, after, when no cell of the cloud has min_points ground points (saying what to set
/// min_points to). Throws IoError naming the
/// file (and what to change, where something can) for everything else: no such file, not a
/// raster or point cloud, a raster on which no height is known, and every error of
/// load_raster() and load_point_cloud().
LoadedMap load_map(const std::string& path, const MapLoadOptions& options = {});

}  // namespace trg::io
