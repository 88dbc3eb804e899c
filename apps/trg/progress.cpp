// Progress display of the `trg` command (progress.hpp).
#include "progress.hpp"

#include <fmt/core.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <exception>
#include <utility>

namespace trg::cli {

namespace {
double steady_seconds() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}
}  // namespace

std::string format_seconds(double s) {
  if (!std::isfinite(s) || s < 0.0) return "?";
  if (s < 10.0) return fmt::format("{:.1f} s", s);
  if (s < 100.0) return fmt::format("{:.0f} s", s);
  const auto whole = static_cast<long long>(std::llround(s));
  if (whole < 3600) return fmt::format("{} min {:02} s", whole / 60, whole % 60);
  return fmt::format("{} h {:02} min", whole / 3600, (whole % 3600) / 60);
}

Progress::Progress(std::string label, std::FILE* out)
    : Progress(std::move(label), out, ::isatty(::fileno(out)) == 1, Options{}, steady_seconds) {}

Progress::Progress(std::string label, std::FILE* out, bool terminal, Options options, std::function<double()> clock)
    : label_(std::move(label)), out_(out), terminal_(terminal), options_(options), clock_(std::move(clock)),
      start_(clock_()), exceptions_(std::uncaught_exceptions()) {}

Progress::~Progress() {
  if (std::uncaught_exceptions() > exceptions_) {  // the step failed: no "done"
    if (shown_ && terminal_ && !finished_) fmt::print(out_, "\n");
    finished_ = true;
    return;
  }
  finish();
}

std::string Progress::text(double fraction, const std::string& detail, bool estimate) const {
  const double elapsed = clock_() - start_;
  std::string t = label_ + ":";
  const bool known = fraction >= 0.0;
  if (known) {
    const double f = std::min(fraction, 1.0);
    t += fmt::format(" {}{:3.0f} %", estimate ? "~" : "", std::floor(100.0 * f));
  }
  if (!detail.empty()) t += (known ? ", " : " ") + detail;
  t += ", " + format_seconds(elapsed);
  if (known && fraction >= 0.01 && fraction < 1.0)
    t += ", about " + format_seconds(elapsed * (1.0 - fraction) / fraction) + " left";
  return t;
}

void Progress::update(double fraction, const std::string& detail, bool estimate) {
  if (finished_) return;
  const double now = clock_(), elapsed = now - start_;
  if (elapsed < options_.delay_s) return;
  if (terminal_) {
    if (now - last_shown_ < options_.redraw_s) return;
  } else {
    if (elapsed < options_.line_every_s || now - last_shown_ < options_.line_every_s) return;
  }
  last_shown_ = now;
  show(text(fraction, detail, estimate));
}

void Progress::show(const std::string& line) {
  if (terminal_) {
    // rewrite the line in place; spaces over what a longer earlier line left
    const std::size_t pad = last_width_ > line.size() ? last_width_ - line.size() : 0;
    fmt::print(out_, "\r{}{}", line, std::string(pad, ' '));
    last_width_ = line.size();
  } else {
    fmt::print(out_, "{}\n", line);
  }
  std::fflush(out_);
  shown_ = true;
}

void Progress::finish() {
  if (finished_) return;
  finished_ = true;
  if (!shown_) return;
  const std::string line = label_ + ": done in " + format_seconds(clock_() - start_);
  if (terminal_) {
    const std::size_t pad = last_width_ > line.size() ? last_width_ - line.size() : 0;
    fmt::print(out_, "\r{}{}\n", line, std::string(pad, ' '));
  } else {
    fmt::print(out_, "{}\n", line);
  }
  std::fflush(out_);
}

std::function<void(double)> Progress::callback() {
  return [this](double fraction) { update(fraction); };
}

double expected_build_nodes(const ElevationMap& map, const Params& params, const Box* bounds) {
  double known = 0.0;
  if (!bounds) {
    known = static_cast<double>(map.known_count());
  } else if (!map.empty() && bounds->x0 <= bounds->x1 && bounds->y0 <= bounds->y1) {
    // the cells whose centres lie in the box (rows from the north)
    const double res = map.resolution();
    const int c0 = std::max(0, static_cast<int>(std::ceil((bounds->x0 - map.x_min()) / res - 0.5)));
    const int c1 = std::min(map.cols() - 1, static_cast<int>(std::floor((bounds->x1 - map.x_min()) / res - 0.5)));
    const int r0 = std::max(0, static_cast<int>(std::ceil((map.y_max() - bounds->y1) / res - 0.5)));
    const int r1 = std::min(map.rows() - 1, static_cast<int>(std::floor((map.y_max() - bounds->y0) / res - 0.5)));
    for (int r = r0; r <= r1; ++r) {
      const float* line = map.row_data(r);
      for (int c = c0; c <= c1; ++c) known += !std::isnan(line[c]);
    }
  }
  const double area = known * map.resolution() * map.resolution();
  return std::clamp(0.55 * area / (params.r_robot * params.r_robot), 1.0, static_cast<double>(params.max_nodes));
}

void line_buffer_stdout() {
  if (::isatty(::fileno(stdout)) != 1) std::setvbuf(stdout, nullptr, _IOLBF, BUFSIZ);
}

}  // namespace trg::cli
