// Internal to trg_io: a raster opened once with GDAL, read by load_raster, read_crs and load_map;
// the GDAL handles trg_io owns (datasets, coordinate transformations).
#pragma once

#include <gdal_priv.h>
#include <ogr_spatialref.h>

#include <memory>
#include <string>

#include "trg/io.hpp"

namespace trg::io::gdal {

/// GDALAllRegister and a quiet error handler (errors are reported through exceptions), once.
void register_once();
/// ": <GDAL's last error message>", or "" when it has none.
std::string last_error();

struct DatasetCloser {
  void operator()(GDALDataset* d) const { GDALClose(d); }
};
using Dataset = std::unique_ptr<GDALDataset, DatasetCloser>;

struct TransformDeleter {
  void operator()(OGRCoordinateTransformation* t) const { OGRCoordinateTransformation::DestroyCT(t); }
};
/// An owned OGR coordinate transformation (OGRCreateCoordinateTransformation's result).
using Transform = std::unique_ptr<OGRCoordinateTransformation, TransformDeleter>;

/// The GDAL raster drivers trg opens files with (maps and zone masks): formats that read the
/// named local file and its sidecars only. VRT, the network drivers (WMS, WMTS, WCS, ...) and
/// other formats that follow references to further files or URLs are left out: a map or zone
/// file is hostile input, and a .vrt naming a FIFO hangs, a GDAL_WMS XML makes requests.
/// A nullptr-terminated list for GDALOpenEx.
const char* const* raster_drivers();

/// Throws IoError (starting with `what`) when a file next to `path` that GDAL may open with it
/// as a sidecar (a name starting with the file's name or its stem and a dot, any case:
/// x.tif.aux.xml, x.aux, x.tfw, x.prj, x.hdr, x.dbf) is not a regular file: GDAL waited for
/// ever on a FIFO there (a GeoTIFF's .aux.xml, a shapefile's .dbf).
void check_sidecars(const std::string& path, const std::string& what);

/// Opens `path` (a regular file) read-only as a raster with raster_drivers(); `what` starts
/// the error ("map 'x.tif'"). Throws IoError: not a raster GDAL can read, or a format that is
/// not allowed (named, with the conversion that helps).
Dataset open_raster(const std::string& path, const std::string& what,
                    const std::string& unreadable = "not a raster GDAL can read");

/// Opens `path` read-only as a raster. Throws IoError naming the file: no such file, a
/// directory, not a raster GDAL can read.
Dataset open(const std::string& path);

/// What read_heights saw in the file.
struct RasterFacts {
  int bands = 0;                   ///< bands in the file
  bool has_geotransform = false;   ///< the file places its cells in a frame
  bool integer = false;            ///< the band holds integers (8/16/32-bit images, some DEMs)
  std::string type;                ///< GDAL's name of the band's data type ("Byte", "UInt16", "Float32")
};

/// The facts of `ds` for band `band` (1-based) without reading any height. Throws IoError for a
/// band the file does not have.
RasterFacts facts(GDALDataset& ds, const std::string& path, int band);

/// The heights of `ds` as load_raster() documents them (`path` names the file in messages).
ElevationMap read_heights(GDALDataset& ds, const std::string& path, const RasterOptions& options);

/// The CRS of an open dataset (empty when it has none).
Crs crs_of(const GDALDataset& ds);

/// A (non-empty) CRS as an OGR spatial reference, x = easting or longitude first whatever the
/// CRS's official axis order. Throws IoError "<prefix>the map's coordinate reference system cannot
/// be read back (<name>)".
OGRSpatialReference spatial_ref(const Crs& crs, const std::string& prefix = "");

}  // namespace trg::io::gdal
