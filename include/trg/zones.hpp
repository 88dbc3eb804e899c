// trg: keep-out zones, allowed areas and avoid zones, rasterised onto a map's grid (issue 16).
// The core only reads the cells; polygons and raster masks are turned into a ZoneMask by the
// I/O layer (trg::io::load_zones: OGR polygons rasterised with all touched cells, any GDAL
// raster resampled onto the grid).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "trg/terrain.hpp"

namespace trg {

/// The kinds of zone (Params-free: the zones are data, given with the map).
enum class ZoneKind : std::uint8_t {
  KeepOut,  ///< never: no node circle or edge ellipse may meet it
  Allowed,  ///< only inside: with one or more allowed areas, everything outside them is forbidden
  Avoid,    ///< "prefer not": an edge's eq. 7 cost is multiplied by 1 + factor x (share of its length inside)
};

/// One name for each kind, the same in every input and output: "keep_out", "allowed", "avoid".
const char* to_string(ZoneKind k);

/// Zones on a map's grid: per cell whether it is in a keep-out zone, in an allowed area, and
/// its avoid factor (the largest of the avoid zones covering it; 0 outside them).
class ZoneMask {
 public:
  /// No zones.
  ZoneMask() = default;
  /// The grid of `map` (its rows, columns, resolution and corner), no zones on it yet.
  explicit ZoneMask(const ElevationMap& map);

  /// True when no cell holds a zone of any kind.
  bool empty() const { return keep_out_cells_ == 0 && allowed_cells_ == 0 && avoid_cells_ == 0 && !has_allowed_; }
  int rows() const { return rows_; }
  int cols() const { return cols_; }
  /// True when the mask lies on the grid of `map` (same size, resolution and corner).
  bool fits(const ElevationMap& map) const;

  /// Marks cell (row, col) as in a zone of `kind` (factor: for Avoid, > 0). An Allowed mark
  /// makes the mask one with allowed areas even when it is the only cell.
  void mark(int row, int col, ZoneKind kind, float factor = 0.0f);

  /// The cell is forbidden: in a keep-out zone, or outside every allowed area when there are
  /// allowed areas. Cells off the grid are forbidden when there are allowed areas.
  bool forbidden(int row, int col) const {
    if (row < 0 || col < 0 || row >= rows_ || col >= cols_) return has_allowed_;
    const std::uint8_t f = flag(row, col);
    return (f & kKeepOutBit) || (has_allowed_ && !(f & kAllowedBit));
  }
  /// The avoid factor of a cell (0 outside every avoid zone and off the grid).
  float avoid(int row, int col) const {
    if (avoid_cells_ == 0 || !in(row, col)) return 0.0f;
    const std::int32_t t = tile_of_[tile_index(row, col)];
    return t < 0 ? 0.0f : avoid_pool_[static_cast<std::size_t>(t) * kTileCells + in_tile(row, col)];
  }
  bool keep_out(int row, int col) const { return in(row, col) && (flag(row, col) & kKeepOutBit); }
  bool allowed(int row, int col) const { return in(row, col) && (flag(row, col) & kAllowedBit); }
  bool has_allowed() const { return has_allowed_; }
  bool has_avoid() const { return avoid_cells_ > 0; }
  std::size_t keep_out_cells() const { return keep_out_cells_; }
  std::size_t allowed_cells() const { return allowed_cells_; }
  std::size_t avoid_cells() const { return avoid_cells_; }

  /// Where this mask and `other` differ (for the re-check after a zone change): one box [m]
  /// per 8-connected group of the storage tiles holding differing cells, each the smallest box
  /// of those cells; none when the masks do not differ; the whole map when allowed areas appear
  /// or go. Both on one grid (or `other` default-constructed). Work: the tiles either mask has
  /// marked, so two small zones far apart give two small boxes, not the map between them.
  std::vector<Box> difference(const ZoneMask& other, const ElevationMap& map) const;
  /// As difference(), the regions of the cells that `before` forbade and this mask does not
  /// (the ground a zone change gives the robot); the whole map when `before` had allowed areas
  /// and this mask has none.
  std::vector<Box> freed(const ZoneMask& before, const ElevationMap& map) const;
  /// A 64-bit signature of the zones (FNV-1a over the cells), 0 for no zones: graph files
  /// record it and refuse a plan whose zones differ.
  std::uint64_t signature() const;

 private:
  static constexpr std::uint8_t kKeepOutBit = 1, kAllowedBit = 2, kAvoidBit = 4;
  /// The regions (see difference()) of the cells where pred(row, col) holds, looking only in
  /// the tiles this mask or `other` has marked.
  template <class Pred>
  std::vector<Box> regions_where(const ZoneMask& other, const ElevationMap& map, Pred pred) const;
  // Storage in tiles of kTile x kTile cells, allocated when a cell of theirs is first marked: a
  // mask costs its marked tiles, not the map (a 10 m zone on a 400 m map at 5 cm: 25 tiles, where
  // a cell per cell mask was 64 MB to allocate, zero and copy on every change).
  static constexpr int kTileShift = 6, kTile = 1 << kTileShift;
  static constexpr std::size_t kTileCells = static_cast<std::size_t>(kTile) * kTile;
  bool in(int r, int c) const { return r >= 0 && c >= 0 && r < rows_ && c < cols_; }
  std::size_t tile_index(int r, int c) const {
    return static_cast<std::size_t>(r >> kTileShift) * tile_cols_ + static_cast<std::size_t>(c >> kTileShift);
  }
  static std::size_t in_tile(int r, int c) {
    return static_cast<std::size_t>(r & (kTile - 1)) * kTile + static_cast<std::size_t>(c & (kTile - 1));
  }
  /// The flags of an on-grid cell (0 in a tile never marked).
  std::uint8_t flag(int r, int c) const {
    const std::int32_t t = tile_of_[tile_index(r, c)];
    return t < 0 ? 0 : flag_pool_[static_cast<std::size_t>(t) * kTileCells + in_tile(r, c)];
  }
  int rows_ = 0, cols_ = 0, tile_cols_ = 0;
  double resolution_ = 0.0, x_min_ = 0.0, y_max_ = 0.0;
  std::vector<std::int32_t> tile_of_;     // per tile its slot in the pools, -1: nothing marked
  std::vector<std::uint8_t> flag_pool_;   // kTileCells flags per allocated tile
  std::vector<float> avoid_pool_;         // kTileCells factors per allocated tile, once an avoid cell is marked
  bool has_allowed_ = false;
  std::size_t keep_out_cells_ = 0, allowed_cells_ = 0, avoid_cells_ = 0;
};

}  // namespace trg
