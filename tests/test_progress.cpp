// The progress display of the `trg` command (apps/trg/progress.hpp): what it writes on a
// terminal and elsewhere, driven by a fake clock.
#include "progress.hpp"

#include <gtest/gtest.h>

#include <cstdio>
#include <stdexcept>
#include <string>
#include <utility>

#include "terrains.hpp"
#include "trg/builder.hpp"

using trg::cli::Progress;

namespace {

/// A FILE that collects what is written to it.
class Capture {
 public:
  Capture() : f_(std::tmpfile()) {}
  ~Capture() { std::fclose(f_); }
  std::FILE* file() { return f_; }
  std::string text() {
    std::fflush(f_);
    std::string s;
    std::rewind(f_);
    for (int c; (c = std::fgetc(f_)) != EOF;) s += static_cast<char>(c);
    return s;
  }

 private:
  std::FILE* f_;
};

/// A step of 36 s reporting every 0.5 s, fraction t / 36.
std::string run_step(bool terminal, double length = 36.0, bool estimate = false) {
  Capture out;
  double now = 100.0;
  {
    Progress p("saving graph", out.file(), terminal, Progress::Options{}, [&] { return now; });
    for (double t = 0.0; t < length; t += 0.5) {
      now = 100.0 + t;
      p.update(t / 36.0, {}, estimate);
    }
    now = 100.0 + length;
  }
  return out.text();
}

}  // namespace

TEST(Progress, NothingForAStepUnderTwoSeconds) {
  EXPECT_EQ(run_step(false, 1.9), "");
  EXPECT_EQ(run_step(true, 1.9), "");
}

TEST(Progress, WhenNotATerminalAPlainLineEveryTenSecondsAndDone) {
  EXPECT_EQ(run_step(false),
            "saving graph:  27 %, 10 s, about 26 s left\n"
            "saving graph:  55 %, 20 s, about 16 s left\n"
            "saving graph:  83 %, 30 s, about 6.0 s left\n"
            "saving graph: done in 36 s\n");
  // a step of 2 to 10 s writes nothing when not on a terminal
  EXPECT_EQ(run_step(false, 9.5), "");
}

TEST(Progress, OnATerminalOneLineRewrittenAtMostFiveTimesASecond) {
  const std::string out = run_step(true);
  // from 2 s on, every 0.5 s (the updates come every 0.5 s, slower than the limit)
  EXPECT_EQ(out.rfind("\rsaving graph:   5 %, 2.0 s, about 34 s left", 0), 0u) << out;
  EXPECT_NE(out.find("\rsaving graph:  97 %, 35 s, about 1.0 s left"), std::string::npos) << out;
  EXPECT_EQ(out.find('\n'), out.size() - 1) << "one line, ended when the step is over";
  // the last line overwrites a longer one: padded with spaces
  const std::string done = "\rsaving graph: done in 36 s";
  const std::size_t at = out.rfind(done);
  ASSERT_NE(at, std::string::npos) << out;
  const std::string tail = out.substr(at + done.size());
  EXPECT_EQ(tail, std::string(tail.size() - 1, ' ') + "\n");
  EXPECT_GT(tail.size(), 10u);
  int lines = 0;
  for (char c : out) lines += c == '\r';
  EXPECT_EQ(lines, 68 + 1);  // 2.0, 2.5, ..., 35.5 s and the done line

  // at most 5 redraws a second for updates that come more often
  Capture fast;
  double now = 0.0;
  {
    Progress p("x", fast.file(), true, Progress::Options{}, [&] { return now; });
    for (int i = 0; i <= 1000; ++i) {
      now = 2.0 + 0.001 * i;  // 1000 updates in 1 s
      p.update(0.5);
    }
  }
  int redraws = 0;
  for (char c : fast.text()) redraws += c == '\r';
  EXPECT_GE(redraws, 5 + 1);  // about every 0.2 s from 2.0 s to 3.0 s, and done
  EXPECT_LE(redraws, 6 + 1);
}

TEST(Progress, EstimatesUnknownSharesAndDetails) {
  Capture out;
  double now = 0.0;
  Progress p("building graph", out.file(), false, Progress::Options{}, [&] { return now; });
  now = 12.0;
  EXPECT_EQ(p.text(0.25, "1000 nodes, 20 queued", true),
            "building graph: ~ 25 %, 1000 nodes, 20 queued, 12 s, about 36 s left");
  EXPECT_EQ(p.text(-1.0, "1000 nodes", false), "building graph: 1000 nodes, 12 s");
  EXPECT_EQ(p.text(1.0, "", false), "building graph: 100 %, 12 s");
  EXPECT_EQ(p.text(0.001, "", false), "building graph:   0 %, 12 s") << "no time left from under 1 %";
}

TEST(Progress, AStepThatThrowsSaysNoDone) {
  for (const bool terminal : {false, true}) {
    Capture out;
    double now = 0.0;
    try {
      Progress p("loading graph", out.file(), terminal, Progress::Options{}, [&] { return now; });
      now = 11.0;
      p.update(0.5);
      now = 12.0;
      throw std::runtime_error("bad file");
    } catch (const std::runtime_error&) {
    }
    const std::string text = out.text();
    EXPECT_EQ(text.find("done"), std::string::npos) << text;
    EXPECT_NE(text.find("loading graph:  50 %, 11 s"), std::string::npos) << text;
    EXPECT_EQ(text.back(), '\n') << "the line is ended";
  }
}

TEST(Progress, CallbackAndFinishOnce) {
  Capture out;
  double now = 0.0;
  Progress p("drawing a.png", out.file(), false, Progress::Options{}, [&] { return now; });
  const auto cb = p.callback();
  now = 15.0;
  cb(0.75);
  p.finish();
  p.finish();
  now = 30.0;
  cb(0.9);  // after finish: nothing
  EXPECT_EQ(out.text(), "drawing a.png:  75 %, 15 s, about 5.0 s left\ndrawing a.png: done in 15 s\n");
}

TEST(Progress, FormatSeconds) {
  EXPECT_EQ(trg::cli::format_seconds(0.44), "0.4 s");
  EXPECT_EQ(trg::cli::format_seconds(9.96), "10.0 s");
  EXPECT_EQ(trg::cli::format_seconds(12.4), "12 s");
  EXPECT_EQ(trg::cli::format_seconds(185.0), "3 min 05 s");
  EXPECT_EQ(trg::cli::format_seconds(7830.0), "2 h 10 min");
  EXPECT_EQ(trg::cli::format_seconds(-1.0), "?");
}

TEST(Progress, ExpectedBuildNodesIsNearARealBuild) {
  // open flat ground: the estimate (0.55 nodes per r_robot^2 of known ground) within 20 % of
  // the nodes a build makes, for other robot and expansion radii too
  for (const auto& [r_robot, r_exp] : {std::pair{0.3, 0.6}, std::pair{0.3, 1.2}, std::pair{0.4, 0.9}}) {
    trg::Params p;
    p.r_robot = r_robot;
    p.r_exp = r_exp;
    const trg::ElevationMap m = trg::test::flat(16.0, 0.05);
    const trg::BuildResult b = trg::GraphBuilder(m, p).build({8, 8});
    const double expected = trg::cli::expected_build_nodes(m, p);
    EXPECT_NEAR(expected / b.graph.node_count(), 1.0, 0.2) << r_robot << ", " << r_exp << ": " << expected << " vs "
                                                            << b.graph.node_count();
  }
  // unknown ground counts for nothing, and max_nodes caps it
  trg::ElevationMap half = trg::test::flat(16.0, 0.05);
  trg::test::make_unknown(half, 0.0, 0.0, 8.0, 16.0);
  trg::Params p;
  EXPECT_NEAR(trg::cli::expected_build_nodes(half, p), 0.5 * trg::cli::expected_build_nodes(trg::test::flat(16.0, 0.05), p),
              1.0);
  // a build kept in a box (a corridor): the known ground inside the box only
  const trg::ElevationMap full = trg::test::flat(16.0, 0.05);
  const trg::Box west{0.0, 0.0, 8.0, 16.0}, inside_unknown{1.0, 1.0, 7.0, 7.0}, off{20.0, 20.0, 30.0, 30.0};
  EXPECT_NEAR(trg::cli::expected_build_nodes(full, p, &west), trg::cli::expected_build_nodes(half, p), 0.02 * trg::cli::expected_build_nodes(half, p));
  EXPECT_EQ(trg::cli::expected_build_nodes(half, p, &inside_unknown), 1.0);  // no known ground: the floor of 1
  EXPECT_EQ(trg::cli::expected_build_nodes(full, p, &off), 1.0);
  p.max_nodes = 100;
  EXPECT_EQ(trg::cli::expected_build_nodes(half, p), 100.0);
}
