// Progress of the long steps of the `trg` command (build, save, load, picture, bench phases) on
// stderr, and line-buffered stdout when it is not a terminal.
#pragma once

#include <cstdio>
#include <functional>
#include <string>

#include "trg/params.hpp"
#include "trg/terrain.hpp"

namespace trg::cli {

/// A progress display for one step. Nothing is shown for a step that ends within `delay_s`
/// (2 s). After that:
/// - on a terminal, one line rewritten in place at most 5 times a second:
///     "saving graph:  42 %, 3.1 s, about 4.3 s left"
///   ("~42 %" when the share is an estimate, only the detail and the time when it is unknown),
///   ended by "saving graph: done in 7.4 s" when the step is over;
/// - elsewhere (a pipe, a file), a plain line of the same text at most every `line_every_s`
///   (10 s) from then on, and the "done" line if any was written: a log shows that a long step
///   lives without a line per update.
class Progress {
 public:
  struct Options {
    double delay_s = 2.0;       ///< quiet for steps shorter than this
    double redraw_s = 0.2;      ///< terminal: at most one redraw per this
    double line_every_s = 10.0; ///< elsewhere: at most one line per this (the first after this, too)
  };

  /// On `out` (stderr), a terminal when isatty says so; the steady clock.
  explicit Progress(std::string label, std::FILE* out = stderr);
  /// For tests: whether `out` counts as a terminal, the options and the clock [s].
  Progress(std::string label, std::FILE* out, bool terminal, Options options, std::function<double()> clock);
  ~Progress();
  Progress(const Progress&) = delete;
  Progress& operator=(const Progress&) = delete;

  /// The share done, in [0, 1] (negative: not known), and an optional detail ("412,003 nodes").
  /// `estimate`: the share is an estimate (shown as "~42 %").
  void update(double fraction, const std::string& detail = {}, bool estimate = false);
  /// The step is over: ends the line (terminal) or writes the "done" line, if anything was shown.
  /// The destructor calls it, or, while an exception leaves the step, only ends the line.
  void finish();
  /// update() as a callback of the share done (trg::io::FileProgress, RenderOptions::progress).
  std::function<void(double)> callback();

  /// What update() would show now: "label:  42 %, 3.1 s, about 4.3 s left".
  std::string text(double fraction, const std::string& detail, bool estimate) const;

 private:
  void show(const std::string& line);

  std::string label_;
  std::FILE* out_;
  bool terminal_;
  Options options_;
  std::function<double()> clock_;
  double start_, last_shown_ = -1e300;
  bool shown_ = false, finished_ = false;
  std::size_t last_width_ = 0;
  int exceptions_;  // std::uncaught_exceptions() when made
};

/// "0.4 s", "12 s", "3 min 05 s", "2 h 10 min".
std::string format_seconds(double s);

/// About how many nodes a build on `map` makes: 0.55 per r_robot^2 of known ground (samples
/// merge with nodes within r_robot, which packs them at that density for any r_exp: 6.1 per m^2
/// at r_robot = 0.3 m on the 400 m terrain of `trg bench scale`, 5.4-6.0 on flat ground, and
/// 0.49-0.60 / r_robot^2 for r_robot 0.2-0.4 m and r_exp 0.5-1.2 m), at most max_nodes. Less where ground is not standable or not reachable from the start, so a
/// share of it is an estimate (Progress::update(..., estimate = true)). With `bounds` (a build
/// kept inside a box: a corridor, --build-radius) only the known ground inside it counts.
double expected_build_nodes(const ElevationMap& map, const Params& params, const Box* bounds = nullptr);

/// Makes stdout line-buffered when it is not a terminal (a pipe or a file sees each line when it
/// is printed, not at exit); a terminal is line-buffered already.
void line_buffer_stdout();

}  // namespace trg::cli
