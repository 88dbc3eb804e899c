// The traversability raster as a GeoTIFF (trg/traversability_tif.hpp).
#include "trg/traversability_tif.hpp"

#include <cpl_string.h>
#include <cpl_vsi.h>
#include <gdal_priv.h>

#include <atomic>
#include <cmath>
#include <memory>
#include <string>
#include <unistd.h>

#include "io/gdal_raster.hpp"
#include "trg/atomic_file.hpp"

namespace trg::io {

namespace {
// Every GDAL error raised on this thread while it lives, the first failure's text kept: GDAL
// 3.6's GDALClose returns nothing, and a tile that fails to flush there leaves a short file
// whose buffer looks like any other.
class GdalErrors {
 public:
  GdalErrors() { CPLPushErrorHandlerEx(&record, this); }
  ~GdalErrors() { CPLPopErrorHandler(); }
  GdalErrors(const GdalErrors&) = delete;
  GdalErrors& operator=(const GdalErrors&) = delete;
  bool failed() const { return failed_; }
  const std::string& message() const { return message_; }

 private:
  static void CPL_STDCALL record(CPLErr level, CPLErrorNum, const char* msg) {
    auto* self = static_cast<GdalErrors*>(CPLGetErrorHandlerUserData());
    if (!self || level < CE_Failure || self->failed_) return;
    self->failed_ = true;
    self->message_ = msg ? msg : "unknown error";
  }
  bool failed_ = false;
  std::string message_;
};

// One Float32 band on the map's grid as a DEFLATE GeoTIFF, written atomically; `what` names
// the raster in errors, `description` is the band's.
void write_float_tif(const std::string& what, const std::string& file, const ElevationMap& map, const std::vector<float>& values,
                     const Crs& crs, const char* description) {
  if (map.empty()) throw IoError(what + " '" + file + "': the map is empty");
  if (values.size() != static_cast<std::size_t>(map.rows()) * map.cols())
    throw IoError(what + " '" + file + "': " + std::to_string(values.size()) + " values for a map of " +
                  std::to_string(map.rows()) + " x " + std::to_string(map.cols()) + " cells");
  gdal::register_once();
  GDALDriver* gtiff = GetGDALDriverManager()->GetDriverByName("GTiff");
  if (!gtiff) throw IoError(what + " '" + file + "': GDAL has no GTiff driver");
  // GDAL writes to a file name: a per-call in-memory file, then its bytes atomically to `file`;
  // the file, the dataset and the options go however this ends (an error, or bad_alloc thrown
  // from inside GDAL)
  static std::atomic<unsigned> counter{0};
  struct MemFile {
    std::string name;
    ~MemFile() { VSIUnlink(name.c_str()); }
  } mem{"/vsimem/trg_traversability_" + std::to_string(::getpid()) + "_" + std::to_string(counter++) + ".tif"};
  struct Close {
    void operator()(GDALDataset* d) const { GDALClose(d); }
  };
  CPLStringList options;
  options.SetNameValue("COMPRESS", "DEFLATE");
  options.SetNameValue("PREDICTOR", "3");
  options.SetNameValue("TILED", "YES");
  options.SetNameValue("BIGTIFF", "IF_SAFER");  // a map of more than 4 GB: BigTIFF, not a failure
  GdalErrors errors;
  std::unique_ptr<GDALDataset, Close> ds(gtiff->Create(mem.name.c_str(), map.cols(), map.rows(), 1, GDT_Float32, options.List()));
  if (!ds) throw IoError(what + " '" + file + "': GDAL cannot create the GeoTIFF: " + CPLGetLastErrorMsg());
  double gt[6] = {map.x_min(), map.resolution(), 0.0, map.y_max(), 0.0, -map.resolution()};
  bool ok = ds->SetGeoTransform(gt) == CE_None;
  if (ok && !crs.empty() && ds->SetProjection(crs.wkt.c_str()) != CE_None)  // (GDAL may say nothing)
    throw IoError(what + " '" + file + "': GDAL does not take the CRS" + (crs.name.empty() ? std::string() : " '" + crs.name + "'") +
                  " as a projection (not valid WKT)");
  GDALRasterBand* band = ds->GetRasterBand(1);
  ok = ok && band->SetNoDataValue(std::nan("")) == CE_None;
  band->SetDescription(description);
  ok = ok && band->RasterIO(GF_Write, 0, 0, map.cols(), map.rows(), const_cast<float*>(values.data()), map.cols(), map.rows(),
                            GDT_Float32, 0, 0) == CE_None;
  ds.reset();  // flushes the file (GDAL 3.6: no status returned; a failed flush is an error raised)
  vsi_l_offset size = 0;
  GByte* bytes = ok && !errors.failed() ? VSIGetMemFileBuffer(mem.name.c_str(), &size, FALSE) : nullptr;
  if (!bytes)
    throw IoError(what + " '" + file + "': GDAL cannot write the GeoTIFF: " +
                  (errors.failed() ? errors.message() : std::string(CPLGetLastErrorMsg())));
  write_file_atomically(file, [&](std::ostream& out) { out.write(reinterpret_cast<const char*>(bytes), static_cast<std::streamsize>(size)); });
}
}  // namespace

void write_traversability_tif(const std::string& file, const ElevationMap& map, const std::vector<float>& values,
                              const Crs& crs) {
  write_float_tif("traversability", file, map, values, crs,
                  "traversability: best edge risk w in [0, 1]; -1 not standable; -2 standable, not reached");
}

void write_elevation_tif(const std::string& file, const ElevationMap& map, const Crs& crs) {
  write_float_tif("elevation map", file, map, map.heights(), crs, "height [m]; NaN unknown");
}

}  // namespace trg::io
