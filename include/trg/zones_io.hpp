// trg: keep-out zones, allowed areas and avoid zones from files (issue 16). Polygons from GeoJSON
// (or any OGR vector: Shapefile, GeoPackage) are rasterised onto the map's grid with
// GDALRasterizeGeometries (ALL_TOUCHED); raster masks (any GDAL raster, nonzero = in the zone)
// are resampled onto it (nearest). The result is the core's ZoneMask.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "trg/io.hpp"
#include "trg/terrain.hpp"
#include "trg/zones.hpp"

namespace trg::io {

/// One zone file and what it means.
struct ZoneFile {
  ZoneKind kind = ZoneKind::KeepOut;
  std::string path;
  double factor = 0.0;  ///< for Avoid: the cost factor, in (0, kMaxAvoidFactor]
};

/// The largest avoid factor accepted (a cost 10^6 times eq. 7's is "never" in all but name).
constexpr double kMaxAvoidFactor = 1e6;

/// Bounds on the work one zone file may cause (a hostile file is refused before it is parsed).
struct ZoneLoadLimits {
  std::uintmax_t max_file_bytes = 64ull << 20;  ///< vector files (GeoJSON is parsed whole in memory)
  std::size_t max_features = 100000;           ///< polygons (features) in a vector file
  std::size_t max_vertices = 2000000;          ///< vertices of all its polygons together
  double max_raster_cells = 4e8;               ///< cells of a raster mask
};

/// How the coordinates of a polygon file are read.
enum class ZoneFrame {
  /// The file's CRS: its "crs" member, and WGS84 longitude/latitude (RFC 7946) without one,
  /// transformed into the map's CRS with PROJ. On a map without a CRS: map metres.
  Auto,
  /// Map coordinates [m], whatever the file says.
  Map,
};

struct ZoneLoadOptions {
  ZoneFrame frame = ZoneFrame::Auto;
  ZoneLoadLimits limits;
};

/// Marks the zone of `file` on `mask` (which lies on `map`'s grid; `crs` is the map's CRS, empty
/// for a map in plain metres). A vector file's polygons are rasterised with all touched cells; a
/// raster is resampled (nearest; nonzero and not nodata = in the zone). Throws IoError, one line
/// naming the file and the problem: no such file, neither a vector nor a raster GDAL reads, a
/// file or polygon count beyond the limits, a feature that is not a Polygon/MultiPolygon, an
/// empty or invalid (self-intersecting) polygon (OGRGeometry::IsValid), coordinates that are
/// not longitude/latitude where the file says they are, a CRS PROJ cannot transform into the
/// map's, a zone wholly off the map, an avoid factor that is not finite or outside
/// (0, kMaxAvoidFactor].
void add_zone_file(ZoneMask& mask, const ElevationMap& map, const Crs& crs, const ZoneFile& file,
                   const ZoneLoadOptions& options = {});

/// The same for GeoJSON text (an HTTP body); `what` names it in messages.
void add_zone_geojson(ZoneMask& mask, const ElevationMap& map, const Crs& crs, const std::string& geojson,
                      ZoneKind kind, double factor = 0.0, const std::string& what = "GeoJSON",
                      const ZoneLoadOptions& options = {});

/// All the zone files on one mask on `map`'s grid.
ZoneMask load_zones(const ElevationMap& map, const Crs& crs, const std::vector<ZoneFile>& files,
                    const ZoneLoadOptions& options = {});

/// "FILE:FACTOR" (the CLI's --avoid) as an avoid ZoneFile. Throws IoError naming the text when
/// there is no ":FACTOR" or the factor is not a number in (0, kMaxAvoidFactor].
ZoneFile parse_avoid_spec(const std::string& spec);

}  // namespace trg::io
