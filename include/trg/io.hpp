// trg: file input and output (GDAL rasters, YAML parameters, path and graph exports).
// Not part of the core: the core never touches files.
#pragma once

#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include "trg/graph.hpp"
#include "trg/params.hpp"
#include "trg/planner.hpp"
#include "trg/terrain.hpp"

namespace trg::io {

/// A file could not be read or written, or holds something we cannot use. The message names
/// the file and what is wrong.
class IoError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// How to turn a raster into heights.
struct RasterOptions {
  /// Band to read (1-based).
  int band = 1;
  /// For rasters without a metric geotransform (PNG heightmaps): cell size [m]. When set, it
  /// overrides the file's pixel size and the map's north-west corner is put at (0, rows*res).
  std::optional<double> resolution;
  /// For integer rasters (PNG heightmaps): map the raster's value range [0, max of the data
  /// type] linearly onto [z_min, z_max] metres. Both must be given together.
  std::optional<double> z_min, z_max;
};

/// Reads a single-band raster that GDAL can open (GeoTIFF, PNG, ...) into an ElevationMap.
/// The nodata value and non-finite values become unknown; the geotransform sets origin and
/// resolution (square, north-up pixels are required). Throws IoError.
ElevationMap load_raster(const std::string& path, const RasterOptions& options = {});

/// Reads parameters from a YAML mapping with the field names of Params. Unknown keys are
/// appended to `warnings` (when given); wrong types and out-of-range values throw ParamError
/// naming the key. Throws IoError when the file cannot be read or parsed.
Params load_params_yaml(const std::string& path, std::vector<std::string>* warnings = nullptr);
/// The same from YAML text.
Params parse_params_yaml(const std::string& text, std::vector<std::string>* warnings = nullptr);

/// Writes the path as CSV: x,y,z,s (cumulative 3D distance) and w (risk of the segment that
/// ends at the point; 0 for the first point).
void write_path_csv(const std::string& file, const Path& path);
/// Writes the plan as JSON: status, metrics, raw and smoothed paths.
void write_plan_json(const std::string& file, const PlanResult& plan, double safety_factor);
/// Writes the plan as GeoJSON: a FeatureCollection with the raw path and the smoothed path as
/// LineStrings (map coordinates) and the metrics as properties.
void write_plan_geojson(const std::string& file, const PlanResult& plan, double safety_factor);
/// Writes the plan in the format chosen by the file's extension (.csv, .json, .geojson).
void write_plan(const std::string& file, const PlanResult& plan, double safety_factor);

/// Writes the graph as JSON: nodes [x, y, z, state] and edges [i, j, d, w].
void write_graph_json(const std::string& file, const Graph& graph);

}  // namespace trg::io
