// Graph files: a versioned, checksummed binary image of a Graph with its parameters and map
// signature. Layout in docs/graph-file.md. Little-endian, fields written one by one (no struct
// dumps, so padding and compiler layout never reach the file). CRC-32 from zlib.
//
// Speed at scale (a 400 m graph is ~200 MB): nothing is parsed field by field through a
// general reader. The arrays are encoded and decoded a chunk of records at a time with fixed
// offsets, the half-edge links (laid out in memory as in the file) are copied straight, and
// the file is read once, in chunks, by pread: each chunk is added to the payload's CRC-32 as it
// arrives and decoded while it is in the cache. Errors found in the payload before the CRC is
// known wait for it: a file whose checksum does not match is reported as corrupt, not by the
// first inconsistency its damage made. No graph is made until the CRC matched.
//
// Saving encodes the payload twice, a chunk at a time: once for its CRC-32 (the header, written
// first, holds it) and once into the file, so no copy of the whole payload is ever held.
#include "trg/graph_file.hpp"

#include "trg/atomic_file.hpp"

#include <fcntl.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <unistd.h>
#include <zlib.h>

#include <algorithm>
#include <bit>
#include <cerrno>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <limits>
#include <map>
#include <type_traits>

#ifndef TRG_VERSION
#define TRG_VERSION "unknown"
#endif

namespace trg::io {

static_assert(std::endian::native == std::endian::little, "graph files are written little-endian");
static_assert(sizeof(int) == 4, "node and edge indices are stored as 32-bit integers");

namespace {

// 8-byte signature in the PNG manner: a high byte (catches 7-bit transfers), the name, CR LF
// (catches newline conversion), ^Z and LF.
constexpr char kMagic[8] = {'\x89', 'T', 'R', 'G', '\r', '\n', '\x1a', '\n'};
constexpr std::size_t kHeaderSize = 32;  // magic, version, header size, payload size, 2 CRCs
constexpr std::size_t kNodeBytes = 3 * 8 + 1 + 4 + 4;
constexpr std::size_t kEdgeBytes = 4 + 4 + 8 + 8 + 1;
constexpr std::size_t kChunk = std::size_t{1} << 20;  // bytes encoded, read or checked at a time

std::uint32_t crc32_update(std::uint32_t crc, const char* data, std::size_t n) {
  return static_cast<std::uint32_t>(crc32_z(crc, reinterpret_cast<const Bytef*>(data), n));
}
std::uint32_t crc32_of(const char* data, std::size_t n) { return crc32_update(0, data, n); }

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

// ---- records --------------------------------------------------------------------------------

template <class T>
void put_at(char* o, T v) {
  std::memcpy(o, &v, sizeof(T));
}
template <class T>
T get_at(const char* p) {
  T v;
  std::memcpy(&v, p, sizeof(T));
  return v;
}

void encode_node(const Node& n, char* o) {
  put_at<double>(o, n.p.x);
  put_at<double>(o + 8, n.p.y);
  put_at<double>(o + 16, n.p.z);
  o[24] = static_cast<char>(static_cast<std::uint8_t>(n.state));
  put_at<std::int32_t>(o + 25, n.first_half);
  put_at<std::int32_t>(o + 29, n.degree);
}

void decode_node(const char* p, Node& n) {
  n.p.x = get_at<double>(p);
  n.p.y = get_at<double>(p + 8);
  n.p.z = get_at<double>(p + 16);
  n.state = static_cast<NodeState>(static_cast<std::uint8_t>(p[24]));  // Graph::from_data checks it
  n.first_half = get_at<std::int32_t>(p + 25);
  n.degree = get_at<std::int32_t>(p + 29);
}

void encode_edge(const Edge& e, char* o) {
  put_at<std::int32_t>(o, e.a);
  put_at<std::int32_t>(o + 4, e.b);
  put_at<double>(o + 8, e.d);
  put_at<double>(o + 16, e.w);
  o[24] = e.alive ? 1 : 0;
}

/// False when the alive flag is neither 0 nor 1.
bool decode_edge(const char* p, Edge& e) {
  e.a = get_at<std::int32_t>(p);
  e.b = get_at<std::int32_t>(p + 4);
  e.d = get_at<double>(p + 8);
  e.w = get_at<double>(p + 16);
  const auto alive = static_cast<std::uint8_t>(p[24]);
  e.alive = alive == 1;
  return alive <= 1;
}

/// Sizes a vector for n elements. Large ones are first reserved and marked for transparent huge
/// pages (a hint; where the kernel ignores it nothing changes): touching hundreds of MB of new
/// memory a 4 KB page at a time costs more than reading the file on some machines (1.4 s for
/// 250 MB on the project's VM, against 0.1 s with 2 MB pages).
template <class T>
void size_array(std::vector<T>& v, std::size_t n) {
  v.reserve(n);
#ifdef MADV_HUGEPAGE
  const std::size_t bytes = n * sizeof(T);
  if (bytes >= (std::size_t{16} << 20)) {
    constexpr std::uintptr_t huge = std::uintptr_t{2} << 20;
    const auto begin = reinterpret_cast<std::uintptr_t>(v.data());
    const std::uintptr_t b = (begin + huge - 1) & ~(huge - 1), e = (begin + bytes) & ~(huge - 1);
    if (e > b) ::madvise(reinterpret_cast<void*>(b), e - b, MADV_HUGEPAGE);
  }
#endif
  v.resize(n);
}

// ---- reading ----------------------------------------------------------------------------------

/// The payload of a graph file, handed out in order: from memory (parse_graph), or read from a
/// file in chunks with pread (load_graph). Reading a file, every chunk is added to a running
/// CRC-32 as it arrives, so the file is read once; crc() is the payload's CRC once all of it
/// was taken.
class Reader {
 public:
  /// `size` payload bytes at `data`.
  Reader(const char* data, std::size_t size, const std::string& source) : mem_(data), size_(size), source_(source) {}
  /// `size` payload bytes from `fd` at `offset`; progress(fraction of the payload read).
  Reader(int fd, std::uint64_t offset, std::uint64_t size, const std::string& source, const FileProgress& progress,
         double progress_share)
      : size_(size), source_(source), fd_(fd), offset_(offset), progress_(&progress), share_(progress_share),
        buf_(static_cast<std::size_t>(std::min<std::uint64_t>(size, kChunk))) {}

  template <class T>
  T get() {
    return get_at<T>(take(sizeof(T)));
  }
  std::string get_string(std::size_t max_len) {
    const auto n = get<std::uint32_t>();
    if (n > max_len) fail("a string of " + std::to_string(n) + " bytes (at most " + std::to_string(max_len) + ")");
    const char* p = take(n);
    return std::string(p, n);
  }
  /// Checks that `count` records of `record_bytes` each fit in what is left, before anything
  /// is allocated for them.
  std::size_t count(std::uint64_t count, std::size_t record_bytes, const char* what) {
    if (count > remaining() / record_bytes)
      fail(std::to_string(count) + " " + what + " declared, but the payload has room for only " +
           std::to_string(remaining() / record_bytes));
    return static_cast<std::size_t>(count);
  }
  std::uint64_t remaining() const { return size_ - taken_; }

  /// Calls f(first_record, k) for the next n records of `record_bytes`, k at a time.
  template <class F>
  void records(std::size_t n, std::size_t record_bytes, F&& f) {
    std::size_t done = 0;
    while (done < n) {
      const std::size_t k = std::min(n - done, std::max<std::size_t>(1, ready(kChunk) / record_bytes));
      f(take(k * record_bytes), done, k);
      done += k;
    }
  }
  /// Copies the next n bytes to dst (arrays laid out in memory as in the file).
  void copy_to(char* dst, std::size_t n) {
    if (n == 0) return;  // an empty array: dst may be null (memcpy's arguments must not be)
    if (remaining() < n) fail("ends in the middle of a record");
    if (mem_ != nullptr) {
      std::memcpy(dst, mem_ + taken_, n);
      taken_ += n;
      return;
    }
    const std::size_t buffered = std::min(n, end_ - pos_);
    std::memcpy(dst, buf_.data() + pos_, buffered);
    pos_ += buffered;
    taken_ += buffered;
    for (std::size_t done = buffered; done < n;) {  // the rest straight from the file
      const std::size_t k = std::min(n - done, 16 * kChunk);
      read_file(dst + done, k);
      done += k;
      taken_ += k;
    }
  }
  /// Reads what is left (so that crc() covers the whole payload).
  void drain() {
    while (remaining() > 0) take(static_cast<std::size_t>(std::min<std::uint64_t>(remaining(), ready(kChunk))));
  }
  /// CRC-32 of the bytes read from the file so far.
  std::uint32_t crc() const { return crc_; }

  [[noreturn]] void fail(const std::string& what) const {
    throw IoError("graph file '" + source_ + "': malformed contents: " + what);
  }

 private:
  /// The next n bytes (n <= kChunk), contiguous.
  const char* take(std::size_t n) {
    if (remaining() < n) fail("ends in the middle of a record");
    const char* p = nullptr;
    if (mem_ != nullptr) {
      p = mem_ + taken_;
    } else {
      if (end_ - pos_ < n) ready(n);
      p = buf_.data() + pos_;
      pos_ += n;
    }
    taken_ += n;
    return p;
  }
  /// Makes at least min(want, remaining()) bytes (want <= kChunk) available at once; returns how
  /// many are.
  std::size_t ready(std::size_t want) {
    if (mem_ != nullptr) return static_cast<std::size_t>(std::min<std::uint64_t>(remaining(), kChunk));
    const std::size_t have = end_ - pos_;
    if (have >= want || have >= remaining()) return have;
    std::memmove(buf_.data(), buf_.data() + pos_, have);
    pos_ = 0;
    end_ = have;
    const auto more = static_cast<std::size_t>(std::min<std::uint64_t>(buf_.size() - have, remaining() - have));
    read_file(buf_.data() + end_, more);
    end_ += more;
    return end_;
  }
  /// Reads exactly n bytes of the payload from the file, adds them to the CRC.
  void read_file(char* dst, std::size_t n) {
    for (std::size_t got = 0; got < n;) {
      const ssize_t r = ::pread(fd_, dst + got, n - got, static_cast<off_t>(offset_ + read_));
      if (r < 0 && errno == EINTR) continue;
      if (r < 0) throw IoError("graph file '" + source_ + "': read error: " + std::strerror(errno));
      if (r == 0) throw IoError("graph file '" + source_ + "': truncated: the file got shorter while it was being read");
      got += static_cast<std::size_t>(r);
      read_ += static_cast<std::uint64_t>(r);
    }
    crc_ = crc32_update(crc_, dst, n);
    if (*progress_) (*progress_)(share_ * static_cast<double>(read_) / static_cast<double>(size_));
  }

  const char* mem_ = nullptr;
  std::uint64_t size_ = 0, taken_ = 0;
  const std::string& source_;
  // reading a file
  int fd_ = -1;
  std::uint64_t offset_ = 0, read_ = 0;
  const FileProgress* progress_ = nullptr;
  double share_ = 1.0;
  std::vector<char> buf_;
  std::size_t pos_ = 0, end_ = 0;
  std::uint32_t crc_ = 0;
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

// ---- the payload ------------------------------------------------------------------------------

/// What the payload holds besides the arrays, encoded.
std::string encode_prefix(const GraphData& d, const std::vector<Node>& nodes, const std::vector<Edge>& edges,
                          std::size_t free_slots, const Params& params, const ElevationMap& map,
                          std::uint64_t zones_signature, bool with_avoid) {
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
  // version 2: the zones' signature, and whether the edges' avoid factors follow the arrays
  w.put<std::uint64_t>(zones_signature);
  w.put<std::uint8_t>(with_avoid ? 1 : 0);
  w.put<double>(d.index_x_min);
  w.put<double>(d.index_y_min);
  w.put<double>(d.bucket_size);
  w.put<std::int32_t>(d.bucket_cols);
  w.put<std::int32_t>(d.bucket_rows);
  w.put<std::uint64_t>(nodes.size());
  w.put<std::uint64_t>(edges.size());
  w.put<std::uint64_t>(free_slots);
  return std::move(w.bytes());
}

/// Hands the payload's arrays to sink(bytes, n) in file order, a chunk at a time; `buf` is the
/// scratch space the records are encoded in.
template <class Sink>
void emit_arrays(const std::vector<Node>& nodes, const std::vector<Edge>& edges, const std::vector<int>& next_half,
                 const std::vector<int>& free_edges, const std::vector<float>& avoid, std::vector<char>& buf, Sink&& sink) {
  buf.resize(std::min(kChunk, std::max(nodes.size() * kNodeBytes, edges.size() * kEdgeBytes)));
  const std::size_t node_batch = kChunk / kNodeBytes, edge_batch = kChunk / kEdgeBytes;
  for (std::size_t i = 0; i < nodes.size(); i += node_batch) {
    const std::size_t k = std::min(node_batch, nodes.size() - i);
    for (std::size_t j = 0; j < k; ++j) encode_node(nodes[i + j], buf.data() + j * kNodeBytes);
    sink(buf.data(), k * kNodeBytes);
  }
  for (std::size_t i = 0; i < edges.size(); i += edge_batch) {
    const std::size_t k = std::min(edge_batch, edges.size() - i);
    for (std::size_t j = 0; j < k; ++j) encode_edge(edges[i + j], buf.data() + j * kEdgeBytes);
    sink(buf.data(), k * kEdgeBytes);
  }
  // i32 arrays: in memory as in the file (little-endian, 4 bytes)
  for (const std::vector<int>* a : {&next_half, &free_edges}) {
    const char* p = reinterpret_cast<const char*>(a->data());
    const std::size_t n = a->size() * sizeof(int);
    for (std::size_t off = 0; off < n; off += 4 * kChunk) sink(p + off, std::min(4 * kChunk, n - off));
  }
  // version 2, when any edge has one: the avoid factors, f32 per edge (IEEE, little-endian)
  const char* p = reinterpret_cast<const char*>(avoid.data());
  const std::size_t n = avoid.size() * sizeof(float);
  for (std::size_t off = 0; off < n; off += 4 * kChunk) sink(p + off, std::min(4 * kChunk, n - off));
}

/// A file's header, checked.
struct Header {
  std::uint32_t version = 0;
  std::uint64_t payload_size = 0;
  std::uint32_t payload_crc = 0;
};

/// Checks the first min(file_size, 32) bytes of a file of `file_size` bytes and that the file
/// holds exactly the payload the header announces.
Header check_header(const char* bytes, std::uint64_t file_size, const std::string& source) {
  const auto fail = [&](const std::string& what) -> IoError { return IoError("graph file '" + source + "': " + what); };
  if (file_size == 0) throw fail("the file is empty");
  if (file_size < sizeof kMagic || std::memcmp(bytes, kMagic, sizeof kMagic) != 0)
    throw fail("not a trg graph file (it does not start with the trg graph signature)");
  if (file_size < kHeaderSize) throw fail("truncated: the file ends inside its header");
  Header h;
  h.version = get_at<std::uint32_t>(bytes + 8);
  const auto header_size = get_at<std::uint32_t>(bytes + 12);
  h.payload_size = get_at<std::uint64_t>(bytes + 16);
  h.payload_crc = get_at<std::uint32_t>(bytes + 24);
  const auto header_crc = get_at<std::uint32_t>(bytes + 28);
  if (crc32_of(bytes, kHeaderSize - 4) != header_crc) {
    // A newer format may lay its header out differently; say so rather than "corrupt" when the
    // version field says newer.
    if (h.version > kGraphFileVersion && h.version < 1000)
      throw fail("written by a newer trg (format version " + std::to_string(h.version) + "; this build reads up to " +
                 std::to_string(kGraphFileVersion) + ")");
    throw fail("corrupt header (checksum mismatch)");
  }
  if (h.version > kGraphFileVersion)
    throw fail("written by a newer trg (format version " + std::to_string(h.version) + "; this build reads up to " +
               std::to_string(kGraphFileVersion) + "): update trg or rebuild the graph");
  if (h.version == 0 || header_size != kHeaderSize) throw fail("unsupported header (version 0 or bad header size)");
  const std::uint64_t have = file_size - kHeaderSize;
  if (h.payload_size > have)
    throw fail("truncated: the header announces " + std::to_string(h.payload_size) + " payload bytes, the file holds " +
               std::to_string(have));
  if (h.payload_size < have) throw fail(std::to_string(have - h.payload_size) + " unexpected bytes after the end of the graph");
  return h;
}

IoError corrupt(const std::string& source) {
  return IoError("graph file '" + source +
                 "': corrupt: the contents do not match their checksum (the file was changed or damaged after it was written)");
}

/// Decodes the payload into `f` (all but the graph) and `d`.
void decode_payload(Reader& r, GraphFile& f, GraphData& d) {
  f.writer = r.get_string(256);
  f.params = get_params(r, f.warnings);
  f.map.rows = r.get<std::int32_t>();
  f.map.cols = r.get<std::int32_t>();
  f.map.resolution = r.get<double>();
  f.map.x_min = r.get<double>();
  f.map.y_max = r.get<double>();
  f.map.known_cells = r.get<std::int64_t>();
  f.map.heights_crc32 = r.get<std::uint32_t>();
  bool with_avoid = false;
  if (f.version >= 2) {
    f.zones = r.get<std::uint64_t>();
    const auto flag = r.get<std::uint8_t>();
    if (flag > 1) r.fail("the avoid flag is neither 0 nor 1");
    with_avoid = flag == 1;
  }
  if (f.map.rows <= 0 || f.map.cols <= 0 || !(f.map.resolution > 0.0) || !std::isfinite(f.map.resolution) ||
      !std::isfinite(f.map.x_min) || !std::isfinite(f.map.y_max))
    r.fail("the recorded map size, resolution or origin is not valid");

  d.index_x_min = r.get<double>();
  d.index_y_min = r.get<double>();
  d.bucket_size = r.get<double>();
  d.bucket_cols = r.get<std::int32_t>();
  d.bucket_rows = r.get<std::int32_t>();
  const auto n_nodes = r.get<std::uint64_t>();
  const auto n_edges = r.get<std::uint64_t>();
  const auto n_free = r.get<std::uint64_t>();
  // every count is checked against what the payload can hold before anything is allocated
  size_array(d.nodes, r.count(n_nodes, kNodeBytes, "nodes"));
  r.records(d.nodes.size(), kNodeBytes, [&](const char* p, std::size_t first, std::size_t k) {
    Node* out = d.nodes.data() + first;
    for (std::size_t j = 0; j < k; ++j) decode_node(p + j * kNodeBytes, out[j]);
  });
  size_array(d.edges, r.count(n_edges, kEdgeBytes + 8, "edges"));
  r.records(d.edges.size(), kEdgeBytes, [&](const char* p, std::size_t first, std::size_t k) {
    Edge* out = d.edges.data() + first;
    bool ok = true;
    for (std::size_t j = 0; j < k; ++j) ok &= decode_edge(p + j * kEdgeBytes, out[j]);
    if (!ok) r.fail("an edge's alive flag is neither 0 nor 1");
  });
  size_array(d.next_half, 2 * d.edges.size());
  r.copy_to(reinterpret_cast<char*>(d.next_half.data()), d.next_half.size() * sizeof(int));
  size_array(d.free_edges, r.count(n_free, 4, "free edge slots"));
  r.copy_to(reinterpret_cast<char*>(d.free_edges.data()), d.free_edges.size() * sizeof(int));
  if (with_avoid) {
    std::vector<float> avoid;
    size_array(avoid, r.count(d.edges.size(), 4, "avoid factors"));
    r.copy_to(reinterpret_cast<char*>(avoid.data()), avoid.size() * sizeof(float));
    for (std::size_t e = 0; e < avoid.size(); ++e) {
      if (!(avoid[e] >= 0.0f && avoid[e] <= 1e6f)) r.fail("edge " + std::to_string(e) + "'s avoid factor is not in [0, 1e6]");
      d.edges[e].avoid = avoid[e];
    }
  }
  if (r.remaining() != 0) r.fail(std::to_string(r.remaining()) + " bytes left over after the graph");
}

/// The graph from checked arrays (Graph::from_data checks every index and link).
Graph make_graph(GraphData&& d, const Reader& r) {
  try {
    return Graph::from_data(std::move(d));
  } catch (const std::invalid_argument& e) {
    r.fail(e.what());
  }
}

/// Closes a file descriptor on every way out.
struct Fd {
  int fd = -1;
  ~Fd() {
    if (fd >= 0) ::close(fd);
  }
};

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

MapFit fit_graph_to_map(GraphFile& file, const ElevationMap& map, bool allow_mismatch, const std::string& source,
                        const ZoneMask* zones) {
  MapFit fit;
  fit.mismatch = map_mismatch(file.map, map);
  const std::uint64_t want = zones ? zones->signature() : 0;
  if (fit.mismatch.empty() && file.zones == want) return fit;
  fit.same_map = false;
  if (!allow_mismatch) {
    if (!fit.mismatch.empty())
      throw MapMismatchError("graph file '" + source + "' was built on another map (" + describe(file.map) +
                             "), not on this one (" + describe(MapSignature::of(map)) + "): " + fit.mismatch);
    throw MapMismatchError("graph file '" + source + "' was built " + describe_zones(file.zones) + ", not " +
                           describe_zones(want) + " as given now: build it again with these zones, or re-check it "
                           "(--allow-map-mismatch)");
  }
  if (fit.mismatch.empty()) fit.mismatch = "built " + describe_zones(file.zones) + ", used " + describe_zones(want);
  fit.recheck = recheck_graph(file.graph, map, file.params, zones);
  file.zones = want;
  return fit;
}

std::string describe_zones(std::uint64_t signature) {
  if (signature == 0) return "without zones";
  char buf[64];
  std::snprintf(buf, sizeof buf, "with zones of signature %016llx", static_cast<unsigned long long>(signature));
  return buf;
}

void save_graph(const std::string& path, const Graph& graph, const Params& params, const ElevationMap& map,
                const FileProgress& progress, std::uint64_t zones_signature) {
  // the arrays are read in place (no copy of the graph) and encoded once: the header's payload
  // checksum is known only after the payload, so the header is written again at the end
  const GraphData index = graph.index_layout();
  const std::vector<Node>& nodes = graph.nodes();
  const std::vector<Edge>& edges = graph.edges();
  const std::vector<int>& next_half = graph.next_half();
  const std::vector<int>& free_edges = graph.free_edges();
  std::vector<float> avoid;  // written only when an edge has a factor
  if (std::any_of(edges.begin(), edges.end(), [](const Edge& e) { return e.avoid != 0.0f; })) {
    avoid.resize(edges.size());
    for (std::size_t e = 0; e < edges.size(); ++e) avoid[e] = edges[e].avoid;
  }
  const std::string prefix = encode_prefix(index, nodes, edges, free_edges.size(), params, map, zones_signature, !avoid.empty());
  const std::uint64_t payload_size = prefix.size() + nodes.size() * kNodeBytes + edges.size() * kEdgeBytes +
                                     (next_half.size() + free_edges.size()) * sizeof(int) + avoid.size() * sizeof(float);
  const auto header = [&](std::uint32_t payload_crc) {
    Writer head;
    head.bytes().append(kMagic, sizeof kMagic);
    head.put<std::uint32_t>(kGraphFileVersion);
    head.put<std::uint32_t>(kHeaderSize);
    head.put<std::uint64_t>(payload_size);
    head.put<std::uint32_t>(payload_crc);
    head.put<std::uint32_t>(crc32_of(head.bytes().data(), head.bytes().size()));
    return std::move(head.bytes());
  };

  // through AtomicFile: a new temporary (O_EXCL) next to the target, fsynced, renamed over it;
  // until the header is rewritten with the checksum the temporary is no valid file
  AtomicFile out(path);
  out.write(header(0));
  out.write(prefix);
  std::uint32_t crc = crc32_of(prefix.data(), prefix.size());
  std::uint64_t written = prefix.size();
  std::vector<char> buf;
  emit_arrays(nodes, edges, next_half, free_edges, avoid, buf, [&](const char* p, std::size_t n) {
    crc = crc32_update(crc, p, n);
    out.write(p, n);
    written += n;
    if (progress) progress(0.9 * static_cast<double>(written) / static_cast<double>(payload_size));
  });
  if (written != payload_size) throw IoError("cannot write '" + path + "': internal error: payload size changed");
  const std::string head = header(crc);
  out.write_at(0, head.data(), head.size());
  out.commit();
  if (progress) progress(1.0);
}

GraphFile parse_graph(const std::string& bytes, const std::string& source) {
  const Header h = check_header(bytes.data(), bytes.size(), source);
  const char* payload = bytes.data() + kHeaderSize;
  if (crc32_of(payload, h.payload_size) != h.payload_crc) throw corrupt(source);
  Reader r(payload, h.payload_size, source);
  GraphFile f;
  f.version = h.version;
  GraphData d;
  decode_payload(r, f, d);
  f.graph = make_graph(std::move(d), r);
  return f;
}

GraphFile load_graph(const std::string& path, const FileProgress& progress) {
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec)) throw IoError("graph file '" + path + "': is a directory");
  // O_NONBLOCK: a FIFO named as a graph must not block the open (it is refused below)
  Fd fd{::open(path.c_str(), O_RDONLY | O_CLOEXEC | O_NONBLOCK)};
  if (fd.fd < 0) throw IoError("graph file '" + path + "': cannot open (does it exist and is it readable?)");
  struct stat st {};
  if (::fstat(fd.fd, &st) != 0) throw IoError("graph file '" + path + "': cannot tell its size: " + std::strerror(errno));
  if (!S_ISREG(st.st_mode)) throw IoError("graph file '" + path + "': not a regular file");
  const auto file_size = static_cast<std::uint64_t>(st.st_size);
  char head[kHeaderSize] = {};
  const std::size_t head_n = static_cast<std::size_t>(std::min<std::uint64_t>(file_size, kHeaderSize));
  for (std::size_t got = 0; got < head_n;) {
    const ssize_t r = ::pread(fd.fd, head + got, head_n - got, static_cast<off_t>(got));
    if (r < 0 && errno == EINTR) continue;
    if (r < 0) throw IoError("graph file '" + path + "': read error: " + std::strerror(errno));
    if (r == 0) throw IoError("graph file '" + path + "': truncated: the file got shorter while it was being read");
    got += static_cast<std::size_t>(r);
  }
  const Header h = check_header(head, file_size, path);
#ifdef POSIX_FADV_SEQUENTIAL
  ::posix_fadvise(fd.fd, 0, 0, POSIX_FADV_SEQUENTIAL);  // a hint: larger read-ahead when not cached
#endif
  // one pass: each chunk is read, added to the CRC and decoded
  Reader r(fd.fd, kHeaderSize, h.payload_size, path, progress, 0.6);
  GraphFile f;
  f.version = h.version;
  GraphData d;
  try {
    decode_payload(r, f, d);
  } catch (const IoError&) {
    // damage shows as nonsense somewhere; when the checksum says so, say that instead
    r.drain();
    if (r.crc() != h.payload_crc) throw corrupt(path);
    throw;
  }
  if (r.crc() != h.payload_crc) throw corrupt(path);
  f.graph = make_graph(std::move(d), r);
  if (progress) progress(1.0);
  return f;
}

}  // namespace trg::io
