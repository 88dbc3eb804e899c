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
  if (row_lo_ > row_hi_) {
    row_lo_ = row_hi_ = row;
    col_lo_ = col_hi_ = col;
  } else {
    row_lo_ = std::min(row_lo_, row), row_hi_ = std::max(row_hi_, row);
    col_lo_ = std::min(col_lo_, col), col_hi_ = std::max(col_hi_, col);
  }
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

Box ZoneMask::difference(const ZoneMask& other, const ElevationMap& map) const {
  Box b{std::numeric_limits<double>::infinity(), std::numeric_limits<double>::infinity(),
        -std::numeric_limits<double>::infinity(), -std::numeric_limits<double>::infinity()};
  const auto cell_at = [&](const ZoneMask& z, int r, int c) -> std::pair<std::uint8_t, float> {
    if (!z.in(r, c)) return {0, 0.0f};
    return {z.flag(r, c), z.avoid(r, c)};
  };
  // with allowed areas appearing or going, every cell outside them changes meaning
  if (has_allowed_ != other.has_allowed_) return {map.x_min(), map.y_min(), map.x_max(), map.y_max()};
  // outside both masks' marked extents every cell is unmarked in both: compare only within them
  int r0 = map.rows(), r1 = -1, c0 = map.cols(), c1 = -1;
  for (const ZoneMask* z : {this, &other})
    if (z->row_lo_ <= z->row_hi_) {
      r0 = std::min(r0, z->row_lo_), r1 = std::max(r1, z->row_hi_);
      c0 = std::min(c0, z->col_lo_), c1 = std::max(c1, z->col_hi_);
    }
  r0 = std::max(r0, 0), r1 = std::min(r1, map.rows() - 1), c0 = std::max(c0, 0), c1 = std::min(c1, map.cols() - 1);
  for (int r = r0; r <= r1; ++r)
    for (int c = c0; c <= c1; ++c) {
      if (cell_at(*this, r, c) == cell_at(other, r, c)) continue;
      const Point2 p = map.center_of({r, c});
      const double h = 0.5 * map.resolution();
      b = {std::min(b.x0, p.x - h), std::min(b.y0, p.y - h), std::max(b.x1, p.x + h), std::max(b.y1, p.y + h)};
    }
  return b;
}

Box ZoneMask::freed(const ZoneMask& before, const ElevationMap& map) const {
  Box b{std::numeric_limits<double>::infinity(), std::numeric_limits<double>::infinity(),
        -std::numeric_limits<double>::infinity(), -std::numeric_limits<double>::infinity()};
  // the allowed areas gone: all ground outside them is given back
  if (before.has_allowed_ && !has_allowed_) return {map.x_min(), map.y_min(), map.x_max(), map.y_max()};
  // otherwise a freed cell is marked in one of the masks (an unmarked cell is forbidden in both
  // or in neither when allowed areas stay, and before forbade it only by a mark when it had none)
  int r0 = map.rows(), r1 = -1, c0 = map.cols(), c1 = -1;
  for (const ZoneMask* z : {this, &before})
    if (z->row_lo_ <= z->row_hi_) {
      r0 = std::min(r0, z->row_lo_), r1 = std::max(r1, z->row_hi_);
      c0 = std::min(c0, z->col_lo_), c1 = std::max(c1, z->col_hi_);
    }
  r0 = std::max(r0, 0), r1 = std::min(r1, map.rows() - 1), c0 = std::max(c0, 0), c1 = std::min(c1, map.cols() - 1);
  const double h = 0.5 * map.resolution();
  for (int r = r0; r <= r1; ++r)
    for (int c = c0; c <= c1; ++c) {
      if (!before.forbidden(r, c) || forbidden(r, c)) continue;
      const Point2 p = map.center_of({r, c});
      b = {std::min(b.x0, p.x - h), std::min(b.y0, p.y - h), std::max(b.x1, p.x + h), std::max(b.y1, p.y + h)};
    }
  return b;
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
