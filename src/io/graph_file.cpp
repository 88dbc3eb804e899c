// Graph files: a versioned, checksummed binary image of a Graph with its parameters and map
// signature. Layout in docs/graph-file.md. Little-endian, fields written one by one (no struct
// dumps, so padding and compiler layout never reach the file). CRC-32 from zlib.
#include "trg/graph_file.hpp"

#include "trg/atomic_file.hpp"

#include <zlib.h>

#include <bit>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <type_traits>

#ifndef TRG_VERSION
#define TRG_VERSION "unknown"
#endif

namespace trg::io {

static_assert(std::endian::native == std::endian::little, "graph files are written little-endian");

namespace {

// 8-byte signature in the PNG manner: a high byte (catches 7-bit transfers), the name, CR LF
// (catches newline conversion), ^Z and LF.
constexpr char kMagic[8] = {'\x89', 'T', 'R', 'G', '\r', '\n', '\x1a', '\n'};
constexpr std::size_t kHeaderSize = 32;  // magic, version, header size, payload size, 2 CRCs

std::uint32_t crc32_of(const char* data, std::size_t n) {
  return static_cast<std::uint32_t>(crc32_z(0L, reinterpret_cast<const Bytef*>(data), n));
}

class Writer {
 public:
  template <class T>
  void put(T v) {
    static_assert(std::is_trivially_copyable_v<T>);
    char b[sizeof(T)];
    std::memcpy(b, &v, sizeof(T));
    out_.append(b, sizeof(T));
  }
  void put_string(const std::string& s) {
    put<std::uint32_t>(static_cast<std::uint32_t>(s.size()));
    out_.append(s);
  }
  std::string& bytes() { return out_; }

 private:
  std::string out_;
};

class Reader {
 public:
  Reader(const char* data, std::size_t size, const std::string& source) : p_(data), end_(data + size), source_(source) {}
  template <class T>
  T get() {
    need(sizeof(T));
    T v;
    std::memcpy(&v, p_, sizeof(T));
    p_ += sizeof(T);
    return v;
  }
  std::string get_string(std::size_t max_len) {
    const auto n = get<std::uint32_t>();
    if (n > max_len) fail("a string of " + std::to_string(n) + " bytes (at most " + std::to_string(max_len) + ")");
    need(n);
    std::string s(p_, n);
    p_ += n;
    return s;
  }
  /// Checks that `count` records of `record_bytes` each fit in what is left, before anything
  /// is allocated for them.
  std::size_t count(std::uint64_t count, std::size_t record_bytes, const char* what) {
    if (count > remaining() / record_bytes)
      fail(std::to_string(count) + " " + what + " declared, but the payload has room for only " +
           std::to_string(remaining() / record_bytes));
    return static_cast<std::size_t>(count);
  }
  std::size_t remaining() const { return static_cast<std::size_t>(end_ - p_); }
  [[noreturn]] void fail(const std::string& what) const {
    throw IoError("graph file '" + source_ + "': malformed contents: " + what);
  }

 private:
  void need(std::size_t n) {
    if (remaining() < n) fail("ends in the middle of a record");
  }
  const char* p_;
  const char* end_;
  const std::string& source_;
};

// Parameter records: name, type tag, 8-byte value. By name, so that a file stays readable when
// parameters are added or removed (missing ones keep their defaults, with a warning).
enum ParamType : std::uint8_t { kDouble = 0, kInt = 1, kUnsigned = 2, kBool = 3 };

void put_params(Writer& w, const Params& params) {
  std::uint32_t n = 0;
  for_each_param(params, [&](const char*, const auto&) { ++n; });
  w.put(n);
  for_each_param(params, [&](const char* name, const auto& v) {
    using T = std::decay_t<decltype(v)>;
    w.put_string(name);
    if constexpr (std::is_same_v<T, bool>) {
      w.put<std::uint8_t>(kBool);
      w.put<std::uint64_t>(v ? 1 : 0);
    } else if constexpr (std::is_floating_point_v<T>) {
      w.put<std::uint8_t>(kDouble);
      w.put<double>(v);
    } else if constexpr (std::is_unsigned_v<T>) {
      w.put<std::uint8_t>(kUnsigned);
      w.put<std::uint64_t>(v);
    } else {
      w.put<std::uint8_t>(kInt);
      w.put<std::int64_t>(v);
    }
  });
}

Params get_params(Reader& r, std::vector<std::string>& warnings) {
  const std::size_t n = r.count(r.get<std::uint32_t>(), 4 + 1 + 8, "parameters");
  struct Raw {
    std::uint8_t type;
    std::uint64_t bits;
  };
  std::map<std::string, Raw> raw;
  for (std::size_t i = 0; i < n; ++i) {
    std::string name = r.get_string(64);
    const auto type = r.get<std::uint8_t>();
    const auto bits = r.get<std::uint64_t>();
    if (type > kBool) r.fail("parameter '" + name + "' has unknown type tag " + std::to_string(type));
    raw[name] = {type, bits};
  }
  Params p;
  for_each_param(p, [&](const char* name, auto& field) {
    using T = std::decay_t<decltype(field)>;
    const auto it = raw.find(name);
    if (it == raw.end()) {
      warnings.push_back(std::string("the file does not record parameter ") + name + "; using the default");
      return;
    }
    const Raw v = it->second;
    raw.erase(it);
    if constexpr (std::is_same_v<T, bool>) {
      if (v.type != kBool || v.bits > 1) r.fail(std::string("parameter ") + name + " is not a boolean");
      field = v.bits == 1;
    } else if constexpr (std::is_floating_point_v<T>) {
      if (v.type != kDouble) r.fail(std::string("parameter ") + name + " is not a number");
      field = std::bit_cast<double>(v.bits);
    } else if constexpr (std::is_unsigned_v<T>) {
      if (v.type != kUnsigned) r.fail(std::string("parameter ") + name + " is not an unsigned integer");
      field = static_cast<T>(v.bits);
    } else {
      const auto x = std::bit_cast<std::int64_t>(v.bits);
      if (v.type != kInt || x < std::numeric_limits<T>::min() || x > std::numeric_limits<T>::max())
        r.fail(std::string("parameter ") + name + " is not an integer in range");
      field = static_cast<T>(x);
    }
  });
  for (const auto& kv : raw) warnings.push_back("the file records parameter '" + kv.first + "', unknown to this build; ignored");
  try {
    p.validate();
  } catch (const ParamError& e) {
    r.fail(std::string("recorded parameters are out of range: ") + e.what());
  }
  return p;
}

constexpr std::size_t kNodeBytes = 3 * 8 + 1 + 4 + 4;
constexpr std::size_t kEdgeBytes = 4 + 4 + 8 + 8 + 1;

}  // namespace

MapSignature MapSignature::of(const ElevationMap& map) {
  MapSignature s;
  s.rows = map.rows();
  s.cols = map.cols();
  s.resolution = map.resolution();
  s.x_min = map.x_min();
  s.y_max = map.y_max();
  s.known_cells = static_cast<std::int64_t>(map.known_count());
  const auto& h = map.heights();
  s.heights_crc32 = crc32_of(reinterpret_cast<const char*>(h.data()), h.size() * sizeof(float));
  return s;
}

std::string map_mismatch(const MapSignature& saved, const ElevationMap& map) {
  const MapSignature now = MapSignature::of(map);
  if (now == saved) return {};
  if (now.rows != saved.rows || now.cols != saved.cols || now.resolution != saved.resolution)
    return "the graph was built on a " + std::to_string(saved.cols) + " x " + std::to_string(saved.rows) + " map at " +
           std::to_string(saved.resolution) + " m, this map is " + std::to_string(now.cols) + " x " +
           std::to_string(now.rows) + " at " + std::to_string(now.resolution) + " m";
  if (now.x_min != saved.x_min || now.y_max != saved.y_max) return "the graph was built on a map placed elsewhere (origin differs)";
  return "the graph was built on a map with the same grid but different heights (checksum differs)";
}

std::string describe(const MapSignature& s) {
  char buf[256];
  std::snprintf(buf, sizeof buf, "%d x %d cells at %g m from (%g, %g), %lld known, heights CRC-32 %08x", s.cols, s.rows,
                s.resolution, s.x_min, s.y_max, static_cast<long long>(s.known_cells), s.heights_crc32);
  return buf;
}

MapFit fit_graph_to_map(GraphFile& file, const ElevationMap& map, bool allow_mismatch, const std::string& source) {
  MapFit fit;
  fit.mismatch = map_mismatch(file.map, map);
  if (fit.mismatch.empty()) return fit;
  fit.same_map = false;
  if (!allow_mismatch)
    throw MapMismatchError("graph file '" + source + "' was built on another map (" + describe(file.map) +
                           "), not on this one (" + describe(MapSignature::of(map)) + "): " + fit.mismatch);
  fit.recheck = recheck_graph(file.graph, map, file.params);
  return fit;
}

void save_graph(const std::string& path, const Graph& graph, const Params& params, const ElevationMap& map) {
  Writer w;
  w.put_string(std::string("trg ") + TRG_VERSION);
  put_params(w, params);
  const MapSignature s = MapSignature::of(map);
  w.put<std::int32_t>(s.rows);
  w.put<std::int32_t>(s.cols);
  w.put<double>(s.resolution);
  w.put<double>(s.x_min);
  w.put<double>(s.y_max);
  w.put<std::int64_t>(s.known_cells);
  w.put<std::uint32_t>(s.heights_crc32);

  const GraphData d = graph.data();
  w.put<double>(d.index_x_min);
  w.put<double>(d.index_y_min);
  w.put<double>(d.bucket_size);
  w.put<std::int32_t>(d.bucket_cols);
  w.put<std::int32_t>(d.bucket_rows);
  w.put<std::uint64_t>(d.nodes.size());
  w.put<std::uint64_t>(d.edges.size());
  w.put<std::uint64_t>(d.free_edges.size());
  w.bytes().reserve(w.bytes().size() + d.nodes.size() * kNodeBytes + d.edges.size() * (kEdgeBytes + 8) + 4 * d.free_edges.size());
  for (const Node& n : d.nodes) {
    w.put<double>(n.p.x);
    w.put<double>(n.p.y);
    w.put<double>(n.p.z);
    w.put<std::uint8_t>(static_cast<std::uint8_t>(n.state));
    w.put<std::int32_t>(n.first_half);
    w.put<std::int32_t>(n.degree);
  }
  for (const Edge& e : d.edges) {
    w.put<std::int32_t>(e.a);
    w.put<std::int32_t>(e.b);
    w.put<double>(e.d);
    w.put<double>(e.w);
    w.put<std::uint8_t>(e.alive ? 1 : 0);
  }
  for (int h : d.next_half) w.put<std::int32_t>(h);
  for (int e : d.free_edges) w.put<std::int32_t>(e);

  const std::string& payload = w.bytes();
  Writer head;
  head.bytes().append(kMagic, sizeof kMagic);
  head.put<std::uint32_t>(kGraphFileVersion);
  head.put<std::uint32_t>(kHeaderSize);
  head.put<std::uint64_t>(payload.size());
  head.put<std::uint32_t>(crc32_of(payload.data(), payload.size()));
  head.put<std::uint32_t>(crc32_of(head.bytes().data(), head.bytes().size()));

  // through AtomicFile: a new temporary (O_EXCL) next to the target, fsynced, renamed over it
  AtomicFile out(path);
  out.write(head.bytes());
  out.write(payload);
  out.commit();
}

GraphFile parse_graph(const std::string& bytes, const std::string& source) {
  const auto fail = [&](const std::string& what) -> IoError { return IoError("graph file '" + source + "': " + what); };
  if (bytes.empty()) throw fail("the file is empty");
  if (bytes.size() < sizeof kMagic || std::memcmp(bytes.data(), kMagic, sizeof kMagic) != 0)
    throw fail("not a trg graph file (it does not start with the trg graph signature)");
  if (bytes.size() < kHeaderSize) throw fail("truncated: the file ends inside its header");
  Reader hr(bytes.data() + sizeof kMagic, kHeaderSize - sizeof kMagic, source);
  const auto version = hr.get<std::uint32_t>();
  const auto header_size = hr.get<std::uint32_t>();
  const auto payload_size = hr.get<std::uint64_t>();
  const auto payload_crc = hr.get<std::uint32_t>();
  const auto header_crc = hr.get<std::uint32_t>();
  if (crc32_of(bytes.data(), kHeaderSize - 4) != header_crc) {
    // A newer format may lay its header out differently; say so rather than "corrupt" when the
    // version field says newer.
    if (version > kGraphFileVersion && version < 1000)
      throw fail("written by a newer trg (format version " + std::to_string(version) + "; this build reads up to " +
                 std::to_string(kGraphFileVersion) + ")");
    throw fail("corrupt header (checksum mismatch)");
  }
  if (version > kGraphFileVersion)
    throw fail("written by a newer trg (format version " + std::to_string(version) + "; this build reads up to " +
               std::to_string(kGraphFileVersion) + "): update trg or rebuild the graph");
  if (version == 0 || header_size != kHeaderSize) throw fail("unsupported header (version 0 or bad header size)");
  const std::size_t have = bytes.size() - kHeaderSize;
  if (payload_size > have)
    throw fail("truncated: the header announces " + std::to_string(payload_size) + " payload bytes, the file holds " +
               std::to_string(have));
  if (payload_size < have)
    throw fail(std::to_string(have - payload_size) + " unexpected bytes after the end of the graph");
  const char* payload = bytes.data() + kHeaderSize;
  if (crc32_of(payload, have) != payload_crc)
    throw fail("corrupt: the contents do not match their checksum (the file was changed or damaged after it was written)");

  Reader r(payload, have, source);
  GraphFile f;
  f.version = version;
  f.writer = r.get_string(256);
  f.params = get_params(r, f.warnings);
  f.map.rows = r.get<std::int32_t>();
  f.map.cols = r.get<std::int32_t>();
  f.map.resolution = r.get<double>();
  f.map.x_min = r.get<double>();
  f.map.y_max = r.get<double>();
  f.map.known_cells = r.get<std::int64_t>();
  f.map.heights_crc32 = r.get<std::uint32_t>();
  if (f.map.rows <= 0 || f.map.cols <= 0 || !(f.map.resolution > 0.0) || !std::isfinite(f.map.resolution) ||
      !std::isfinite(f.map.x_min) || !std::isfinite(f.map.y_max))
    r.fail("the recorded map size, resolution or origin is not valid");

  GraphData d;
  d.index_x_min = r.get<double>();
  d.index_y_min = r.get<double>();
  d.bucket_size = r.get<double>();
  d.bucket_cols = r.get<std::int32_t>();
  d.bucket_rows = r.get<std::int32_t>();
  const auto n_nodes = r.get<std::uint64_t>();
  const auto n_edges = r.get<std::uint64_t>();
  const auto n_free = r.get<std::uint64_t>();
  d.nodes.resize(r.count(n_nodes, kNodeBytes, "nodes"));
  for (Node& n : d.nodes) {
    n.p.x = r.get<double>();
    n.p.y = r.get<double>();
    n.p.z = r.get<double>();
    n.state = static_cast<NodeState>(r.get<std::uint8_t>());
    n.first_half = r.get<std::int32_t>();
    n.degree = r.get<std::int32_t>();
  }
  d.edges.resize(r.count(n_edges, kEdgeBytes + 8, "edges"));
  for (Edge& e : d.edges) {
    e.a = r.get<std::int32_t>();
    e.b = r.get<std::int32_t>();
    e.d = r.get<double>();
    e.w = r.get<double>();
    const auto alive = r.get<std::uint8_t>();
    if (alive > 1) r.fail("an edge's alive flag is neither 0 nor 1");
    e.alive = alive == 1;
  }
  d.next_half.resize(2 * d.edges.size());
  for (int& h : d.next_half) h = r.get<std::int32_t>();
  d.free_edges.resize(r.count(n_free, 4, "free edge slots"));
  for (int& e : d.free_edges) e = r.get<std::int32_t>();
  if (r.remaining() != 0) r.fail(std::to_string(r.remaining()) + " bytes left over after the graph");
  try {
    f.graph = Graph::from_data(std::move(d));
  } catch (const std::invalid_argument& e) {
    r.fail(e.what());
  }
  return f;
}

GraphFile load_graph(const std::string& path) {
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec)) throw IoError("graph file '" + path + "': is a directory");
  std::ifstream in(path, std::ios::binary | std::ios::ate);
  if (!in) throw IoError("graph file '" + path + "': cannot open (does it exist and is it readable?)");
  const std::streamoff size = in.tellg();
  if (size < 0) throw IoError("graph file '" + path + "': cannot tell its size");
  std::string bytes(static_cast<std::size_t>(size), '\0');
  in.seekg(0);
  if (!in.read(bytes.data(), size)) throw IoError("graph file '" + path + "': read error");
  return parse_graph(bytes, path);
}

}  // namespace trg::io
