#include "trg/zones.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <initializer_list>
#include <limits>
#include <stdexcept>

namespace trg {

const char* to_string(ZoneKind k) {
  switch (k) {
    case ZoneKind::KeepOut: return "keep_out";
    case ZoneKind::Allowed: return "allowed";
    case ZoneKind::Avoid: return "avoid";
  }
  return "?";
}

ZoneMask::ZoneMask(const ElevationMap& map)
    : rows_(map.rows()),
      cols_(map.cols()),
      tile_cols_((map.cols() + kTile - 1) >> kTileShift),
      resolution_(map.resolution()),
      x_min_(map.x_min()),
      y_max_(map.y_max()),
      tile_of_(static_cast<std::size_t>((map.rows() + kTile - 1) >> kTileShift) * tile_cols_, -1) {}

bool ZoneMask::fits(const ElevationMap& map) const {
  const double tol = 1e-9 * std::max(1.0, map.resolution());
  return rows_ == map.rows() && cols_ == map.cols() && std::abs(resolution_ - map.resolution()) <= tol &&
         std::abs(x_min_ - map.x_min()) <= 1e-6 && std::abs(y_max_ - map.y_max()) <= 1e-6;
}

void ZoneMask::mark(int row, int col, ZoneKind kind, float factor) {
  if (!in(row, col)) throw std::invalid_argument("ZoneMask::mark: cell off the grid");
  if (kind == ZoneKind::Avoid && (!(factor > 0.0f) || !std::isfinite(factor)))
    throw std::invalid_argument("ZoneMask::mark: an avoid factor must be > 0");
  std::int32_t& t = tile_of_[tile_index(row, col)];
  if (t < 0) {
    t = static_cast<std::int32_t>(flag_pool_.size() / kTileCells);
    flag_pool_.resize(flag_pool_.size() + kTileCells, 0);
    if (!avoid_pool_.empty()) avoid_pool_.resize(flag_pool_.size(), 0.0f);
  }
  const std::size_t at = static_cast<std::size_t>(t) * kTileCells + in_tile(row, col);
  std::uint8_t& f = flag_pool_[at];
  switch (kind) {
    case ZoneKind::KeepOut:
      if (!(f & kKeepOutBit)) ++keep_out_cells_;
      f |= kKeepOutBit;
      break;
    case ZoneKind::Allowed:
      if (!(f & kAllowedBit)) ++allowed_cells_;
      f |= kAllowedBit;
      has_allowed_ = true;
      break;
    case ZoneKind::Avoid: {
      if (avoid_pool_.empty()) avoid_pool_.assign(flag_pool_.size(), 0.0f);
      if (!(f & kAvoidBit)) ++avoid_cells_;
      f |= kAvoidBit;
      float& a = avoid_pool_[at];
      a = std::max(a, factor);
      break;
    }
  }
}

template <class Pred>
std::vector<Box> ZoneMask::regions_where(const ZoneMask& other, const ElevationMap& map, Pred pred) const {
  const ZoneMask& grid = tile_of_.empty() ? other : *this;  // the grid (a default mask has none)
  const int tile_rows = grid.tile_cols_ > 0 ? static_cast<int>(grid.tile_of_.size() / grid.tile_cols_) : 0;
  const auto allocated = [&](const ZoneMask& z, std::size_t t) { return t < z.tile_of_.size() && z.tile_of_[t] >= 0; };
  // per tile with a cell where pred holds: the rows and columns of those cells
  struct Span {
    int r0, r1, c0, c1;
  };
  std::vector<int> span_of(grid.tile_of_.size(), -1);
  std::vector<Span> spans;
  std::vector<std::size_t> hit;  // tiles with a span, ascending
  for (std::size_t t = 0; t < grid.tile_of_.size(); ++t) {
    if (!allocated(*this, t) && !allocated(other, t)) continue;
    const int tr = static_cast<int>(t / grid.tile_cols_), tc = static_cast<int>(t % grid.tile_cols_);
    Span sp{grid.rows_, -1, grid.cols_, -1};
    for (int r = tr << kTileShift, re = std::min(grid.rows_, (tr + 1) << kTileShift); r < re; ++r)
      for (int c = tc << kTileShift, ce = std::min(grid.cols_, (tc + 1) << kTileShift); c < ce; ++c)
        if (pred(r, c)) sp = {std::min(sp.r0, r), std::max(sp.r1, r), std::min(sp.c0, c), std::max(sp.c1, c)};
    if (sp.r1 < 0) continue;
    span_of[t] = static_cast<int>(spans.size());
    spans.push_back(sp);
    hit.push_back(t);
  }
  // 8-connected groups of those tiles (flood fill), each group's cells as one box
  std::vector<Box> out;
  std::vector<char> seen(grid.tile_of_.size(), 0);
  std::vector<std::size_t> stack;
  const double res = map.resolution();
  for (const std::size_t start : hit) {
    if (seen[start]) continue;
    Span g{grid.rows_, -1, grid.cols_, -1};
    stack.assign(1, start);
    seen[start] = 1;
    while (!stack.empty()) {
      const std::size_t t = stack.back();
      stack.pop_back();
      const Span& sp = spans[static_cast<std::size_t>(span_of[t])];
      g = {std::min(g.r0, sp.r0), std::max(g.r1, sp.r1), std::min(g.c0, sp.c0), std::max(g.c1, sp.c1)};
      const int tr = static_cast<int>(t / grid.tile_cols_), tc = static_cast<int>(t % grid.tile_cols_);
      for (int dr = -1; dr <= 1; ++dr)
        for (int dc = -1; dc <= 1; ++dc) {
          const int nr = tr + dr, nc = tc + dc;
          if (nr < 0 || nc < 0 || nr >= tile_rows || nc >= grid.tile_cols_) continue;
          const std::size_t n = static_cast<std::size_t>(nr) * grid.tile_cols_ + nc;
          if (span_of[n] < 0 || seen[n]) continue;
          seen[n] = 1;
          stack.push_back(n);
        }
    }
    out.push_back({map.x_min() + g.c0 * res, map.y_max() - (g.r1 + 1) * res, map.x_min() + (g.c1 + 1) * res,
                   map.y_max() - g.r0 * res});
  }
  return out;
}

std::vector<Box> ZoneMask::difference(const ZoneMask& other, const ElevationMap& map) const {
  // with allowed areas appearing or going, every cell outside them changes meaning
  if (has_allowed_ != other.has_allowed_) return {{map.x_min(), map.y_min(), map.x_max(), map.y_max()}};
  // unmarked cells (tiles neither mask has marked) are the same in both
  const auto cell_at = [&](const ZoneMask& z, int r, int c) -> std::pair<std::uint8_t, float> {
    if (!z.in(r, c)) return {0, 0.0f};
    return {z.flag(r, c), z.avoid(r, c)};
  };
  return regions_where(other, map, [&](int r, int c) { return cell_at(*this, r, c) != cell_at(other, r, c); });
}

std::vector<Box> ZoneMask::freed(const ZoneMask& before, const ElevationMap& map) const {
  // the allowed areas gone: all ground outside them is given back
  if (before.has_allowed_ && !has_allowed_) return {{map.x_min(), map.y_min(), map.x_max(), map.y_max()}};
  // otherwise a freed cell is marked in one of the masks (an unmarked cell is forbidden in both
  // or in neither when allowed areas stay, and before forbade it only by a mark when it had none)
  return regions_where(before, map, [&](int r, int c) { return before.forbidden(r, c) && !forbidden(r, c); });
}

std::uint64_t ZoneMask::signature() const {
  if (empty()) return 0;
  // FNV-1a over rows, cols, the allowed flag, every cell's flags row by row and, when an avoid
  // cell was marked, every cell's factor: the bytes a cell-per-cell mask held. A run of n zero
  // bytes only multiplies by the prime n times (h ^ 0 = h), so the unmarked tiles cost a power.
  constexpr std::uint64_t kPrime = 1099511628211ull;
  std::uint64_t h = 1469598103934665603ull;
  const auto mix = [&](const void* data, std::size_t n) {
    const auto* p = static_cast<const unsigned char*>(data);
    for (std::size_t k = 0; k < n; ++k) h = (h ^ p[k]) * kPrime;
  };
  const auto zeros = [&](std::uint64_t n) {
    std::uint64_t f = 1, b = kPrime;
    for (; n; n >>= 1, b *= b)
      if (n & 1) f *= b;
    h *= f;
  };
  mix(&rows_, sizeof rows_);
  mix(&cols_, sizeof cols_);
  const std::uint8_t allowed = has_allowed_;
  mix(&allowed, 1);
  // per row, the runs of each tile column: a marked tile's row slice, or zeros
  const auto each_row_run = [&](std::size_t bytes_per_cell, const auto& pool) {
    std::uint64_t pending = 0;  // zero bytes not yet mixed
    for (int r = 0; r < rows_; ++r)
      for (int tc = 0; tc < tile_cols_; ++tc) {
        const int c0 = tc << kTileShift, n = std::min(kTile, cols_ - c0);
        const std::int32_t t = tile_of_[tile_index(r, c0)];
        if (t < 0) {
          pending += static_cast<std::uint64_t>(n) * bytes_per_cell;
          continue;
        }
        zeros(pending);
        pending = 0;
        mix(pool.data() + static_cast<std::size_t>(t) * kTileCells + in_tile(r, c0), static_cast<std::size_t>(n) * bytes_per_cell);
      }
    zeros(pending);
  };
  each_row_run(1, flag_pool_);
  if (!avoid_pool_.empty()) each_row_run(sizeof(float), avoid_pool_);
  return h == 0 ? 1 : h;
}

}  // namespace trg
