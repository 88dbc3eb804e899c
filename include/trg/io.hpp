// trg: file input and output (GDAL rasters, YAML parameters, path and graph exports).
// Not part of the core: the core never touches files.
#pragma once

#include <memory>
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
  /// Refuse (IoError naming the size) rasters of more cells than this, at most 2e9: a small
  /// file can declare an enormous raster, and reading it takes 4 bytes per cell. A robot-side
  /// caller sets its memory budget here.
  double max_cells = 2.0e9;
  /// Heights beyond +-max_abs_height [m] (after the z range is applied), and infinite heights,
  /// are refused (IoError counting them): no terrain on Earth has them, a corrupt file does
  /// (a flipped byte in a DEFLATE strip decodes to values up to 3.4e38 without any error).
  double max_abs_height = 1e5;
};

/// Reads a single-band raster that GDAL can open (GeoTIFF, PNG, ...) into an ElevationMap.
/// The nodata value and NaN become unknown; the geotransform sets origin and resolution
/// (square, north-up pixels are required). Throws IoError, also when GDAL reports any problem
/// (even a warning) while decoding the heights, or when heights are infinite or beyond
/// max_abs_height.
ElevationMap load_raster(const std::string& path, const RasterOptions& options = {});

/// The coordinate reference system of a map file. Empty for maps without one (PNG heightmaps,
/// robot-local maps): their coordinates are plain metres in the map frame.
struct Crs {
  std::string wkt;   ///< WKT2 of the CRS (empty: none)
  std::string name;  ///< human-readable name, e.g. "WGS 84 / UTM zone 25S"
  int epsg = 0;      ///< EPSG code when the CRS has one, else 0
  bool empty() const { return wkt.empty(); }
};

/// The CRS of a raster GDAL can open (empty when it has none). Throws IoError when the file
/// cannot be opened.
Crs read_crs(const std::string& raster_path);

/// Converts between a projected CRS and WGS84 longitude/latitude (degrees, in that order),
/// with GDAL/PROJ.
class LonLatTransform {
 public:
  /// Throws IoError when `crs` is empty or PROJ cannot relate it to WGS84.
  explicit LonLatTransform(const Crs& crs);
  ~LonLatTransform();
  LonLatTransform(LonLatTransform&&) noexcept;
  LonLatTransform& operator=(LonLatTransform&&) noexcept;
  /// Map coordinates -> (longitude, latitude). Throws IoError when PROJ fails on the point.
  Point2 to_lonlat(Point2 p) const;
  /// (longitude, latitude) -> map coordinates. Throws IoError when PROJ fails on the point.
  Point2 from_lonlat(Point2 lonlat) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// The frame that output coordinates are written in.
struct OutputFrame {
  Crs crs;              ///< the map's CRS; empty: local map coordinates
  bool lonlat = false;  ///< write WGS84 longitude/latitude instead (needs a CRS)
};

/// Reads parameters from a YAML mapping with the field names of Params. Unknown keys are
/// appended to `warnings` (when given); wrong types and out-of-range values throw ParamError
/// naming the key. Throws IoError when the file cannot be read or parsed.
Params load_params_yaml(const std::string& path, std::vector<std::string>* warnings = nullptr);
/// The same from YAML text.
Params parse_params_yaml(const std::string& text, std::vector<std::string>* warnings = nullptr);

/// Writes the path as CSV: x,y,z,s (cumulative 3D distance [m]) and w (risk of the segment that
/// ends at the point; 0 for the first point). With frame.lonlat the first columns are lon,lat.
/// With `risk` (PlanResult::risk, of this path) also r_lon, r_lat, slope_deg, zone (none, avoid,
/// forbidden) of the segment that ends at the point, and margin: the point's stability margin
/// h_max - max |h - median| [m] (empty where nothing is known).
void write_path_csv(const std::string& file, const Path& path, const OutputFrame& frame = {},
                    const PathRisk* risk = nullptr);
/// Writes the plan as JSON: status, metrics, raw and smoothed paths, and the frame ("crs");
/// "segments" (per segment r_lon, r_lat, w, slope_deg, avoid, zone) and "node_margin" (per point).
void write_plan_json(const std::string& file, const PlanResult& plan, double safety_factor,
                     const OutputFrame& frame = {});
/// Writes the plan as GeoJSON: a FeatureCollection with the raw path and the smoothed path as
/// LineStrings and the metrics as properties (the raw path's with "node_margin"), then one
/// LineString feature per raw segment (kind "segment", index, r_lon, r_lat, w, slope_deg,
/// avoid, zone). Coordinates in the map's CRS, named in a "crs"
/// member (as GDAL and QGIS read it) when it has an EPSG code; in WGS84 longitude/latitude (RFC
/// 7946, no "crs" member) with frame.lonlat or when the CRS has no EPSG code; plain map metres
/// when the map has no CRS.
void write_plan_geojson(const std::string& file, const PlanResult& plan, double safety_factor,
                        const OutputFrame& frame = {});
/// Writes the plan in the format chosen by the file's extension (.csv, .json, .geojson). A plan
/// that found no path is written too, so that no earlier "found" file is left under the name:
/// JSON with the status, the message and empty path arrays; GeoJSON with no features and the
/// status and message in a top-level "properties" member; CSV with the header only.
/// Every writer here writes through AtomicFile (trg/atomic_file.hpp): the old file stays on error.
void write_plan(const std::string& file, const PlanResult& plan, double safety_factor, const OutputFrame& frame = {});

/// Writes the graph as JSON: nodes [x, y, z, state] and edges [i, j, d, w].
void write_graph_json(const std::string& file, const Graph& graph);

/// Writes the graph as GeoJSON in the layout of the Nav2 Route Server's GeoJSON graph loader
/// (nav2_route::GeoJsonGraphFileLoader): every node a Point feature with properties id, frame
/// and metadata (z, state); every edge two directed LineString features (a->b and b->a) with
/// id, startid, endid, cost = d (1 + Gamma w) (1 + avoid) (eq. 7; avoid: Edge::avoid, 0 outside
/// avoid zones), overridable = false, and d, w and avoid. Node
/// ids are the graph's node indices, edge ids start after the last node id. Invalid nodes and
/// their edges are left out. Coordinates as for write_plan_geojson (map frame, crs member when
/// the map has an EPSG code; lon/lat with frame.lonlat).
void write_graph_geojson(const std::string& file, const Graph& graph, double safety_factor,
                         const OutputFrame& frame = {}, const std::string& frame_id = "map");

}  // namespace trg::io
