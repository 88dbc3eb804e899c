// Files: nothing good is lost, nothing unexpected is written (issue 12, items 8, 9 and 12).
// AtomicFile and every writer on top of it (paths, graph exports, graph files, pictures) keep a
// good earlier file byte for byte when a write fails (a full disk through RLIMIT_FSIZE in a forked
// child, a producer that throws, a kill -9 half way), leave no temporary behind, and never write
// through a name planted in the folder; failed plans write outputs that say so; a graph built on
// another map is refused or re-checked against the map it meets.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/resource.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <nlohmann/json.hpp>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include "scratch.hpp"
#include "terrains.hpp"
#include "trg/atomic_file.hpp"
#include "trg/builder.hpp"
#include "trg/graph_file.hpp"
#include "trg/io.hpp"
#include "trg/manager.hpp"
#include "trg/planner.hpp"
#include "trg/render.hpp"

namespace fs = std::filesystem;
using namespace trg;

namespace {

/// A fresh folder of this process for one test.
fs::path scratch(const std::string& name) { return trg_test::fresh_folder("atomic", name); }

std::string slurp(const fs::path& f) { return trg_test::slurp(f.string()); }

void put(const fs::path& f, const std::string& bytes) { std::ofstream(f, std::ios::binary) << bytes; }

/// The names in a folder, sorted.
std::vector<std::string> names_in(const fs::path& d) {
  std::vector<std::string> v;
  for (const auto& e : fs::directory_iterator(d)) v.push_back(e.path().filename().string());
  std::sort(v.begin(), v.end());
  return v;
}

std::string error_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const std::exception& e) {
    return e.what();
  }
  return {};
}

/// Runs `f` in a forked child whose files may not grow past `limit` bytes (RLIMIT_FSIZE, with
/// SIGXFSZ ignored, so a write past it fails with EFBIG as on a full disk). Returns the child's
/// error message ("" when f did not throw, "crash" when the child did not exit normally).
std::string in_child_with_file_limit(rlim_t limit, const std::function<void()>& f) {
  int pipefd[2];
  if (::pipe(pipefd) != 0) return "pipe failed";
  const pid_t pid = ::fork();
  if (pid == 0) {
    ::close(pipefd[0]);
    ::signal(SIGXFSZ, SIG_IGN);
    rlimit rl{limit, limit};
    ::setrlimit(RLIMIT_FSIZE, &rl);
    std::string msg = error_of(f);
    if (msg.empty()) msg = "(no error)";
    (void)!::write(pipefd[1], msg.data(), msg.size());
    ::close(pipefd[1]);
    ::_exit(0);
  }
  ::close(pipefd[1]);
  std::string msg;
  char buf[512];
  for (ssize_t n; (n = ::read(pipefd[0], buf, sizeof buf)) > 0;) msg.append(buf, static_cast<std::size_t>(n));
  ::close(pipefd[0]);
  int status = 0;
  ::waitpid(pid, &status, 0);
  if (!WIFEXITED(status)) return "crash";
  return msg == "(no error)" ? "" : msg;
}

mode_t current_umask() {
  const mode_t m = ::umask(022);
  ::umask(m);
  return m;
}

std::string big_text(std::size_t bytes) {
  std::string s;
  for (std::size_t i = 0; s.size() < bytes; ++i) s += "row " + std::to_string(i) + ",1.2345,6.789\n";
  return s;
}

}  // namespace

TEST(AtomicFile, WriteAtRewritesWhatWasWrittenAndNothingBeyond) {
  // a header rewritten with a checksum known at the end (save_graph's one pass)
  const fs::path d = scratch("write_at");
  const std::string f = (d / "out.bin").string();
  {
    io::AtomicFile out(f);
    out.write("hello world");
    out.write_at(0, "J", 1);
    out.stream() << "!";  // the stream's bytes are flushed before a rewrite too
    out.write_at(11, "?", 1);
    EXPECT_THROW(out.write_at(11, "xx", 2), io::IoError);  // one byte beyond the end
    EXPECT_THROW(out.write_at(100, "x", 1), io::IoError);
    // an offset whose sum with the size wraps round: refused like any other, the file kept
    EXPECT_THROW(out.write_at(std::numeric_limits<std::uint64_t>::max(), "xx", 2), io::IoError);
    out.commit();
  }
  EXPECT_EQ(slurp(f), "Jello world?");
}

TEST(AtomicFile, WritesTheFileWithTheUmaskModeAndLeavesNoTemporary) {
  const fs::path d = scratch("new");
  const std::string f = (d / "out.csv").string();
  io::AtomicFile a(f);
  a.stream() << "x,y\n";
  a.write(std::string("1,2\n"));
  const std::string temp = a.temp_path();
  EXPECT_EQ(fs::path(temp).parent_path(), d);  // next to the target, so the rename stays on one file system
  EXPECT_FALSE(fs::exists(f));                 // nothing under the real name before commit
  a.commit();
  EXPECT_EQ(slurp(f), "x,y\n1,2\n");
  EXPECT_FALSE(fs::exists(temp));
  EXPECT_EQ(names_in(d), std::vector<std::string>{"out.csv"});
  struct stat st;
  ASSERT_EQ(::stat(f.c_str(), &st), 0);
  EXPECT_EQ(st.st_mode & 0777, 0666 & ~current_umask());
}

TEST(AtomicFile, ReplacingKeepsTheOldFilesPermissions) {
  const fs::path d = scratch("mode");
  const fs::path f = d / "secret.json";
  put(f, "old");
  fs::permissions(f, fs::perms::owner_read | fs::perms::owner_write);
  io::write_file_atomically(f.string(), [](std::ostream& o) { o << "new"; });
  EXPECT_EQ(slurp(f), "new");
  EXPECT_EQ(fs::status(f).permissions(), fs::perms::owner_read | fs::perms::owner_write);
}

TEST(AtomicFile, AProducerThatThrowsHalfwayLeavesTheOldFileByteForByte) {
  const fs::path d = scratch("throw");
  const fs::path f = d / "plan.geojson";
  const std::string good = "{\"type\": \"FeatureCollection\", \"features\": []}\n";
  put(f, good);
  const std::string msg = error_of([&] {
    io::write_file_atomically(f.string(), [](std::ostream& o) {
      o << big_text(300000);  // past the stream's buffer: bytes reached the temporary
      throw std::runtime_error("producer failed");
    });
  });
  EXPECT_EQ(msg, "producer failed");
  EXPECT_EQ(slurp(f), good);
  EXPECT_EQ(names_in(d), std::vector<std::string>{"plan.geojson"});  // the temporary is gone
  // and an AtomicFile dropped without commit (an early return) likewise
  {
    io::AtomicFile a(f.string());
    a.write(std::string("half"));
  }
  EXPECT_EQ(slurp(f), good);
  EXPECT_EQ(names_in(d), std::vector<std::string>{"plan.geojson"});
}

TEST(AtomicFile, AFullDiskLeavesTheOldFileAndSaysWhichFileAndWhy) {
  const fs::path d = scratch("full");
  const fs::path f = d / "graph.geojson";
  const std::string good = big_text(20000);
  put(f, good);
  // the case: 64 KB free, a 1 MB file; the write fails with EFBIG like ENOSPC
  const std::string msg = in_child_with_file_limit(64 * 1024, [&] {
    io::write_file_atomically(f.string(), [](std::ostream& o) { o << big_text(1 << 20); });
  });
  EXPECT_NE(msg.find("cannot write '" + f.string() + "'"), std::string::npos) << msg;
  EXPECT_NE(msg.find(std::strerror(EFBIG)), std::string::npos) << msg;
  EXPECT_EQ(slurp(f), good);
  EXPECT_EQ(names_in(d), std::vector<std::string>{"graph.geojson"});
  // direct writes fail the same way
  const std::string msg2 = in_child_with_file_limit(64 * 1024, [&] {
    io::AtomicFile a(f.string());
    const std::string chunk = big_text(1 << 20);
    a.write(chunk);
    a.commit();
  });
  EXPECT_NE(msg2.find(std::strerror(EFBIG)), std::string::npos) << msg2;
  EXPECT_EQ(slurp(f), good);
  EXPECT_EQ(names_in(d), std::vector<std::string>{"graph.geojson"});
}

TEST(AtomicFile, KillNineHalfwayLeavesTheOldFile) {
  const fs::path d = scratch("kill");
  const fs::path f = d / "picture.png";
  const std::string good = big_text(5000);
  put(f, good);
  int ready[2];
  ASSERT_EQ(::pipe(ready), 0);
  const pid_t pid = ::fork();
  if (pid == 0) {
    io::AtomicFile a(f.string());
    a.write(big_text(200000));
    (void)!::write(ready[1], "w", 1);  // half written: now kill me
    ::pause();
    ::_exit(0);
  }
  char c = 0;
  ASSERT_EQ(::read(ready[0], &c, 1), 1);
  ::kill(pid, SIGKILL);
  int status = 0;
  ::waitpid(pid, &status, 0);
  ::close(ready[0]);
  ::close(ready[1]);
  EXPECT_TRUE(WIFSIGNALED(status));
  EXPECT_EQ(slurp(f), good);
  // the dead writer's temporary stays (nothing can remove it on SIGKILL), under its own name
  const auto names = names_in(d);
  ASSERT_EQ(names.size(), 2u);
  EXPECT_EQ(names[1], "picture.png");
  EXPECT_EQ(names[0].rfind(".picture.png.tmp-", 0), 0u) << names[0];
}

TEST(AtomicFile, NamesPlantedInTheFolderAreNeverFollowedOrOverwritten) {
  const fs::path d = scratch("planted");
  const fs::path victim = d / "victim.txt";
  put(victim, "precious");
  const fs::path target = d / "g.trg";
  // the old bug: save_graph wrote through a symlink at NAME.part
  fs::create_symlink(victim, d / "g.trg.part");
  const ElevationMap m = test::flat(3.0, 0.05);
  const BuildResult b = GraphBuilder(m, Params{}).build({1.5, 1.5});
  io::save_graph(target.string(), b.graph, Params{}, m);
  EXPECT_EQ(slurp(victim), "precious");
  EXPECT_TRUE(fs::is_symlink(d / "g.trg.part"));
  EXPECT_NO_THROW(io::load_graph(target.string()));
  // a symlink and a file at the temporary names the writer tries first: skipped, both untouched
  const std::string stem = ".out.json.tmp-";
  fs::create_symlink(victim, d / (stem + "AAAA"));
  put(d / (stem + "BBBB"), "someone else's");
  const std::vector<std::string> suffixes = {"AAAA", "BBBB", "CCCC"};
  std::size_t calls = 0;
  io::AtomicFileOptions o;
  o.temp_suffix = [&] { return suffixes.at(calls++); };
  io::AtomicFile a((d / "out.json").string(), o);
  EXPECT_EQ(calls, 3u);
  EXPECT_EQ(fs::path(a.temp_path()).filename().string(), stem + "CCCC");
  a.write(std::string("{}\n"));
  a.commit();
  EXPECT_EQ(slurp(d / "out.json"), "{}\n");
  EXPECT_EQ(slurp(victim), "precious");
  EXPECT_EQ(slurp(d / (stem + "BBBB")), "someone else's");
  EXPECT_TRUE(fs::is_symlink(d / (stem + "AAAA")));
}

TEST(AtomicFile, ASymlinkedTargetIsReplacedAndWhatItPointsToIsNotWritten) {
  const fs::path d = scratch("link");
  const fs::path victim = d / "victim.txt";
  put(victim, "precious");
  fs::create_symlink(victim, d / "path.csv");
  io::write_file_atomically((d / "path.csv").string(), [](std::ostream& o) { o << "x,y\n"; });
  EXPECT_FALSE(fs::is_symlink(d / "path.csv"));
  EXPECT_EQ(slurp(d / "path.csv"), "x,y\n");
  EXPECT_EQ(slurp(victim), "precious");
}

TEST(AtomicFile, FoldersDevicesAndMissingFoldersAreRefusedNamingTheFile) {
  const fs::path d = scratch("refuse");
  fs::create_directories(d / "sub");
  ASSERT_EQ(::mkfifo((d / "fifo").c_str(), 0600), 0);
  struct Case {
    std::string file, expect;
  } cases[] = {{(d / "sub").string(), "is a folder"},
               {(d / "fifo").string(), "not a regular file"},
               {"/dev/null", "not a regular file"},
               {(d / "missing" / "x.csv").string(), "does not exist"},
               {(d / "sub/").string(), "folder"},
               {"", "empty"}};
  for (const Case& c : cases) {
    const std::string m1 = error_of([&] { io::check_output_path(c.file); });
    const std::string m2 = error_of([&] { io::AtomicFile a(c.file); });
    for (const std::string& m : {m1, m2}) {
      EXPECT_NE(m.find("'" + c.file + "'"), std::string::npos) << c.file << ": " << m;
      EXPECT_NE(m.find(c.expect), std::string::npos) << c.file << ": " << m;
    }
  }
  EXPECT_EQ(names_in(d), (std::vector<std::string>{"fifo", "sub"}));
  EXPECT_NO_THROW(io::check_output_path((d / "new.csv").string()));
}

TEST(AtomicFile, AppendCopiesTheOldRowsAndAFailedAppendKeepsThem) {
  const fs::path d = scratch("append");
  const fs::path f = d / "scale.csv";
  put(f, "size,time\n50,1.0\n");
  io::AtomicFileOptions app;
  app.append = true;
  io::write_file_atomically(f.string(), [](std::ostream& o) { o << "100,4.0\n"; }, app);
  EXPECT_EQ(slurp(f), "size,time\n50,1.0\n100,4.0\n");
  EXPECT_THROW(io::write_file_atomically(f.string(), [](std::ostream& o) {
    o << "200,";
    throw std::runtime_error("build failed");
  }, app), std::runtime_error);
  EXPECT_EQ(slurp(f), "size,time\n50,1.0\n100,4.0\n");
  EXPECT_EQ(names_in(d), std::vector<std::string>{"scale.csv"});
  // a missing file: append starts it
  io::write_file_atomically((d / "new.csv").string(), [](std::ostream& o) { o << "a\n"; }, app);
  EXPECT_EQ(slurp(d / "new.csv"), "a\n");
}

TEST(AtomicFile, SameFileComparesDeviceAndInode) {
  const fs::path d = scratch("same");
  put(d / "map.tif", "map");
  fs::create_symlink(d / "map.tif", d / "link.tif");
  fs::create_hard_link(d / "map.tif", d / "hard.tif");
  put(d / "other.tif", "map");
  EXPECT_TRUE(io::same_file((d / "map.tif").string(), (d / "link.tif").string()));
  EXPECT_TRUE(io::same_file((d / "map.tif").string(), (d / "hard.tif").string()));
  EXPECT_TRUE(io::same_file((d / "map.tif").string(), (d / "." / "map.tif").string()));
  EXPECT_FALSE(io::same_file((d / "map.tif").string(), (d / "other.tif").string()));
  EXPECT_FALSE(io::same_file((d / "map.tif").string(), (d / "absent.tif").string()));
}

// ---- every writer through AtomicFile: a failure keeps the good file ----------------------------

TEST(AtomicWriters, GraphExportsGraphFilesAndPicturesKeepTheOldFileOnAFullDisk) {
  const fs::path d = scratch("writers");
  const ElevationMap m = test::sine_hills(0.2, 8.0, 12.0, 0.05);
  const Params p;
  const BuildResult b = GraphBuilder(m, p).build({6.0, 6.0});
  ASSERT_GT(b.graph.node_count(), 100);
  const std::string geojson = (d / "g.geojson").string(), json = (d / "g.json").string(), trgf = (d / "g.trg").string(),
                    png = (d / "g.png").string();
  // good files first (small: a one-node graph and a small picture)
  Graph one(0, 0, 12, 12, 1.0);
  one.add_node({1, 1, 0});
  io::write_graph_geojson(geojson, one, 3.0);
  io::write_graph_json(json, one);
  io::save_graph(trgf, one, p, m);
  render::RenderOptions small;
  small.max_side_px = 16;
  render::render_png(png, m, nullptr, {}, small);
  const std::string good_geojson = slurp(geojson), good_json = slurp(json), good_trg = slurp(trgf), good_png = slurp(png);
  ASSERT_LT(good_trg.size(), 16000u);
  // then the big ones on a "disk" with 16 KB room
  const struct {
    const char* what;
    std::function<void()> write;
  } writers[] = {
      {"geojson", [&] { io::write_graph_geojson(geojson, b.graph, 3.0); }},
      {"json", [&] { io::write_graph_json(json, b.graph); }},
      {"trg", [&] { io::save_graph(trgf, b.graph, p, m); }},
      {"png", [&] { render::render_png(png, m, &b.graph, {}, render::RenderOptions{}); }},
  };
  for (const auto& w : writers) {
    const std::string msg = in_child_with_file_limit(16 * 1024, w.write);
    EXPECT_NE(msg.find(std::strerror(EFBIG)), std::string::npos) << w.what << ": " << msg;
  }
  EXPECT_EQ(slurp(geojson), good_geojson);
  EXPECT_EQ(slurp(json), good_json);
  EXPECT_EQ(slurp(trgf), good_trg);
  EXPECT_EQ(slurp(png), good_png);
  EXPECT_EQ(names_in(d), (std::vector<std::string>{"g.geojson", "g.json", "g.png", "g.trg"}));
}

// ---- item 9: a failed plan writes outputs that say so --------------------------------------------

TEST(PlanOutputs, AFailedPlanWritesItsStatusAndNoPathRows) {
  const fs::path d = scratch("noplan");
  const ElevationMap m = test::wall(2.0, 5.0, 0.3, 10.0, 0.05);  // a wall across the whole map
  const Params p;
  const BuildResult b = GraphBuilder(m, p).build({2.0, 5.0});
  Planner planner(b.graph, m, p);
  const PlanResult found = planner.plan({2.0, 5.0}, {2.0, 8.0});
  const PlanResult failed = planner.plan({2.0, 5.0}, {8.0, 5.0});
  ASSERT_TRUE(found.found());
  ASSERT_FALSE(failed.found());
  for (const char* ext : {".json", ".geojson", ".csv"}) {
    const std::string f = (d / (std::string("plan") + ext)).string();
    io::write_plan(f, found, 3.0);
    ASSERT_GT(slurp(f).size(), 100u);
    io::write_plan(f, failed, 3.0);  // over the "found" file of the same name
  }
  const auto j = nlohmann::json::parse(slurp(d / "plan.json"));
  EXPECT_EQ(j["status"], to_string(failed.status));
  EXPECT_EQ(j["message"], failed.message);
  EXPECT_FALSE(j["message"].get<std::string>().empty());
  EXPECT_TRUE(j["path"].empty());
  EXPECT_TRUE(j["smoothed"].empty());
  EXPECT_FALSE(j.contains("length_m"));
  const auto g = nlohmann::json::parse(slurp(d / "plan.geojson"));
  EXPECT_EQ(g["type"], "FeatureCollection");
  EXPECT_TRUE(g["features"].empty());
  EXPECT_EQ(g["properties"]["status"], to_string(failed.status));
  EXPECT_EQ(g["properties"]["message"], failed.message);
  EXPECT_EQ(slurp(d / "plan.csv"), "x,y,z,s,w\n");
}

// ---- item 12: a graph file that meets another map ------------------------------------------------

namespace {
/// 20 m x 20 m of flat ground at 0.1 m; `walled` adds a 50 m wall at x = 10 from y = 0 to 14,
/// leaving a 6 m gap in the north.
ElevationMap field(bool walled) {
  return test::make_map(20.0, 20.0, 0.1, [=](double x, double y) {
    return walled && std::abs(x - 10.0) <= 0.3 && y <= 14.0 ? 50.0 : 0.0;
  });
}

bool crosses_wall(const std::vector<Point3>& pts) {
  for (std::size_t k = 0; k + 1 < pts.size(); ++k)
    for (int s = 0; s <= 20; ++s) {
      const double u = s / 20.0, x = pts[k].x + u * (pts[k + 1].x - pts[k].x), y = pts[k].y + u * (pts[k + 1].y - pts[k].y);
      if (std::abs(x - 10.0) <= 0.3 && y <= 14.0) return true;
    }
  return false;
}
}  // namespace

TEST(MapFit, AGraphFromAnotherMapIsRefusedOrRecheckedSoThatNoPathCrossesTheWall) {
  const fs::path d = scratch("mapfit");
  const ElevationMap plain = field(false), walled = field(true);
  const Params p;
  const BuildResult b = GraphBuilder(plain, p).build({3.0, 3.0});
  const std::string f = (d / "plain.trg").string();
  io::save_graph(f, b.graph, p, plain);

  // the map it was built on: nothing changes
  io::GraphFile same = io::load_graph(f);
  const io::MapFit fit_same = io::fit_graph_to_map(same, plain, false, f);
  EXPECT_TRUE(fit_same.same_map);
  EXPECT_EQ(same.graph.live_edge_count(), b.graph.live_edge_count());

  // another map: refused, naming the file, both signatures and what differs
  io::GraphFile g = io::load_graph(f);
  const std::string msg = error_of([&] { io::fit_graph_to_map(g, walled, false, f); });
  EXPECT_NE(msg.find(f), std::string::npos) << msg;
  EXPECT_NE(msg.find(io::describe(io::MapSignature::of(plain))), std::string::npos) << msg;
  EXPECT_NE(msg.find(io::describe(io::MapSignature::of(walled))), std::string::npos) << msg;
  EXPECT_NE(msg.find("different heights"), std::string::npos) << msg;
  EXPECT_THROW(io::fit_graph_to_map(g, walled, false, f), io::MapMismatchError);

  // as loaded, the graph plans straight through the wall (what the old warning let happen)
  {
    Planner through(g.graph, walled, g.params);
    const PlanResult r = through.plan({3.0, 3.0}, {17.0, 3.0});
    ASSERT_TRUE(r.found()) << r.message;
    EXPECT_TRUE(crosses_wall(r.path.points));
  }
  // allowed: re-checked against the walled map; what stands on or crosses the wall is dropped
  const int nodes_before = g.graph.node_count();
  const io::MapFit fit = io::fit_graph_to_map(g, walled, true, f);
  EXPECT_FALSE(fit.same_map);
  EXPECT_GT(fit.recheck.nodes_dropped, 0);
  EXPECT_GT(fit.recheck.edges_dropped, 0);
  EXPECT_EQ(g.graph.node_count(), nodes_before);  // dropped nodes turn Invalid; indices stay
  const RiskModel risk(walled, g.params);
  for (int e = 0; e < g.graph.edge_count(); ++e) {
    const Edge& ed = g.graph.edge(e);
    if (!ed.alive) continue;
    ASSERT_NE(g.graph.node(ed.a).state, NodeState::Invalid);
    ASSERT_NE(g.graph.node(ed.b).state, NodeState::Invalid);
    const EdgeEval ev = risk.evaluate_edge(g.graph.node(ed.a).p, g.graph.node(ed.b).p);
    ASSERT_TRUE(ev.feasible()) << "edge " << e;
    ASSERT_DOUBLE_EQ(ev.w, ed.w);
  }
  Planner planner(g.graph, walled, g.params);
  const PlanResult r = planner.plan({3.0, 3.0}, {17.0, 3.0});
  ASSERT_TRUE(r.found()) << r.message;
  EXPECT_FALSE(crosses_wall(r.path.points));
  EXPECT_FALSE(crosses_wall(r.smoothed));
  double y_max = 0;
  for (const Point3& q : r.path.points) y_max = std::max(y_max, q.y);
  EXPECT_GT(y_max, 14.0);  // round the end of the wall, through the gap
}

TEST(MapFit, RecheckOnTheSameMapChangesNothing) {
  const ElevationMap m = test::sine_hills(0.15, 6.0, 12.0, 0.05);
  const Params p;
  BuildResult b = GraphBuilder(m, p).build({6.0, 6.0});
  const GraphData before = b.graph.data();
  const RecheckStats st = recheck_graph(b.graph, m, p);
  EXPECT_EQ(st.nodes_dropped, 0);
  EXPECT_EQ(st.edges_dropped, 0);
  EXPECT_EQ(st.edges_reweighted, 0);
  EXPECT_EQ(st.edges_checked, b.graph.live_edge_count());
  const GraphData after = b.graph.data();
  ASSERT_EQ(after.edges.size(), before.edges.size());
  for (std::size_t e = 0; e < after.edges.size(); ++e) EXPECT_EQ(after.edges[e].w, before.edges[e].w);
}
