// Point cloud files (.pcd, .ply) through PCL's io. Only this file needs PCL; a build without it
// gets the load_point_cloud() at the end, which throws an IoError saying so.
#ifdef TRG_HAVE_PCL
#include <pcl/PCLPointCloud2.h>
#include <pcl/console/print.h>
#include <pcl/exceptions.h>
#include <pcl/io/pcd_io.h>
#include <pcl/io/ply_io.h>

#include <algorithm>
#include <cctype>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <limits>
#include <vector>

#include "trg/pointcloud.hpp"

namespace trg::io {

namespace {

// Silences PCL's console messages while a file is read (our errors say what went wrong) and
// restores the previous verbosity afterwards. PCL's verbosity is process-wide.
class QuietPcl {
 public:
  QuietPcl() : previous_(pcl::console::getVerbosityLevel()) { pcl::console::setVerbosityLevel(pcl::console::L_ALWAYS); }
  ~QuietPcl() { pcl::console::setVerbosityLevel(previous_); }
  QuietPcl(const QuietPcl&) = delete;
  QuietPcl& operator=(const QuietPcl&) = delete;

 private:
  pcl::console::VERBOSITY_LEVEL previous_;
};

template <class T>
double read_as(const std::uint8_t* p) {
  T v;
  std::memcpy(&v, p, sizeof(T));
  return static_cast<double>(v);
}

// Reads one scalar of a PCL field type as double; NaN for a type we do not know.
double read_value(const std::uint8_t* p, std::uint8_t type) {
  using F = pcl::PCLPointField;
  switch (type) {
    case F::FLOAT32: return read_as<float>(p);
    case F::FLOAT64: return read_as<double>(p);
    case F::INT8: return read_as<std::int8_t>(p);
    case F::UINT8: return read_as<std::uint8_t>(p);
    case F::INT16: return read_as<std::int16_t>(p);
    case F::UINT16: return read_as<std::uint16_t>(p);
    case F::INT32: return read_as<std::int32_t>(p);
    case F::UINT32: return read_as<std::uint32_t>(p);
    case F::INT64: return read_as<std::int64_t>(p);
    case F::UINT64: return read_as<std::uint64_t>(p);
    default: return std::numeric_limits<double>::quiet_NaN();
  }
}

std::size_t type_size(std::uint8_t type) {
  using F = pcl::PCLPointField;
  switch (type) {
    case F::INT8: case F::UINT8: return 1;
    case F::INT16: case F::UINT16: return 2;
    case F::INT32: case F::UINT32: case F::FLOAT32: return 4;
    case F::INT64: case F::UINT64: case F::FLOAT64: return 8;
    default: return 0;
  }
}

/// Bytes of the file after its first `header_bytes`; 0 when the size cannot be read.
std::uintmax_t body_bytes(const std::string& path, std::uintmax_t header_bytes) {
  std::error_code ec;
  const std::uintmax_t size = std::filesystem::file_size(path, ec);
  return ec || size < header_bytes ? 0 : size - header_bytes;
}

/// Empty when `count` records of at least `record_bytes` each fit in `body` bytes, else the
/// complaint. PCL sizes (and zero-fills) its buffer from the header's count before it reads a
/// byte of the body, so a 240 KB file claiming 1e8 points cost 1.2 GB and half a minute.
std::string claim_problem(const char* what, long double count, long double record_bytes, std::uintmax_t body) {
  if (count * record_bytes <= static_cast<long double>(body)) return "";
  char buf[256];
  std::snprintf(buf, sizeof buf, "the header announces %.0Lf %s, which need at least %.0Lf bytes; the file holds %ju after its header: truncated or corrupt",
                count, what, count * record_bytes, body);
  return buf;
}

/// Empty when the PLY header follows the grammar PCL handles (ply, format, then comment /
/// obj_info / element NAME COUNT / property TYPE NAME / property list T T NAME lines, then
/// end_header), with no list property in the vertex element; else what is wrong.
std::string ply_header_problem(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::string line;
  int n = 0;
  std::string element;
  bool format = false, ascii = false;
  std::uintmax_t header_bytes = 0;
  long double need = 0;           // the least number of body bytes the elements take
  long double element_count = 0;  // of the current element
  long double record = 0;         // least bytes per record of the current element
  long double records = 0;         // of all elements
  const auto close_element = [&] {
    need += element_count * record;
    records += element_count;
  };
  const auto type_bytes = [](const std::string& t) -> int {
    if (t == "char" || t == "uchar" || t == "int8" || t == "uint8") return 1;
    if (t == "short" || t == "ushort" || t == "int16" || t == "uint16") return 2;
    if (t == "double" || t == "float64") return 8;
    return 4;
  };
  static const char* const kTypes[] = {"char", "uchar", "short", "ushort", "int", "uint", "float", "double",
                                       "int8", "uint8", "int16", "uint16", "int32", "uint32", "float32", "float64"};
  const auto is_type = [](const std::string& t) {
    for (const char* k : kTypes)
      if (t == k) return true;
    return false;
  };
  while (n < 10000 && std::getline(in, line)) {
    ++n;
    header_bytes += line.size() + 1;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    std::istringstream ss(line);
    std::string word;
    ss >> word;
    const std::string at = "header line " + std::to_string(n);
    if (n == 1) {
      if (word != "ply" || ss >> word) return "it does not start with 'ply'";
      continue;
    }
    if (word == "end_header") {
      if (!format) return "no format line";
      close_element();
      return claim_problem("element records", records, records > 0 ? need / records : 0, body_bytes(path, header_bytes));
    }
    if (word == "comment" || word == "obj_info") continue;
    if (word == "format") {
      std::string kind, version;
      if (!(ss >> kind >> version) || (kind != "ascii" && kind != "binary_little_endian" && kind != "binary_big_endian"))
        return at + ": bad format line";
      format = true;
      ascii = kind == "ascii";
    } else if (word == "element") {
      std::string count;
      if (!(ss >> element >> count) || count.empty() || count.size() > 19 || count.find_first_not_of("0123456789") != std::string::npos)
        return at + ": bad element line";
      close_element();
      element_count = std::stold(count);
      record = 0;
    } else if (word == "property") {
      std::string type, t2, t3, name;
      if (element.empty()) return at + ": a property before any element";
      if (!(ss >> type)) return at + ": bad property line";
      if (type == "list") {
        if (!(ss >> t2 >> t3 >> name) || !is_type(t2) || !is_type(t3)) return at + ": bad list property";
        if (element == "vertex") return at + ": list properties in the vertex element are not supported";
        record += ascii ? 2 : type_bytes(t2);  // at least the list's length
      } else if (!is_type(type) || !(ss >> name)) {
        return at + ": bad property line";
      } else {
        record += ascii ? 2 : type_bytes(type);  // ascii: a digit and a separator at least
      }
    } else {
      return at + ": unknown keyword '" + word.substr(0, 32) + "'";
    }
    if (ss >> word) return at + ": unexpected text after the line's fields";
  }
  return "no end_header line";
}

/// Empty when the PCD header is one PCL reads safely, else what is wrong. PCL 1.13 trusts the
/// header: a key given twice with different field counts (found by fuzz_pcd, confirmed with
/// valgrind) makes PCDReader::readBodyASCII write into memory readHeader freed. So: comments,
/// then each of VERSION, FIELDS, SIZE, TYPE, COUNT, WIDTH, HEIGHT, VIEWPOINT, POINTS at most
/// once (FIELDS, SIZE, TYPE, WIDTH, HEIGHT, POINTS required), as many SIZE/TYPE/COUNT entries
/// as FIELDS, sizes 1/2/4/8, types I/U/F (F of size 4 or 8), and a DATA line.
std::string pcd_header_problem(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::string line;
  std::size_t read = 0;
  int n = 0;
  std::map<std::string, std::vector<std::string>> keys;
  static const char* const kKnown[] = {"VERSION", "FIELDS", "SIZE", "TYPE", "COUNT", "WIDTH", "HEIGHT", "VIEWPOINT", "POINTS"};
  const auto is_count = [](const std::string& t, unsigned long long max) {
    if (t.empty() || t.size() > 12 || t.find_first_not_of("0123456789") != std::string::npos) return false;
    return std::stoull(t) <= max;
  };
  while (read < 65536 && std::getline(in, line)) {
    read += line.size() + 1;
    ++n;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    std::istringstream ss(line);
    std::string key;
    if (!(ss >> key) || key[0] == '#') continue;
    const std::string at = "header line " + std::to_string(n);
    if (key == "DATA") {
      std::string kind;
      ss >> kind;
      if (kind != "ascii" && kind != "binary" && kind != "binary_compressed") return at + ": unknown DATA kind '" + kind.substr(0, 32) + "'";
      for (const char* k : {"FIELDS", "SIZE", "TYPE", "WIDTH", "HEIGHT", "POINTS"})
        if (!keys.count(k)) return std::string("no ") + k + " line";
      const std::size_t fields = keys["FIELDS"].size();
      if (fields == 0 || fields > 1000) return "FIELDS names no field or too many";
      for (const char* k : {"SIZE", "TYPE", "COUNT"})
        if (keys.count(k) && keys[k].size() != fields) return std::string(k) + " has a different number of entries than FIELDS";
      for (std::size_t i = 0; i < fields; ++i) {
        const std::string& size = keys["SIZE"][i];
        const std::string& type = keys["TYPE"][i];
        if (size != "1" && size != "2" && size != "4" && size != "8") return "SIZE entries must be 1, 2, 4 or 8";
        if (type != "I" && type != "U" && type != "F") return "TYPE entries must be I, U or F";
        if (type == "F" && size != "4" && size != "8") return "a TYPE F field must have SIZE 4 or 8";
        if (keys.count("COUNT") && (!is_count(keys["COUNT"][i], 1000000) || keys["COUNT"][i] == "0")) return "COUNT entries must be 1 to 1e6";
      }
      for (const char* k : {"WIDTH", "HEIGHT", "POINTS"})
        if (keys[k].size() != 1 || !is_count(keys[k][0], 4000000000ull)) return std::string(k) + " must be one count";
      if (std::stoull(keys["WIDTH"][0]) * std::stoull(keys["HEIGHT"][0]) != std::stoull(keys["POINTS"][0]))
        return "POINTS is not WIDTH x HEIGHT";
      // the body must be able to hold what the header announces (PCL allocates it first)
      long double point_bytes = 0, values = 0;
      for (std::size_t i = 0; i < fields; ++i) {
        const long double count = keys.count("COUNT") ? std::stold(keys["COUNT"][i]) : 1.0L;
        point_bytes += count * std::stold(keys["SIZE"][i]);
        values += count;
      }
      const long double points = std::stold(keys["POINTS"][0]);
      const std::uintmax_t body = body_bytes(path, read);
      if (kind == "binary") return claim_problem("points", points, point_bytes, body);
      if (kind == "ascii") return claim_problem("points", points, 2 * values, body);  // a digit and a separator per value
      // binary_compressed: LZF turns at most 3 bytes into 264, so the body bounds the data
      return claim_problem("points", points, point_bytes / 88.0L, body);
    }
    bool known = false;
    for (const char* k : kKnown) known |= key == k;
    if (!known) return at + ": unknown keyword '" + key.substr(0, 32) + "'";
    if (keys.count(key)) return at + ": " + key + " given twice";
    std::vector<std::string>& values = keys[key];
    for (std::string v; ss >> v;) values.push_back(v);
  }
  return "no DATA line ends a PCD header: not a PCD file, or its header is truncated";
}

}  // namespace

ElevationMap load_point_cloud(const std::string& path, const PointCloudOptions& options, PointCloudInfo* info) {
  namespace fs = std::filesystem;
  const std::string what = "point cloud '" + path + "'";
  std::error_code ec;
  if (!fs::exists(path, ec)) throw IoError(what + ": no such file");
  if (fs::is_directory(path, ec)) throw IoError(what + ": is a directory, not a point cloud file");
  std::string ext = fs::path(path).extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  if (ext != ".pcd" && ext != ".ply")
    throw IoError(what + ": unknown point cloud format '" + ext + "' (expected .pcd or .ply)");
  const std::string format = ext == ".pcd" ? "PCD" : "PLY";
  if (fs::file_size(path, ec) == 0 && !ec) throw IoError(what + ": the file is empty");

  // The header first: PCL 1.13's PCDReader::read crashes on a "PCD" without fields (any text
  // file), so the fields and the point count are checked before the body is read.
  pcl::PCLPointCloud2 cloud;
  const pcl::PCLPointField* f[3] = {nullptr, nullptr, nullptr};
  const char* names[3] = {"x", "y", "z"};
  const auto find_fields = [&] {
    for (int k = 0; k < 3; ++k) f[k] = nullptr;
    for (const pcl::PCLPointField& field : cloud.fields)
      for (int k = 0; k < 3; ++k)
        if (field.name == names[k]) f[k] = &field;
    std::string missing;
    for (int k = 0; k < 3; ++k)
      if (!f[k]) missing += std::string(missing.empty() ? "" : ", ") + names[k];
    return missing;
  };
  const std::string unreadable = what + ": not a " + format + " file PCL can read";
  if (ext == ".pcd") {
    if (const std::string problem = pcd_header_problem(path); !problem.empty()) throw IoError(unreadable + " (" + problem + ")");
  }
  if (ext == ".ply") {
    // PCL 1.13's PLYReader aborts the process (assert) on some malformed headers, e.g. a list
    // property that a broken "element" line leaves inside the vertex element (found by
    // fuzz_ply); so the header's grammar is checked here first.
    if (const std::string problem = ply_header_problem(path); !problem.empty()) throw IoError(unreadable + " (" + problem + ")");
  }
  try {
    QuietPcl quiet;
    Eigen::Vector4f origin;
    Eigen::Quaternionf orientation;
    int version = 0, data_type = 0;
    unsigned int data_idx = 0;
    int rc = -1;
    if (ext == ".pcd") {
      pcl::PCDReader reader;
      rc = reader.readHeader(path, cloud, origin, orientation, version, data_type, data_idx);
    } else {
      pcl::PLYReader reader;
      rc = reader.readHeader(path, cloud, origin, orientation, version, data_type, data_idx);
    }
    if (rc < 0) throw IoError(unreadable + " (malformed or truncated?)");
    if (cloud.fields.empty()) throw IoError(unreadable + " (the header declares no fields)");
    if (const std::string missing = find_fields(); !missing.empty())
      throw IoError(what + ": the cloud has no " + missing + " field" + (missing.size() > 1 ? "s" : "") +
                    " (a point cloud needs x, y and z coordinates)");
    if (static_cast<std::size_t>(cloud.width) * cloud.height == 0) throw IoError(what + ": no points");
    if (ext == ".pcd" && data_type != 2) {
      // PCL sizes its buffer from the header: a header announcing more points than the file can
      // hold (every ascii value takes at least 2 bytes) is truncated or corrupt
      const std::uintmax_t file_size = fs::file_size(path, ec);
      const std::uintmax_t n = std::uintmax_t{cloud.width} * cloud.height;
      const std::uintmax_t need = data_type == 1 ? n * cloud.point_step : n * 2 * cloud.fields.size();
      if (!ec && (data_type == 1 ? data_idx + need : need) > file_size)
        throw IoError(unreadable + " (the header announces " + std::to_string(n) +
                      " points, more than the file holds: truncated?)");
    }
    if (ext == ".pcd" && data_type == 2) {
      // binary_compressed: PCL allocates whatever the size words say, so check them first
      std::uint32_t sizes[2] = {0, 0};  // compressed, uncompressed
      std::ifstream in(path, std::ios::binary);
      in.seekg(data_idx);
      in.read(reinterpret_cast<char*>(sizes), sizeof sizes);
      const std::uintmax_t file_size = fs::file_size(path, ec);
      const std::uintmax_t want = std::uintmax_t{cloud.width} * cloud.height * cloud.point_step;
      if (!in || ec || data_idx + sizeof sizes + std::uintmax_t{sizes[0]} > file_size)
        throw IoError(unreadable + " (the compressed data is truncated)");
      if (sizes[1] != want)
        throw IoError(unreadable + " (corrupt: the compressed block holds " + std::to_string(sizes[1]) +
                      " bytes, the header announces " + std::to_string(want) + ")");
    }
    cloud = pcl::PCLPointCloud2();
    if (ext == ".pcd") {
      pcl::PCDReader reader;
      rc = reader.read(path, cloud);
    } else {
      pcl::PLYReader reader;
      rc = reader.read(path, cloud);
    }
    if (rc < 0) throw IoError(unreadable + " (malformed or truncated?)");
  } catch (const pcl::PCLException& e) {
    throw IoError(unreadable + ": " + e.detailedMessage());
  } catch (const IoError&) {
    throw;
  } catch (const std::exception& e) {
    throw IoError(unreadable + ": " + e.what());
  }
  // the body must agree with the header
  if (const std::string missing = find_fields(); !missing.empty())
    throw IoError(what + ": the cloud has no " + missing + " field" + (missing.size() > 1 ? "s" : ""));
  const std::size_t n = static_cast<std::size_t>(cloud.width) * cloud.height;
  for (int k = 0; k < 3; ++k) {
    const std::size_t size = type_size(f[k]->datatype);
    if (size == 0)
      throw IoError(what + ": field " + names[k] + " has an unsupported type (" + std::to_string(f[k]->datatype) + ")");
    if (n > 0 && f[k]->offset + size > cloud.point_step)
      throw IoError(what + ": field " + names[k] + " lies outside the point record (corrupt header)");
  }
  if (n > 0 && (cloud.point_step == 0 || cloud.data.size() / cloud.point_step < n))
    throw IoError(what + ": holds less data than its header announces (truncated?)");

  std::vector<double> xyz;
  try {
    xyz.resize(3 * n);
  } catch (const std::bad_alloc&) {
    throw IoError(what + ": not enough memory for " + std::to_string(n) + " points");
  }
  const std::uint8_t* data = cloud.data.data();
  for (std::size_t i = 0; i < n; ++i) {
    const std::uint8_t* p = data + i * cloud.point_step;
    for (int k = 0; k < 3; ++k) xyz[3 * i + k] = read_value(p + f[k]->offset, f[k]->datatype);
  }
  // name the file: "point cloud: ..." -> "point cloud '<path>': ..."
  const auto named = [&](const IoError& e) {
    std::string msg = e.what();
    const std::string prefix = "point cloud";
    if (msg.rfind(prefix, 0) == 0) msg = what + msg.substr(prefix.size());
    return msg;
  };
  try {
    return elevation_from_points(xyz.data(), n, options, info);
  } catch (const PointCloudOptionError& e) {
    throw PointCloudOptionError(e.field(), named(e));
  } catch (const IoError& e) {
    throw IoError(named(e));
  }
}

}  // namespace trg::io

#else  // TRG_HAVE_PCL

#include "trg/pointcloud.hpp"

namespace trg::io {
ElevationMap load_point_cloud(const std::string& path, const PointCloudOptions&, PointCloudInfo*) {
  throw IoError("point cloud '" + path + "': trg was built without PCL, so it cannot read .pcd or .ply files");
}
}  // namespace trg::io

#endif  // TRG_HAVE_PCL
