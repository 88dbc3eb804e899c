// Attack pass regression tests: map and zone files that make GDAL read files other than the one
// named (a header naming its data file anywhere, a sidecar that is a FIFO). Each FIFO has a
// watcher that notices when GDAL opens it and lets it go (EOF), so a regression fails the test
// instead of hanging it.
#include <fcntl.h>
#include <gdal_priv.h>
#include <gtest/gtest.h>
#include <ogrsf_frmts.h>
#include <sys/stat.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <string>
#include <thread>

#include "scratch.hpp"
#include "trg/io.hpp"
#include "trg/load_map.hpp"
#include "trg/zones_io.hpp"

namespace fs = std::filesystem;
using namespace trg;

namespace {

const std::string kOlinda = std::string(TRG_DATA_DIR) + "/olinda_50m.tif";

/// A FIFO at `path` and a thread that opens its write end as soon as a reader has opened it
/// (then closes it: the reader sees EOF and goes on). opened() says whether anyone did.
class WatchedFifo {
 public:
  explicit WatchedFifo(std::string path) : path_(std::move(path)) {
    fs::remove(path_);
    if (::mkfifo(path_.c_str(), 0600) != 0) throw std::runtime_error("mkfifo " + path_);
    thread_ = std::thread([this] {
      while (!stop_) {
        const int fd = ::open(path_.c_str(), O_WRONLY | O_NONBLOCK);
        if (fd >= 0) {  // a reader is waiting on it
          opened_ = true;
          ::close(fd);
        }
        std::this_thread::sleep_for(std::chrono::milliseconds(20));
      }
    });
  }
  ~WatchedFifo() {
    stop_ = true;
    thread_.join();
    fs::remove(path_);
  }
  bool opened() const { return opened_; }

 private:
  std::string path_;
  std::atomic<bool> stop_{false}, opened_{false};
  std::thread thread_;
};

std::string load_error(const std::string& path) {
  try {
    io::load_map(path);
  } catch (const std::exception& e) {
    return e.what();
  }
  return {};
}

bool has(const std::string& s, const std::string& part) { return s.find(part) != std::string::npos; }

/// A 20 x 20 Int32 ERS header (its data in the file `data_file`).
void write_ers(const std::string& path, const std::string& data_file) {
  std::ofstream(path) << "DatasetHeader Begin\n\tVersion\t= \"6.0\"\n\tDataSetType\t= ERStorage\n\tDataFile\t= \"" << data_file
                      << "\"\n\tDataType\t= Raster\n\tByteOrder\t= LSBFirst\n\tRasterInfo Begin\n\t\tCellType\t= Signed32BitInteger\n"
                         "\t\tNrOfLines\t= 20\n\t\tNrOfCellsPerLine\t= 20\n\t\tNrOfBands\t= 1\n\t\tCellInfo Begin\n\t\t\tXdimension\t= 0.5\n"
                         "\t\t\tYdimension\t= 0.5\n\t\tCellInfo End\n\tRasterInfo End\nDatasetHeader End\n";
}

}  // namespace

TEST(GdalReferences, AHeaderNamingItsDataFileElsewhereIsNotOpened) {
  // ERS names its data file (DataFile = "..."), PDS4 its image (<file_name>): any path, so a map
  // read /etc/passwd as heights (and trg serve shows a map's heights), or waited on a FIFO
  const std::string dir = trg_test::fresh_folder("gdalref", "ers");
  // the data in the folder above, named relative to the header ("../NAME")
  const std::string raw = trg_test::scratch("gdalref", "elsewhere.bin");
  const std::string up = "../" + fs::path(raw).filename().string();
  std::ofstream(raw, std::ios::binary) << std::string(20 * 20 * 4, '\1');
  write_ers(dir + "/plain.ers", up);
  const std::string msg = load_error(dir + "/plain.ers");
  EXPECT_TRUE(has(msg, "GDAL reads it as ERS")) << msg;
  EXPECT_TRUE(has(msg, "gdal_translate")) << msg;
  {
    WatchedFifo fifo(dir + "/data.fifo");
    write_ers(dir + "/fifo.ers", "data.fifo");
    const std::string m = load_error(dir + "/fifo.ers");
    EXPECT_TRUE(has(m, "GDAL reads it as ERS")) << m;
    EXPECT_FALSE(fifo.opened()) << "GDAL opened the FIFO an ERS header names";
  }
  // PDS4: GDAL's own label of a copy of the bundled map, its <file_name> pointed elsewhere
  GDALAllRegister();
  GDALDriver* pds4 = GetGDALDriverManager()->GetDriverByName("PDS4");
  if (pds4) {
    GDALDataset* src = static_cast<GDALDataset*>(GDALOpen(kOlinda.c_str(), GA_ReadOnly));
    ASSERT_NE(src, nullptr);
    GDALClose(pds4->CreateCopy((dir + "/olinda.xml").c_str(), src, FALSE, nullptr, nullptr, nullptr));
    GDALClose(src);
    std::string label = trg_test::slurp(dir + "/olinda.xml");
    const std::size_t at = label.find("<file_name>olinda.img</file_name>");
    ASSERT_NE(at, std::string::npos);
    label.replace(at, std::string("<file_name>olinda.img</file_name>").size(), "<file_name>" + up + "</file_name>");
    std::ofstream(dir + "/moved.xml") << label;
    const std::string m = load_error(dir + "/moved.xml");
    EXPECT_TRUE(has(m, "GDAL reads it as PDS4")) << m;
  }
  // the same map as a GeoTIFF opens
  EXPECT_GT(io::load_map(kOlinda).map.known_count(), 0u);
  fs::remove_all(dir);
  fs::remove(raw);
}

TEST(GdalReferences, ASidecarThatIsAFifoIsRefusedBeforeGdalWaitsOnIt) {
  // GDAL reads x.tif.aux.xml (and x.aux, x.tfw, ...) next to a GeoTIFF: a FIFO there (or a
  // symlink to one) hung the loader; the error names it
  const std::string dir = trg_test::fresh_folder("gdalref", "sidecar");
  fs::copy_file(kOlinda, dir + "/m.tif");
  EXPECT_GT(io::load_map(dir + "/m.tif").map.known_count(), 0u);
  {
    WatchedFifo fifo(dir + "/m.tif.aux.xml");
    const std::string m = load_error(dir + "/m.tif");
    EXPECT_TRUE(has(m, "m.tif.aux.xml")) << m;
    EXPECT_TRUE(has(m, "not a regular file")) << m;
    EXPECT_FALSE(fifo.opened()) << "GDAL opened the FIFO .aux.xml";
  }
  {
    WatchedFifo fifo(dir + "/other.fifo");
    fs::create_symlink(dir + "/other.fifo", dir + "/M.AUX");  // any case, through a symlink
    const std::string m = load_error(dir + "/m.tif");
    EXPECT_TRUE(has(m, "M.AUX")) << m;
    EXPECT_FALSE(fifo.opened()) << "GDAL opened the FIFO .aux";
    fs::remove(dir + "/M.AUX");
  }
  // a regular sidecar and an unrelated FIFO are no reason to refuse
  std::ofstream(dir + "/m.tif.aux.xml") << "<PAMDataset></PAMDataset>\n";
  WatchedFifo unrelated(dir + "/mm.fifo");
  EXPECT_GT(io::load_map(dir + "/m.tif").map.known_count(), 0u);
  EXPECT_FALSE(unrelated.opened());
  fs::remove_all(dir);
}

TEST(GdalReferences, AShapefileZoneWhoseDbfIsAFifoIsRefused) {
  const std::string dir = trg_test::fresh_folder("gdalref", "shp");
  GDALAllRegister();
  GDALDriver* shp = GetGDALDriverManager()->GetDriverByName("ESRI Shapefile");
  ASSERT_NE(shp, nullptr);
  {
    GDALDataset* ds = shp->Create((dir + "/z.shp").c_str(), 0, 0, 0, GDT_Unknown, nullptr);
    ASSERT_NE(ds, nullptr);
    OGRLayer* layer = ds->CreateLayer("z", nullptr, wkbPolygon, nullptr);
    ASSERT_NE(layer, nullptr);
    OGRFeature* f = OGRFeature::CreateFeature(layer->GetLayerDefn());
    OGRGeometry* g = nullptr;
    OGRGeometryFactory::createFromWkt("POLYGON ((10 10, 20 10, 20 20, 10 20, 10 10))", nullptr, &g);
    f->SetGeometryDirectly(g);
    ASSERT_EQ(layer->CreateFeature(f), OGRERR_NONE);
    OGRFeature::DestroyFeature(f);
    GDALClose(ds);
  }
  const io::LoadedMap load = io::load_map(kOlinda);
  const io::ZoneFile zone{ZoneKind::KeepOut, dir + "/z.shp", 0.0};
  EXPECT_GT(io::load_zones(load.map, load.crs, {zone}).keep_out_cells(), 0u);  // a plain shapefile is read
  fs::remove(dir + "/z.dbf");
  WatchedFifo fifo(dir + "/z.dbf");
  std::string msg;
  try {
    io::load_zones(load.map, load.crs, {zone});
  } catch (const std::exception& e) {
    msg = e.what();
  }
  EXPECT_TRUE(has(msg, "z.dbf")) << msg;
  EXPECT_FALSE(fifo.opened()) << "GDAL opened the FIFO .dbf";
  fs::remove_all(dir);
}

TEST(GdalReferences, SparseXyzTextSpanningAHugeGridIsRefusedBeforeItsCellsAreRead) {
  // four XYZ lines 300 m apart with a 1 cm step: GDAL makes a 30001 x 30001 grid of them (9e8
  // cells, 4 GB of heights read from 38 bytes); the same lines 3 m apart (90,601 cells) load
  const std::string dir = trg_test::fresh_folder("gdalref", "xyz");
  std::ofstream(dir + "/far.xyz") << "0 300 1\n0.01 300 1\n0 299.99 1\n300 0 1\n";
  const std::string m = load_error(dir + "/far.xyz");
  EXPECT_TRUE(has(m, "30001 x 30001 cells")) << m;
  EXPECT_TRUE(has(m, "XYZ text")) << m;
  std::ofstream(dir + "/near.xyz") << "0 3 1\n0.01 3 1\n0 2.99 1\n3 0 1\n";
  const io::LoadedMap near = io::load_map(dir + "/near.xyz");
  EXPECT_EQ(near.map.rows(), 301);
  EXPECT_EQ(near.map.cols(), 301);
  fs::remove_all(dir);
}
