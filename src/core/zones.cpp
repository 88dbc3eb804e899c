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
      resolution_(map.resolution()),
      x_min_(map.x_min()),
      y_max_(map.y_max()),
      flags_(static_cast<std::size_t>(map.rows()) * map.cols(), 0) {}

bool ZoneMask::fits(const ElevationMap& map) const {
  const double tol = 1e-9 * std::max(1.0, map.resolution());
  return rows_ == map.rows() && cols_ == map.cols() && std::abs(resolution_ - map.resolution()) <= tol &&
         std::abs(x_min_ - map.x_min()) <= 1e-6 && std::abs(y_max_ - map.y_max()) <= 1e-6;
}

void ZoneMask::mark(int row, int col, ZoneKind kind, float factor) {
  if (!in(row, col)) throw std::invalid_argument("ZoneMask::mark: cell off the grid");
  std::uint8_t& f = flags_[idx(row, col)];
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
      if (!(factor > 0.0f) || !std::isfinite(factor)) throw std::invalid_argument("ZoneMask::mark: an avoid factor must be > 0");
      if (avoid_.empty()) avoid_.assign(flags_.size(), 0.0f);
      if (!(f & kAvoidBit)) ++avoid_cells_;
      f |= kAvoidBit;
      float& a = avoid_[idx(row, col)];
      a = std::max(a, factor);
      break;
    }
  }
}

Box ZoneMask::difference(const ZoneMask& other, const ElevationMap& map) const {
  Box b{std::numeric_limits<double>::infinity(), std::numeric_limits<double>::infinity(),
        -std::numeric_limits<double>::infinity(), -std::numeric_limits<double>::infinity()};
  const auto cell_at = [&](const ZoneMask& z, int r, int c) -> std::pair<std::uint8_t, float> {
    if (z.flags_.empty()) return {0, 0.0f};
    return {z.flags_[z.idx(r, c)], z.avoid_.empty() ? 0.0f : z.avoid_[z.idx(r, c)]};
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
  std::uint64_t h = 1469598103934665603ull;
  const auto mix = [&](const void* data, std::size_t n) {
    const auto* p = static_cast<const unsigned char*>(data);
    for (std::size_t k = 0; k < n; ++k) h = (h ^ p[k]) * 1099511628211ull;
  };
  mix(&rows_, sizeof rows_);
  mix(&cols_, sizeof cols_);
  const std::uint8_t allowed = has_allowed_;
  mix(&allowed, 1);
  mix(flags_.data(), flags_.size());
  if (!avoid_.empty()) mix(avoid_.data(), avoid_.size() * sizeof(float));
  return h == 0 ? 1 : h;
}

}  // namespace trg
