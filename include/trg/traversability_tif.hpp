// trg: the traversability raster as a GeoTIFF (issue 15), for GIS users.
#pragma once

#include <string>
#include <vector>

#include "trg/io.hpp"
#include "trg/terrain.hpp"

namespace trg::io {

/// Writes `values` (trg::traversability(): per cell the best risk in [0, 1], -1 not standable,
/// -2 standable but not reached by the graph, NaN unknown) as a one-band Float32 GeoTIFF on the
/// map's grid, georeferenced in `crs` (none: the map's local metres), NaN as nodata, DEFLATE.
/// Written atomically (trg/atomic_file.hpp). Throws IoError naming the file.
void write_traversability_tif(const std::string& file, const ElevationMap& map, const std::vector<float>& values,
                              const Crs& crs = {});

/// Writes the map's heights [m] as a one-band Float32 GeoTIFF (NaN unknown and nodata, DEFLATE)
/// that load_map reads back cell for cell; atomically. Throws IoError naming the file.
void write_elevation_tif(const std::string& file, const ElevationMap& map, const Crs& crs = {});

}  // namespace trg::io
