// Zones from files (issue 16): OGR polygons rasterised onto the map's grid (GDALRasterizeGeometries,
// ALL_TOUCHED), GDAL raster masks resampled onto it (GDALReprojectImage, nearest).
#include "trg/zones_io.hpp"

#include <cpl_string.h>
#include <cpl_vsi.h>
#include <gdal_alg.h>
#include <gdal_priv.h>
#include <gdalwarper.h>
#include <ogr_geometry.h>
#include <ogr_spatialref.h>
#include <ogrsf_frmts.h>

#include <algorithm>
#include <atomic>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <limits>
#include <memory>
#include <unistd.h>

#include "io/gdal_raster.hpp"

namespace trg::io {

namespace {
struct GeometryDeleter {
  void operator()(OGRGeometry* g) const { OGRGeometryFactory::destroyGeometry(g); }
};
using GeometryPtr = std::unique_ptr<OGRGeometry, GeometryDeleter>;

std::string num(double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.6g", v);
  return buf;
}

void check_factor(const ZoneFile& f, const std::string& what) {
  if (f.kind != ZoneKind::Avoid) return;
  if (!std::isfinite(f.factor) || !(f.factor > 0.0) || f.factor > kMaxAvoidFactor)
    throw IoError(what + ": avoid factor " + num(f.factor) + " must be a finite number in (0, " + num(kMaxAvoidFactor) + "]");
  // the mask keeps floats: 1e-320 passed the check above and ZoneMask::mark refused the 0 it became
  if (!(static_cast<float>(f.factor) >= std::numeric_limits<float>::min()))
    throw IoError(what + ": avoid factor " + num(f.factor) + " is too small to hold (at least " +
                  num(std::numeric_limits<float>::min()) + ")");
}

/// A window of the map's grid: rows r0 .. r0 + rows - 1, columns c0 .. c0 + cols - 1.
struct GridWindow {
  int r0 = 0, c0 = 0, rows = 0, cols = 0;
  static GridWindow whole(const ElevationMap& map) { return {0, 0, map.rows(), map.cols()}; }
};

/// A MEM raster on a window of the map's grid (north-up, the map's resolution).
gdal::Dataset grid_dataset(const ElevationMap& map, GDALDataType type, const GridWindow& w) {
  GDALDriver* mem = GetGDALDriverManager()->GetDriverByName("MEM");
  if (!mem) throw IoError("GDAL has no MEM driver");
  gdal::Dataset ds(mem->Create("", w.cols, w.rows, 1, type, nullptr));
  if (!ds) throw IoError("cannot make a raster of the map's size" + gdal::last_error());
  double gt[6] = {map.x_min() + w.c0 * map.resolution(), map.resolution(), 0.0,
                  map.y_max() - w.r0 * map.resolution(), 0.0, -map.resolution()};
  ds->SetGeoTransform(gt);
  return ds;
}
gdal::Dataset grid_dataset(const ElevationMap& map, GDALDataType type) { return grid_dataset(map, type, GridWindow::whole(map)); }

/// Marks the cells of `zone` (one value per cell of window `w`, row-major) that are in the zone.
std::size_t mark_cells(ZoneMask& mask, const std::vector<float>& zone, const ZoneFile& f, const GridWindow& w) {
  std::size_t n = 0;
  for (int r = 0; r < w.rows; ++r)
    for (int c = 0; c < w.cols; ++c) {
      const float v = zone[static_cast<std::size_t>(r) * w.cols + c];
      if (v != 0.0f && !std::isnan(v)) {
        mask.mark(w.r0 + r, w.c0 + c, f.kind, static_cast<float>(f.factor));
        ++n;
      }
    }
  return n;
}
std::size_t mark_cells(ZoneMask& mask, const ElevationMap& map, const std::vector<float>& zone, const ZoneFile& f) {
  return mark_cells(mask, zone, f, GridWindow::whole(map));
}

std::vector<float> read_band(GDALDataset& ds, int cols, int rows) {
  std::vector<float> v(static_cast<std::size_t>(rows) * cols, 0.0f);
  if (ds.GetRasterBand(1)->RasterIO(GF_Read, 0, 0, cols, rows, v.data(), cols, rows, GDT_Float32, 0, 0) != CE_None)
    throw IoError("cannot read the rasterised zone" + gdal::last_error());
  return v;
}
std::vector<float> read_band(GDALDataset& ds, const ElevationMap& map) { return read_band(ds, map.cols(), map.rows()); }

/// The map's CRS as an OGR spatial reference (nullptr: the map has none).
std::unique_ptr<OGRSpatialReference> map_srs(const Crs& crs, const std::string& what) {
  if (crs.empty()) return nullptr;
  return std::make_unique<OGRSpatialReference>(gdal::spatial_ref(crs, what + ": "));
}

std::string srs_name(const OGRSpatialReference& s) {
  const char* n = s.GetName();
  return n ? n : "unnamed CRS";
}

/// The polygons of an open vector dataset, on `mask`.
void add_vector(GDALDataset& ds, ZoneMask& mask, const ElevationMap& map, const Crs& crs, const ZoneFile& f,
                const ZoneLoadOptions& opt, const std::string& what) {
  const ZoneLoadLimits& lim = opt.limits;
  const auto target = opt.frame == ZoneFrame::Auto ? map_srs(crs, what) : nullptr;
  std::vector<GeometryPtr> polys;
  std::size_t features = 0, vertices = 0;
  OGREnvelope all;
  OGREnvelope clip;
  const double margin = 2.0 * map.resolution();
  clip.MinX = map.x_min() - margin;
  clip.MaxX = map.x_max() + margin;
  clip.MinY = map.y_min() - margin;
  clip.MaxY = map.y_max() + margin;
  OGRPolygon clip_box;
  {
    auto ring = std::make_unique<OGRLinearRing>();
    ring->addPoint(clip.MinX, clip.MinY);
    ring->addPoint(clip.MaxX, clip.MinY);
    ring->addPoint(clip.MaxX, clip.MaxY);
    ring->addPoint(clip.MinX, clip.MaxY);
    ring->addPoint(clip.MinX, clip.MinY);
    clip_box.addRingDirectly(ring.release());
  }
  for (OGRLayer* layer : ds.GetLayers()) {
    gdal::Transform ct;
    bool geographic = false;
    if (target) {
      const OGRSpatialReference* src = layer->GetSpatialRef();
      if (src && !src->IsEmpty()) {
        OGRSpatialReference s(*src);
        s.SetAxisMappingStrategy(OAMS_TRADITIONAL_GIS_ORDER);  // GeoJSON: x = longitude / easting
        geographic = s.IsGeographic();
        if (!s.IsSame(target.get())) {
          ct.reset(OGRCreateCoordinateTransformation(&s, target.get()));
          if (!ct)
            throw IoError(what + ": PROJ cannot transform from the file's CRS (" + srs_name(s) + ") to the map's (" +
                          crs.name + ")" + gdal::last_error());
        }
      }
    }
    layer->ResetReading();
    for (;;) {
      std::unique_ptr<OGRFeature> feat(layer->GetNextFeature());
      if (!feat) break;
      const std::string which = what + ": feature " + std::to_string(features + 1);
      if (++features > lim.max_features)
        throw IoError(what + ": more than " + std::to_string(lim.max_features) + " features (the limit)");
      const OGRGeometry* g = feat->GetGeometryRef();
      if (!g) throw IoError(which + " has no geometry");
      const OGRwkbGeometryType type = wkbFlatten(g->getGeometryType());
      if (type != wkbPolygon && type != wkbMultiPolygon)
        throw IoError(which + " is a " + std::string(g->getGeometryName()) +
                      ": zones are Polygon or MultiPolygon");
      const auto count_ring = [&](const OGRLinearRing* r) { vertices += r ? static_cast<std::size_t>(r->getNumPoints()) : 0; };
      const auto count_poly = [&](const OGRPolygon* p) {
        count_ring(p->getExteriorRing());
        for (int k = 0; k < p->getNumInteriorRings(); ++k) count_ring(p->getInteriorRing(k));
      };
      if (type == wkbPolygon) {
        count_poly(g->toPolygon());
      } else {
        for (const OGRPolygon* p : *g->toMultiPolygon()) count_poly(p);
      }
      if (vertices > lim.max_vertices)
        throw IoError(what + ": more than " + std::to_string(lim.max_vertices) + " vertices (the limit)");
      if (g->IsEmpty()) throw IoError(which + ": the polygon is empty");
      if (!g->IsValid())
        throw IoError(which + ": the polygon is not valid (self-intersecting, or a ring with too few points)");
      GeometryPtr copy(g->clone());
      if (geographic) {
        OGREnvelope e;
        copy->getEnvelope(&e);
        if (!(e.MinX >= -180.0 && e.MaxX <= 180.0 && e.MinY >= -90.0 && e.MaxY <= 90.0))
          throw IoError(which + ": coordinates (" + num(e.MinX) + ", " + num(e.MinY) +
                        ") are not longitude/latitude, which a GeoJSON file without a \"crs\" member holds (RFC 7946); "
                        "name the map's CRS in a \"crs\" member for map coordinates");
      }
      if (ct && copy->transform(ct.get()) != OGRERR_NONE)
        throw IoError(which + ": cannot transform its coordinates to the map's CRS (" + crs.name + ")" + gdal::last_error());
      OGREnvelope e;
      copy->getEnvelope(&e);
      all.Merge(e);
      // clipped to the map grown by two cells: GDAL's rasteriser walks (and overflows on) whatever
      // extent it is given, so a triangle of +-1e300 m hung it and one of +-1e15 m marked nothing
      if (!(e.MinX >= clip.MinX && e.MaxX <= clip.MaxX && e.MinY >= clip.MinY && e.MaxY <= clip.MaxY)) {
        if (!(e.MaxX >= clip.MinX && e.MinX <= clip.MaxX && e.MaxY >= clip.MinY && e.MinY <= clip.MaxY)) continue;
        GeometryPtr cut(copy->Intersection(&clip_box));
        if (!cut) throw IoError(which + ": cannot clip the polygon to the map" + gdal::last_error());
        if (cut->IsEmpty()) continue;
        copy = std::move(cut);
      }
      polys.push_back(std::move(copy));
    }
  }
  if (features == 0) throw IoError(what + ": no polygon in the file");
  if (all.MaxX < map.x_min() || all.MinX > map.x_max() || all.MaxY < map.y_min() || all.MinY > map.y_max())
    throw IoError(what + ": the zone lies wholly off the map (its extent x " + num(all.MinX) + " .. " + num(all.MaxX) +
                  ", y " + num(all.MinY) + " .. " + num(all.MaxY) + "; the map's x " + num(map.x_min()) + " .. " +
                  num(map.x_max()) + ", y " + num(map.y_min()) + " .. " + num(map.y_max()) + ")");
  if (polys.empty()) throw IoError(what + ": the zone covers no cell of the map (wholly off it)");
  // rasterised on the window of the grid that holds the polygons (and a cell round them), not
  // on the whole map: a 10 m zone on a 400 m map at 5 cm made a 64 MB raster and a 256 MB read
  OGREnvelope env;
  for (const GeometryPtr& g : polys) {
    OGREnvelope e;
    g->getEnvelope(&e);
    env.Merge(e);
  }
  const double res = map.resolution();
  const auto clamp_to = [](double v, int hi) { return static_cast<int>(std::clamp(v, 0.0, static_cast<double>(hi))); };
  GridWindow win;
  win.c0 = clamp_to(std::floor((env.MinX - map.x_min()) / res) - 1.0, map.cols() - 1);
  win.r0 = clamp_to(std::floor((map.y_max() - env.MaxY) / res) - 1.0, map.rows() - 1);
  win.cols = clamp_to(std::ceil((env.MaxX - map.x_min()) / res) + 1.0, map.cols() - 1) - win.c0 + 1;
  win.rows = clamp_to(std::ceil((map.y_max() - env.MinY) / res) + 1.0, map.rows() - 1) - win.r0 + 1;
  gdal::Dataset grid = grid_dataset(map, GDT_Byte, win);
  // geometry to window pixels as the whole grid's inverse geotransform computes them, less the
  // window's integer offset (exact): cells touched along cell lines are the whole grid's
  struct ToWindow {
    double igt[6];
    double c0, r0;
  } tw{{}, static_cast<double>(win.c0), static_cast<double>(win.r0)};
  const double whole_gt[6] = {map.x_min(), res, 0.0, map.y_max(), 0.0, -res};
  if (!GDALInvGeoTransform(const_cast<double*>(whole_gt), tw.igt)) throw IoError(what + ": the map's grid cannot be inverted");
  const GDALTransformerFunc to_window = [](void* arg, int dst_to_src, int n, double* x, double* y, double*, int* ok) -> int {
    const ToWindow& t = *static_cast<const ToWindow*>(arg);
    for (int i = 0; i < n; ++i) {
      if (dst_to_src) {  // window pixel -> map metres (not used by the rasteriser's forward pass)
        const double px = x[i] + t.c0, py = y[i] + t.r0;
        x[i] = (px - t.igt[0]) / t.igt[1];
        y[i] = (py - t.igt[3]) / t.igt[5];
      } else {
        const double px = t.igt[0] + x[i] * t.igt[1] + y[i] * t.igt[2];
        const double py = t.igt[3] + x[i] * t.igt[4] + y[i] * t.igt[5];
        x[i] = px - t.c0;
        y[i] = py - t.r0;
      }
      ok[i] = TRUE;
    }
    return TRUE;
  };
  std::vector<OGRGeometryH> handles;
  for (const GeometryPtr& g : polys) handles.push_back(OGRGeometry::ToHandle(g.get()));
  std::vector<double> burn(handles.size(), 1.0);
  int band = 1;
  char** ro = CSLSetNameValue(nullptr, "ALL_TOUCHED", "TRUE");
  CPLErrorReset();
  const CPLErr err = GDALRasterizeGeometries(GDALDataset::ToHandle(grid.get()), 1, &band, static_cast<int>(handles.size()),
                                             handles.data(), to_window, &tw, burn.data(), ro, nullptr, nullptr);
  CSLDestroy(ro);
  if (err != CE_None) throw IoError(what + ": cannot rasterise the polygons" + gdal::last_error());
  if (mark_cells(mask, read_band(*grid, win.cols, win.rows), f, win) == 0)
    throw IoError(what + ": the zone covers no cell of the map (wholly off it)");
}

/// A raster mask resampled onto the map's grid, on `mask`.
void add_raster(GDALDataset& src, ZoneMask& mask, const ElevationMap& map, const Crs& crs, const ZoneFile& f,
                const ZoneLoadOptions& opt, const std::string& what) {
  const double cells = static_cast<double>(src.GetRasterXSize()) * src.GetRasterYSize();
  if (cells > opt.limits.max_raster_cells)
    throw IoError(what + ": a raster mask of " + num(cells) + " cells, more than the limit (" + num(opt.limits.max_raster_cells) + ")");
  if (src.GetRasterCount() < 1) throw IoError(what + ": the raster has no band");
  double gt[6];
  const bool georef = src.GetGeoTransform(gt) == CE_None;
  std::vector<float> zone;
  if (!georef) {  // pixel for pixel
    if (src.GetRasterXSize() != map.cols() || src.GetRasterYSize() != map.rows())
      throw IoError(what + ": a raster mask without a geotransform must have the map's size (" + std::to_string(map.cols()) +
                    " x " + std::to_string(map.rows()) + "), it has " + std::to_string(src.GetRasterXSize()) + " x " +
                    std::to_string(src.GetRasterYSize()));
    zone.assign(static_cast<std::size_t>(map.rows()) * map.cols(), 0.0f);
    GDALRasterBand* b = src.GetRasterBand(1);
    CPLErrorReset();
    if (b->RasterIO(GF_Read, 0, 0, map.cols(), map.rows(), zone.data(), map.cols(), map.rows(), GDT_Float32, 0, 0) != CE_None)
      throw IoError(what + ": cannot read the raster" + gdal::last_error());
    int has_nodata = 0;
    const double nodata = b->GetNoDataValue(&has_nodata);
    if (has_nodata)
      for (float& v : zone)
        if (v == static_cast<float>(nodata)) v = 0.0f;
  } else {
    gdal::Dataset dst = grid_dataset(map, GDT_Float32);
    // both CRSs known: reproject; else the raster is taken to be in the map's frame
    std::string src_wkt, dst_wkt;
    const OGRSpatialReference* s = src.GetSpatialRef();
    if (opt.frame == ZoneFrame::Auto && !crs.empty() && s && !s->IsEmpty()) {
      char* w = nullptr;
      if (s->exportToWkt(&w) == OGRERR_NONE && w) src_wkt = w;
      CPLFree(w);
      dst_wkt = crs.wkt;
      OGRSpatialReference a, b;
      if (a.importFromWkt(src_wkt.c_str()) != OGRERR_NONE || b.importFromWkt(dst_wkt.c_str()) != OGRERR_NONE)
        throw IoError(what + ": a coordinate reference system cannot be read");
      gdal::Transform ct(OGRCreateCoordinateTransformation(&a, &b));
      if (!ct)
        throw IoError(what + ": PROJ cannot transform from the raster's CRS (" + srs_name(*s) + ") to the map's (" + crs.name + ")");
      dst->SetProjection(dst_wkt.c_str());
    }
    // a blank source SRS reads the raster in the map's frame (GDALReprojectImage takes "" as none)
    CPLErrorReset();
    const CPLErr err = GDALReprojectImage(GDALDataset::ToHandle(&src), src_wkt.empty() ? "" : src_wkt.c_str(),
                                          GDALDataset::ToHandle(dst.get()), dst_wkt.empty() ? "" : dst_wkt.c_str(),
                                          GRA_NearestNeighbour, 0.0, 0.0, nullptr, nullptr, nullptr);
    if (err != CE_None) throw IoError(what + ": cannot resample the raster onto the map's grid" + gdal::last_error());
    zone = read_band(*dst, map);
  }
  if (mark_cells(mask, map, zone, f) == 0)
    throw IoError(what + ": no cell of the raster mask on the map is in the zone (nonzero; wholly off the map?)");
}

std::string describe_file(const ZoneFile& f) { return std::string(to_string(f.kind)) + " zone '" + f.path + "'"; }

/// True when the file's first byte past blanks (and a UTF-8 byte order mark) opens a JSON text.
bool looks_like_json(const std::string& path) {
  std::FILE* fp = std::fopen(path.c_str(), "rb");
  if (!fp) return false;
  unsigned char head[256];
  const std::size_t n = std::fread(head, 1, sizeof head, fp);
  std::fclose(fp);
  std::size_t k = n >= 3 && head[0] == 0xEF && head[1] == 0xBB && head[2] == 0xBF ? 3 : 0;
  while (k < n && (head[k] == ' ' || head[k] == '\t' || head[k] == '\n' || head[k] == '\r')) ++k;
  return k < n && (head[k] == '{' || head[k] == '[');
}

void check_mask(const ZoneMask& mask, const ElevationMap& map, const std::string& what) {
  if (mask.rows() == 0 || !mask.fits(map)) throw IoError(what + ": the zone mask does not lie on the map's grid");
}
}  // namespace

void add_zone_file(ZoneMask& mask, const ElevationMap& map, const Crs& crs, const ZoneFile& file,
                   const ZoneLoadOptions& options) {
  const std::string what = describe_file(file);
  check_factor(file, what);
  check_mask(mask, map, what);
  namespace fs = std::filesystem;
  std::error_code ec;
  if (!fs::exists(file.path, ec)) throw IoError(what + ": no such file");
  if (!fs::is_regular_file(file.path, ec)) throw IoError(what + ": not a regular file");
  const std::uintmax_t bytes = fs::file_size(file.path, ec);
  const bool over = !ec && bytes > options.limits.max_file_bytes;
  const auto too_big = [&] {
    return IoError(what + ": " + std::to_string(bytes) + " bytes, more than the limit for a polygon file (" +
                   std::to_string(options.limits.max_file_bytes) + ")");
  };
  // GDAL's GeoJSON driver reads the whole file when it opens it: a text too big is refused
  // before that (300 MB took 16 s to be refused after it)
  if (over && looks_like_json(file.path)) throw too_big();
  gdal::check_sidecars(file.path, what);  // a shapefile's .dbf or .shx a FIFO: GDAL hung on it
  gdal::register_once();
  CPLErrorReset();
  static const char* const vector_drivers[] = {"GeoJSON", "ESRI Shapefile", "GPKG", nullptr};
  static const char* const lazy_vector_drivers[] = {"ESRI Shapefile", "GPKG", nullptr};
  gdal::Dataset vec(GDALDataset::FromHandle(GDALOpenEx(file.path.c_str(), GDAL_OF_VECTOR | GDAL_OF_READONLY,
                                                       over ? lazy_vector_drivers : vector_drivers, nullptr, nullptr)));
  if (vec && vec->GetLayerCount() > 0) {
    if (over) throw too_big();
    add_vector(*vec, mask, map, crs, file, options, what);
    return;
  }
  vec.reset();
  CPLErrorReset();
  gdal::Dataset ras = gdal::open_raster(file.path, what, "neither polygons (GeoJSON) nor a raster GDAL can read");  // not polygons: a raster mask, or an error
  add_raster(*ras, mask, map, crs, file, options, what);
}

void add_zone_geojson(ZoneMask& mask, const ElevationMap& map, const Crs& crs, const std::string& geojson, ZoneKind kind,
                      double factor, const std::string& what_in, const ZoneLoadOptions& options) {
  const ZoneFile f{kind, what_in, factor};
  const std::string what = std::string(to_string(kind)) + " zone " + what_in;
  check_factor(f, what);
  check_mask(mask, map, what);
  if (geojson.size() > options.limits.max_file_bytes)
    throw IoError(what + ": " + std::to_string(geojson.size()) + " bytes, more than the limit (" +
                  std::to_string(options.limits.max_file_bytes) + ")");
  gdal::register_once();
  static std::atomic<unsigned> serial{0};
  const std::string name = "/vsimem/trg_zone_" + std::to_string(::getpid()) + "_" + std::to_string(serial++) + ".geojson";
  VSILFILE* fp = VSIFileFromMemBuffer(name.c_str(), reinterpret_cast<GByte*>(const_cast<char*>(geojson.data())),
                                      static_cast<vsi_l_offset>(geojson.size()), FALSE);
  if (!fp) throw IoError(what + ": cannot hand the text to GDAL");
  VSIFCloseL(fp);
  struct Unlink {
    std::string n;
    ~Unlink() { VSIUnlink(n.c_str()); }
  } unlink{name};
  static const char* const drivers[] = {"GeoJSON", nullptr};
  CPLErrorReset();
  gdal::Dataset vec(GDALDataset::FromHandle(GDALOpenEx(name.c_str(), GDAL_OF_VECTOR | GDAL_OF_READONLY, drivers, nullptr, nullptr)));
  if (!vec) throw IoError(what + ": not GeoJSON GDAL can read" + gdal::last_error());
  add_vector(*vec, mask, map, crs, f, options, what);
}

ZoneMask load_zones(const ElevationMap& map, const Crs& crs, const std::vector<ZoneFile>& files, const ZoneLoadOptions& options) {
  ZoneMask mask(map);
  for (const ZoneFile& f : files) add_zone_file(mask, map, crs, f, options);
  return mask;
}

ZoneFile parse_avoid_spec(const std::string& spec) {
  const std::size_t colon = spec.rfind(':');
  if (colon == std::string::npos || colon == 0 || colon + 1 == spec.size())
    throw IoError("--avoid '" + spec + "': expected FILE:FACTOR (for example zone.geojson:2)");
  ZoneFile f{ZoneKind::Avoid, spec.substr(0, colon), 0.0};
  const std::string tail = spec.substr(colon + 1);
  double v = 0.0;
  const auto [end, ec] = std::from_chars(tail.data(), tail.data() + tail.size(), v);
  if (ec == std::errc::result_out_of_range && end == tail.data() + tail.size())
    throw IoError("--avoid '" + spec + "': the factor '" + tail + "' is out of range (give one in (0, " + num(kMaxAvoidFactor) + "])");
  if (ec != std::errc() || end != tail.data() + tail.size())
    throw IoError("--avoid '" + spec + "': the factor '" + tail + "' is not a number");
  f.factor = v;
  check_factor(f, "--avoid '" + spec + "'");
  return f;
}

}  // namespace trg::io
