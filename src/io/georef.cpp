// Coordinate reference systems of map files and transforms to WGS84 longitude/latitude (GDAL's
// OGR spatial references, PROJ underneath).
#include <gdal_priv.h>
#include <ogr_spatialref.h>

#include <filesystem>
#include <memory>
#include <mutex>

#include "io/gdal_raster.hpp"
#include "trg/io.hpp"

namespace trg::io {

Crs read_crs(const std::string& path) { return gdal::crs_of(*gdal::open(path)); }

Crs gdal::crs_of(const GDALDataset& ds) {
  const OGRSpatialReference* srs = ds.GetSpatialRef();
  Crs crs;
  if (!srs || srs->IsEmpty()) return crs;
  const char* const wkt_opts[] = {"FORMAT=WKT2_2018", nullptr};
  char* wkt = nullptr;
  if (srs->exportToWkt(&wkt, wkt_opts) == OGRERR_NONE && wkt) crs.wkt = wkt;
  CPLFree(wkt);
  if (const char* name = srs->GetName()) crs.name = name;
  OGRSpatialReference copy(*srs);
  if (copy.AutoIdentifyEPSG() == OGRERR_NONE || copy.GetAuthorityName(nullptr)) {
    const char* auth = copy.GetAuthorityName(nullptr);
    const char* code = copy.GetAuthorityCode(nullptr);
    if (auth && code && std::string(auth) == "EPSG") crs.epsg = std::atoi(code);
  }
  return crs;
}

OGRSpatialReference gdal::spatial_ref(const Crs& crs, const std::string& prefix) {
  OGRSpatialReference srs;
  if (srs.importFromWkt(crs.wkt.c_str()) != OGRERR_NONE)
    throw IoError(prefix + "the map's coordinate reference system cannot be read back (" + crs.name + ")");
  srs.SetAxisMappingStrategy(OAMS_TRADITIONAL_GIS_ORDER);
  return srs;
}

struct LonLatTransform::Impl {
  gdal::Transform forward, inverse;
  std::string name;
};

LonLatTransform::LonLatTransform(const Crs& crs) : impl_(std::make_unique<Impl>()) {
  if (crs.empty())
    throw IoError("the map has no coordinate reference system, so longitude/latitude cannot be used with it");
  gdal::register_once();
  OGRSpatialReference map_srs = gdal::spatial_ref(crs), wgs84;
  wgs84.SetWellKnownGeogCS("WGS84");
  // longitude first, latitude second, whatever the CRS's official axis order
  wgs84.SetAxisMappingStrategy(OAMS_TRADITIONAL_GIS_ORDER);
  impl_->forward.reset(OGRCreateCoordinateTransformation(&map_srs, &wgs84));
  impl_->inverse.reset(OGRCreateCoordinateTransformation(&wgs84, &map_srs));
  if (!impl_->forward || !impl_->inverse)
    throw IoError("PROJ cannot transform between the map's CRS (" + crs.name + ") and WGS84 longitude/latitude");
  impl_->name = crs.name;
}

LonLatTransform::~LonLatTransform() = default;
LonLatTransform::LonLatTransform(LonLatTransform&&) noexcept = default;
LonLatTransform& LonLatTransform::operator=(LonLatTransform&&) noexcept = default;

Point2 LonLatTransform::to_lonlat(Point2 p) const {
  double x = p.x, y = p.y;
  if (!impl_->forward->Transform(1, &x, &y))
    throw IoError("cannot transform (" + std::to_string(p.x) + ", " + std::to_string(p.y) + ") from " + impl_->name +
                  " to longitude/latitude");
  return {x, y};
}

Point2 LonLatTransform::from_lonlat(Point2 ll) const {
  double x = ll.x, y = ll.y;
  if (!(ll.x >= -180.0 && ll.x <= 180.0 && ll.y >= -90.0 && ll.y <= 90.0) || !impl_->inverse->Transform(1, &x, &y))
    throw IoError("cannot transform longitude " + std::to_string(ll.x) + ", latitude " + std::to_string(ll.y) + " to " +
                  impl_->name + " (longitude must be in [-180, 180], latitude in [-90, 90])");
  return {x, y};
}

}  // namespace trg::io
