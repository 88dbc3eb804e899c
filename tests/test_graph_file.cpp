// Graph files: exact round trips, and refusal of anything that is not an intact graph file.
#include <gtest/gtest.h>
#include <sys/stat.h>
#include <unistd.h>
#include <zlib.h>

#include <algorithm>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "terrains.hpp"
#include "trg/graph_file.hpp"
#include "trg/io.hpp"
#include "trg/manager.hpp"
#include "trg/trg.hpp"

using namespace trg;
namespace fs = std::filesystem;

namespace {
const ElevationMap& olinda() {
  static const ElevationMap m = io::load_raster(std::string(TRG_DATA_DIR) + "/olinda_50m.tif");
  return m;
}

std::string tmp_path(const std::string& name) {
  const fs::path dir = fs::temp_directory_path() / ("trg_graph_file_tests_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  return (dir / name).string();
}

std::string slurp(const std::string& f) {
  std::ifstream in(f, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

void spit(const std::string& f, const std::string& bytes) {
  std::ofstream out(f, std::ios::binary | std::ios::trunc);
  out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
}

/// The message of the IoError that parsing `bytes` throws ("" when it does not throw).
std::string parse_error(const std::string& bytes) {
  try {
    io::parse_graph(bytes, "test");
  } catch (const io::IoError& e) {
    return e.what();
  }
  return "";
}

void expect_same_graph(const Graph& a, const Graph& b) {
  ASSERT_EQ(a.node_count(), b.node_count());
  ASSERT_EQ(a.edge_count(), b.edge_count());
  ASSERT_EQ(a.live_edge_count(), b.live_edge_count());
  const GraphData da = a.data(), db = b.data();
  for (int i = 0; i < a.node_count(); ++i) {
    const Node &x = da.nodes[i], &y = db.nodes[i];
    ASSERT_TRUE(x.p.x == y.p.x && x.p.y == y.p.y && x.p.z == y.p.z && x.state == y.state && x.first_half == y.first_half &&
                x.degree == y.degree)
        << "node " << i;
  }
  for (int e = 0; e < a.edge_count(); ++e) {
    const Edge &x = da.edges[e], &y = db.edges[e];
    ASSERT_EQ(x.alive, y.alive) << "edge " << e;
    if (x.alive) ASSERT_TRUE(x.a == y.a && x.b == y.b && x.d == y.d && x.w == y.w) << "edge " << e;
  }
  EXPECT_EQ(da.next_half, db.next_half);
  EXPECT_EQ(da.free_edges, db.free_edges);
}

void expect_same_plans(const Graph& a, const Graph& b, const ElevationMap& m, const Params& p,
                       const std::vector<std::pair<Point2, Point2>>& queries) {
  Planner pa(a, m, p), pb(b, m, p);
  for (const auto& [s, g] : queries) {
    const PlanResult ra = pa.plan(s, g), rb = pb.plan(s, g);
    ASSERT_EQ(ra.status, rb.status);
    ASSERT_EQ(ra.path.points.size(), rb.path.points.size());
    for (std::size_t k = 0; k < ra.path.points.size(); ++k) {
      EXPECT_EQ(ra.path.points[k].x, rb.path.points[k].x);
      EXPECT_EQ(ra.path.points[k].y, rb.path.points[k].y);
      EXPECT_EQ(ra.path.points[k].z, rb.path.points[k].z);
    }
    EXPECT_EQ(ra.cost, rb.cost);
    EXPECT_EQ(ra.expanded, rb.expanded);
  }
}

/// A small saved graph (a few hundred nodes) for the byte-level tests.
const std::string& small_file_bytes() {
  static const std::string bytes = [] {
    const ElevationMap m = test::sine_hills(0.3, 6.0, 8.0, 0.05);
    const BuildResult b = GraphBuilder(m, Params{}).build({4, 4});
    const std::string f = tmp_path("small.trg");
    io::save_graph(f, b.graph, Params{}, m);
    return slurp(f);
  }();
  return bytes;
}

std::uint32_t crc(const char* p, std::size_t n) {
  return static_cast<std::uint32_t>(crc32_z(0L, reinterpret_cast<const Bytef*>(p), n));
}

/// Rewrites both CRCs so that a deliberately edited file passes the checksums.
void reseal(std::string& bytes) {
  const std::uint32_t pc = crc(bytes.data() + 32, bytes.size() - 32);
  std::memcpy(bytes.data() + 24, &pc, 4);
  const std::uint32_t hc = crc(bytes.data(), 28);
  std::memcpy(bytes.data() + 28, &hc, 4);
}
}  // namespace

TEST(GraphFile, OlindaRoundTripGivesTheSameGraphAndExactlyTheSamePaths) {
  const ElevationMap& m = olinda();
  Params p;
  p.seed = 7;
  p.safety_factor = 5.0;
  const BuildResult b = GraphBuilder(m, p).build({5, 25});
  ASSERT_GT(b.graph.node_count(), 10000);
  const std::string f = tmp_path("olinda.trg");
  io::save_graph(f, b.graph, p, m);
  const io::GraphFile g = io::load_graph(f);
  EXPECT_TRUE(g.warnings.empty());
  EXPECT_EQ(g.version, io::kGraphFileVersion);
  EXPECT_EQ(g.writer.rfind("trg ", 0), 0u);
  EXPECT_EQ(g.params.seed, 7u);
  EXPECT_EQ(g.params.safety_factor, 5.0);
  EXPECT_EQ(g.map, io::MapSignature::of(m));
  EXPECT_EQ(io::map_mismatch(g.map, m), "");
  expect_same_graph(b.graph, g.graph);
  expect_same_plans(b.graph, g.graph, m, p,
                    {{{5, 25}, {45, 5}}, {{5, 5}, {45, 45}}, {{10, 25}, {20, 25}}, {{30, 45}, {30, 15}}, {{8, 40}, {38, 40}}});
  // and the loaded graph answers spatial queries like the original
  for (Point2 q : {Point2{12.3, 33.3}, Point2{40, 10}, Point2{25, 25}})
    EXPECT_EQ(b.graph.nearest_node_within(q, 2.0), g.graph.nearest_node_within(q, 2.0));
}

TEST(GraphFile, AManagedGraphWithRemovedEdgesRoundTripsExactly) {
  // a wall seen after the build cuts edges: removed slots and reordered lists must survive
  ElevationMap truth = test::wall(0.5, 5.0, 0.3, 10.0, 0.05);
  const ElevationMap prior = test::flat(10.0, 0.05);
  Params p;
  GraphManager mgr(prior, p);
  ASSERT_EQ(mgr.build_from({2, 5}), BuildStatus::Ok);
  mgr.update(test::window_of(truth, {5, 5}, 3.0), {5, 5});
  ASSERT_LT(mgr.graph().live_edge_count(), mgr.graph().edge_count()) << "the wall should have removed edges";
  const std::string f = tmp_path("managed.trg");
  io::save_graph(f, mgr.graph(), p, mgr.map());
  const io::GraphFile g = io::load_graph(f);
  expect_same_graph(mgr.graph(), g.graph);
  expect_same_plans(mgr.graph(), g.graph, mgr.map(), p, {{{2, 5}, {8, 5}}, {{1, 1}, {9, 9}}, {{2, 8}, {8, 2}}});

  // management goes on identically from the loaded graph
  GraphManager again(mgr.map(), p);
  again.adopt(g.graph);
  const UpdateStats s1 = mgr.update(test::window_of(truth, {6, 5}, 3.0), {6, 5});
  const UpdateStats s2 = again.update(test::window_of(truth, {6, 5}, 3.0), {6, 5});
  EXPECT_EQ(s1.frontier, s2.frontier);
  EXPECT_EQ(mgr.graph().node_count(), again.graph().node_count());
}

TEST(GraphFile, NonDefaultParametersComeBack) {
  Params p;
  p.r_robot = 0.25;
  p.r_exp = 0.55;
  p.h_max = 0.2;
  p.gamma = 0.4;
  p.step_check = false;
  p.samples_per_expansion = 9;
  p.seed = 123456789012345ull;
  const ElevationMap m = test::flat(4.0, 0.05);
  const BuildResult b = GraphBuilder(m, p).build({2, 2});
  const std::string f = tmp_path("params.trg");
  io::save_graph(f, b.graph, p, m);
  const Params q = io::load_graph(f).params;
  EXPECT_EQ(q.r_robot, p.r_robot);
  EXPECT_EQ(q.r_exp, p.r_exp);
  EXPECT_EQ(q.h_max, p.h_max);
  EXPECT_EQ(q.gamma, p.gamma);
  EXPECT_EQ(q.step_check, p.step_check);
  EXPECT_EQ(q.samples_per_expansion, p.samples_per_expansion);
  EXPECT_EQ(q.seed, p.seed);
}

TEST(GraphFile, EveryTruncationIsRefusedAsTruncated) {
  const std::string& bytes = small_file_bytes();
  ASSERT_GT(bytes.size(), 1000u);
  for (std::size_t n = 0; n < bytes.size(); n += (n < 64 ? 1 : 97)) {
    const std::string msg = parse_error(bytes.substr(0, n));
    ASSERT_FALSE(msg.empty()) << "a file cut to " << n << " bytes was accepted";
    if (n == 0) EXPECT_NE(msg.find("empty"), std::string::npos) << msg;
    else if (n >= 32) EXPECT_NE(msg.find("truncated"), std::string::npos) << n << ": " << msg;
  }
}

TEST(GraphFile, EveryFlippedByteIsRefused) {
  std::string bytes = small_file_bytes();
  for (std::size_t i = 0; i < bytes.size(); ++i) {
    bytes[i] ^= 0x10;
    const std::string msg = parse_error(bytes);
    bytes[i] ^= 0x10;
    ASSERT_FALSE(msg.empty()) << "a flipped byte at offset " << i << " was accepted";
  }
  // the intact bytes still load
  EXPECT_EQ(parse_error(bytes), "");
}

TEST(GraphFile, OtherFilesAreRefusedByName) {
  for (const char* f : {"olinda_50m.tif", "SOURCES.md"}) {
    const std::string msg = parse_error(slurp(std::string(TRG_DATA_DIR) + "/" + f));
    EXPECT_NE(msg.find("not a trg graph file"), std::string::npos) << f << ": " << msg;
  }
}

TEST(GraphFile, AFileFromANewerVersionIsRefusedAsNewer) {
  std::string bytes = small_file_bytes();
  const std::uint32_t v = io::kGraphFileVersion + 1;
  std::memcpy(bytes.data() + 8, &v, 4);
  reseal(bytes);
  const std::string msg = parse_error(bytes);
  EXPECT_NE(msg.find("newer"), std::string::npos) << msg;
  EXPECT_NE(msg.find("version " + std::to_string(v)), std::string::npos) << msg;
}

TEST(GraphFile, ConsistentChecksumsButAnInconsistentGraphIsRefused) {
  // the edges start after the nodes; find the first edge by parsing the header fields we wrote
  const io::GraphFile good = io::parse_graph(small_file_bytes());
  const std::string& bytes = small_file_bytes();
  const std::size_t node_bytes = 33, edge_bytes = 25;
  const std::size_t tail = good.graph.edge_count() * (edge_bytes + 8) + 4 * good.graph.data().free_edges.size();
  const std::size_t first_edge = bytes.size() - tail;
  ASSERT_GT(first_edge, good.graph.node_count() * node_bytes);

  std::string bad = bytes;  // first edge's endpoint out of range
  const std::int32_t far = 1 << 28;
  std::memcpy(bad.data() + first_edge, &far, 4);
  reseal(bad);
  std::string msg = parse_error(bad);
  EXPECT_NE(msg.find("malformed"), std::string::npos) << msg;
  EXPECT_NE(msg.find("edge 0"), std::string::npos) << msg;

  bad = bytes;  // a node count that the payload cannot hold: refused before allocating
  const std::size_t counts = first_edge - good.graph.node_count() * node_bytes - 24;
  const std::uint64_t huge = 1ull << 40;
  std::memcpy(bad.data() + counts, &huge, 8);
  reseal(bad);
  msg = parse_error(bad);
  EXPECT_NE(msg.find("nodes declared"), std::string::npos) << msg;

  bad = bytes;  // a negative weight
  const double neg = -1.0;
  std::memcpy(bad.data() + first_edge + 16, &neg, 8);
  reseal(bad);
  EXPECT_NE(parse_error(bad).find("negative"), std::string::npos);
}

TEST(GraphFile, MissingFileDirectoryAndUnwritablePathGiveClearErrors) {
  const auto load_msg = [](const std::string& f) {
    try {
      io::load_graph(f);
    } catch (const io::IoError& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  EXPECT_NE(load_msg(tmp_path("nope.trg")).find("cannot open"), std::string::npos);
  EXPECT_NE(load_msg(fs::temp_directory_path().string()).find("directory"), std::string::npos);
  const ElevationMap m = test::flat(2.0);
  EXPECT_THROW(io::save_graph("/nonexistent-dir/x.trg", Graph(), Params{}, m), io::IoError);
}

TEST(GraphFile, MapMismatchIsDescribed) {
  const ElevationMap m = test::flat(4.0, 0.05);
  const io::MapSignature s = io::MapSignature::of(m);
  EXPECT_EQ(io::map_mismatch(s, m), "");
  ElevationMap changed = m;
  changed.at(3, 3) += 0.01f;
  EXPECT_NE(io::map_mismatch(s, changed).find("different heights"), std::string::npos);
  EXPECT_NE(io::map_mismatch(s, test::flat(5.0, 0.05)).find("100 x 100"), std::string::npos);
  const ElevationMap moved(m.rows(), m.cols(), m.resolution(), 10.0, 20.0, m.heights());
  EXPECT_NE(io::map_mismatch(s, moved).find("origin"), std::string::npos);
}

TEST(GraphData, FromDataRejectsInconsistentArrays) {
  const ElevationMap m = test::flat(3.0, 0.05);
  const Graph g = GraphBuilder(m, Params{}).build({1.5, 1.5}).graph;
  ASSERT_GT(g.edge_count(), 3);
  const auto rejects = [](GraphData d, const char* what) {
    try {
      Graph::from_data(std::move(d));
    } catch (const std::invalid_argument& e) {
      EXPECT_NE(std::string(e.what()).find(what), std::string::npos) << e.what();
      return true;
    }
    return false;
  };
  EXPECT_NO_THROW(Graph::from_data(g.data()));
  GraphData d = g.data();
  d.next_half[d.nodes[0].first_half] = d.nodes[0].first_half;  // a list that loops
  EXPECT_TRUE(rejects(d, "loops"));
  d = g.data();
  d.nodes[1].degree += 1;
  EXPECT_TRUE(rejects(d, "degree"));
  d = g.data();
  d.nodes[2].p.z = std::nan("");
  EXPECT_TRUE(rejects(d, "non-finite"));
  d = g.data();
  d.edges[0].alive = false;  // removed but still listed
  EXPECT_TRUE(rejects(d, "removed edge"));
  d = g.data();
  d.next_half.pop_back();
  EXPECT_TRUE(rejects(d, "half-edge links"));
  d = g.data();
  d.bucket_cols = 0;
  EXPECT_TRUE(rejects(d, "spatial index"));
}

// ---- load_graph reads the file itself, in chunks, with the CRC checked as it goes ------------

namespace {
/// The message of the IoError that loading the file `f` throws ("" when it does not throw).
std::string load_error(const std::string& f) {
  try {
    io::load_graph(f);
  } catch (const io::IoError& e) {
    return e.what();
  }
  return "";
}

/// olinda's graph saved: about 3 MB, so the reader crosses several of its 1 MB chunks.
const std::string& olinda_file_bytes() {
  static const std::string bytes = [] {
    const BuildResult b = GraphBuilder(olinda(), Params{}).build({25, 25});
    const std::string f = tmp_path("olinda_chunks.trg");
    io::save_graph(f, b.graph, Params{}, olinda());
    return slurp(f);
  }();
  return bytes;
}
}  // namespace

TEST(GraphFile, LoadingAFileGivesWhatParsingItsBytesGives) {
  const std::string& bytes = olinda_file_bytes();
  ASSERT_GT(bytes.size(), 2u << 20) << "the file should span several read chunks";
  const std::string f = tmp_path("same.trg");
  spit(f, bytes);
  std::vector<double> seen;
  const io::GraphFile loaded = io::load_graph(f, [&](double x) { seen.push_back(x); });
  const io::GraphFile parsed = io::parse_graph(bytes, "bytes");
  expect_same_graph(parsed.graph, loaded.graph);
  EXPECT_EQ(loaded.map, parsed.map);
  EXPECT_EQ(loaded.writer, parsed.writer);
  EXPECT_EQ(loaded.params.seed, parsed.params.seed);
  // progress: rises, ends at 1
  ASSERT_GE(seen.size(), 3u);
  EXPECT_TRUE(std::is_sorted(seen.begin(), seen.end()));
  EXPECT_GE(seen.front(), 0.0);
  EXPECT_EQ(seen.back(), 1.0);

  // and saving what was loaded writes the same bytes
  std::vector<double> saved;
  const std::string again = tmp_path("again.trg");
  io::save_graph(again, loaded.graph, loaded.params, olinda(), [&](double x) { saved.push_back(x); });
  EXPECT_TRUE(slurp(again) == bytes);
  ASSERT_GE(saved.size(), 3u);
  EXPECT_TRUE(std::is_sorted(saved.begin(), saved.end()));
  EXPECT_EQ(saved.back(), 1.0);
}

TEST(GraphFile, LoadingRefusesTruncatedAndFlippedFilesAtChunkBoundariesToo) {
  const std::string& bytes = olinda_file_bytes();
  const std::string f = tmp_path("damaged.trg");
  // offsets in the header, the prefix, and around the reader's 1 MB chunk boundaries
  std::vector<std::size_t> at = {0, 7, 8, 12, 16, 24, 28, 31, 32, 33, 40, 100, 1000};
  for (std::size_t k = 1; (k << 20) + 40 < bytes.size(); ++k)
    for (std::size_t d : {0, 1, 2, 24, 25, 26, 32, 33}) {
      at.push_back((k << 20) + d);
      at.push_back((k << 20) - d - 1);
    }
  for (std::size_t i = 0; i < bytes.size(); i += 104729) at.push_back(i);  // and a prime stride through it all
  at.push_back(bytes.size() - 1);
  for (std::size_t i : at) {
    std::string bad = bytes;
    bad[i] ^= 0x04;
    spit(f, bad);
    const std::string msg = load_error(f);
    ASSERT_FALSE(msg.empty()) << "a flipped byte at offset " << i << " was accepted";
    if (i >= 32) EXPECT_NE(msg.find("corrupt"), std::string::npos) << i << ": " << msg;
    spit(f, bytes.substr(0, i));
    const std::string cut = load_error(f);
    ASSERT_FALSE(cut.empty()) << "a file cut to " << i << " bytes was accepted";
    if (i == 0) EXPECT_NE(cut.find("empty"), std::string::npos) << cut;
    else if (i >= 32) EXPECT_NE(cut.find("truncated"), std::string::npos) << i << ": " << cut;
  }
  spit(f, bytes + "x");
  EXPECT_NE(load_error(f).find("unexpected bytes"), std::string::npos);
  spit(f, bytes);
  EXPECT_EQ(load_error(f), "");
}

TEST(GraphFile, EveryFlippedByteOfASmallFileIsRefusedByLoadToo) {
  const std::string& bytes = small_file_bytes();
  const std::string f = tmp_path("flip.trg");
  spit(f, bytes);
  // each byte flipped in place and back (rewriting the file through a truncation makes ext4
  // flush it every time: minutes for this loop)
  std::fstream io(f, std::ios::binary | std::ios::in | std::ios::out);
  const auto put = [&](std::size_t i, char c) {
    io.seekp(static_cast<std::streamoff>(i));
    io.put(c);
    io.flush();
  };
  for (std::size_t i = 0; i < bytes.size(); ++i) {
    put(i, static_cast<char>(bytes[i] ^ 0x10));
    const std::string msg = load_error(f);
    put(i, bytes[i]);
    ASSERT_FALSE(msg.empty()) << "a flipped byte at offset " << i << " was accepted";
  }
  EXPECT_EQ(load_error(f), "");
}

TEST(GraphFile, DamageThatAlsoBreaksARecordIsReportedAsTheChecksumMismatch) {
  // an edge's alive flag set to 7: nonsense the decoder meets before the CRC is known; the
  // message must still be the checksum's, and with the checksums resealed the record's
  const io::GraphFile good = io::parse_graph(small_file_bytes());
  const std::string& bytes = small_file_bytes();
  const std::size_t tail = good.graph.edge_count() * (25 + 8) + 4 * good.graph.data().free_edges.size();
  const std::size_t first_alive = bytes.size() - tail + 24;
  std::string bad = bytes;
  bad[first_alive] = 7;
  const std::string f = tmp_path("alive.trg");
  spit(f, bad);
  std::string msg = load_error(f);
  EXPECT_NE(msg.find("corrupt: the contents do not match their checksum"), std::string::npos) << msg;
  reseal(bad);
  spit(f, bad);
  msg = load_error(f);
  EXPECT_NE(msg.find("alive flag"), std::string::npos) << msg;
  EXPECT_EQ(parse_error(bad), msg.replace(msg.find(f), f.size(), "test"));
}

TEST(GraphFile, AFifoOrAnotherNonRegularFileIsRefusedWithoutWaiting) {
  const std::string fifo = tmp_path("fifo.trg");
  fs::remove(fifo);
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
  EXPECT_NE(load_error(fifo).find("not a regular file"), std::string::npos);
  EXPECT_NE(load_error("/dev/null").find("not a regular file"), std::string::npos);
  fs::remove(fifo);
}

TEST(GraphFile, AProgressCallbackThatThrowsAbandonsTheSaveAndLeavesTheOldFile) {
  const std::string f = tmp_path("abandon.trg");
  spit(f, small_file_bytes());
  const BuildResult b = GraphBuilder(olinda(), Params{}).build({25, 25});
  struct Stop {};
  EXPECT_THROW(io::save_graph(f, b.graph, Params{}, olinda(), [](double x) {
                 if (x > 0.5) throw Stop{};
               }),
               Stop);
  EXPECT_TRUE(slurp(f) == small_file_bytes());
  for (const auto& e : fs::directory_iterator(fs::path(f).parent_path()))
    EXPECT_EQ(e.path().filename().string().find(".abandon.trg.tmp-"), std::string::npos) << "temporary left: " << e.path();
}
