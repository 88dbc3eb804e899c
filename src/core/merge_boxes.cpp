// Merging near boxes with an R-tree (Boost.Geometry): see merge_boxes.hpp.
#include "merge_boxes.hpp"

// Boost 1.74 (Debian 12): Boost.Geometry includes a Boost.Math header that prints a deprecation
// note about a header of its own on every build
#define BOOST_ALLOW_DEPRECATED_HEADERS
#include <boost/geometry.hpp>
#include <boost/geometry/index/rtree.hpp>

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <iterator>
#include <utility>

namespace trg::detail {

namespace {
namespace bg = boost::geometry;
namespace bgi = boost::geometry::index;
using BPoint = bg::model::point<double, 2, bg::cs::cartesian>;
using BBox = bg::model::box<BPoint>;
using Item = std::pair<BBox, std::size_t>;  // a group's box and its index in `groups`

bool usable(const Box& b) {
  return std::isfinite(b.x0) && std::isfinite(b.y0) && std::isfinite(b.x1) && std::isfinite(b.y1) && b.x0 <= b.x1 && b.y0 <= b.y1;
}
BBox to_bbox(const Box& b) { return BBox(BPoint(b.x0, b.y0), BPoint(b.x1, b.y1)); }
Box to_box(const BBox& b) { return {b.min_corner().get<0>(), b.min_corner().get<1>(), b.max_corner().get<0>(), b.max_corner().get<1>()}; }
// within gap, with the sums of the plain test in both directions: b.x0 - gap <= c.x1 rounds
// otherwise than b.x0 <= c.x1 + gap, and a one-sided window joined boxes exactly gap apart
// or not depending on which of the two looked
bool near(const Box& a, const Box& b, double gap) {
  return a.x0 <= b.x1 + gap && b.x0 <= a.x1 + gap && a.y0 <= b.y1 + gap && b.y0 <= a.y1 + gap;
}
// the tree's window for near(b, .): b grown by gap and by a slack of a few roundings (1e-15 of
// the magnitudes, ~4.5 units in the last place), so that it holds every box near b
BBox window(const Box& b, double gap) {
  const auto lo = [&](double v) { return (v - gap) - 1e-15 * (std::abs(v) + std::abs(gap)); };
  const auto hi = [&](double v) { return (v + gap) + 1e-15 * (std::abs(v) + std::abs(gap)); };
  return BBox(BPoint(lo(b.x0), lo(b.y0)), BPoint(hi(b.x1), hi(b.y1)));
}
}  // namespace

std::vector<Box> merge_near(const std::vector<Box>& boxes, double gap) {
  const std::size_t n = boxes.size();
  if (n < 2 || std::isnan(gap)) return boxes;  // nothing is within a NaN gap
  struct Group {
    Box box;
    std::size_t first;  // index in `boxes` of the group's first box
    bool alive;
  };
  std::vector<Group> groups;
  groups.reserve(2 * n);
  std::vector<Item> items;
  items.reserve(n);
  for (std::size_t k = 0; k < n; ++k) {
    const Box& b = boxes[k];
    groups.push_back({b, k, true});
    // a box that is not finite and ordered (x0 <= x1, y0 <= y1) is near nothing and stays as it
    // is: the tree's geometry needs boxes (ZoneMask::difference gives only such boxes)
    if (usable(b)) items.emplace_back(to_bbox(b), k);
  }
  bgi::rtree<Item, bgi::rstar<16>> tree(items.begin(), items.end());  // packed bulk load
  // every group is looked at once, and again each time it grows; a group near none is done
  // until another grows into its reach
  std::vector<std::size_t> work(n);
  for (std::size_t k = 0; k < n; ++k) work[k] = n - 1 - k;  // pops in the boxes' order
  std::vector<Item> found;
  while (!work.empty()) {
    const std::size_t gi = work.back();
    work.pop_back();
    if (!groups[gi].alive || !usable(groups[gi].box)) continue;
    const Box b = groups[gi].box;
    // the others near b (boundaries count: closed intervals)
    found.clear();
    tree.query(bgi::intersects(window(b, gap)) && bgi::satisfies([&](const Item& it) { return it.second == gi || near(b, to_box(it.first), gap); }),
               std::back_inserter(found));
    // b itself is among them unless gap < 0 makes its window smaller than it
    const bool self = std::any_of(found.begin(), found.end(), [&](const Item& it) { return it.second == gi; });
    if (found.size() == (self ? 1u : 0u)) continue;
    if (!self) found.emplace_back(to_bbox(b), gi);
    Group joined{b, groups[gi].first, true};
    for (const Item& it : found) {
      Group& o = groups[it.second];
      joined.box = {std::min(joined.box.x0, o.box.x0), std::min(joined.box.y0, o.box.y0), std::max(joined.box.x1, o.box.x1),
                    std::max(joined.box.y1, o.box.y1)};
      joined.first = std::min(joined.first, o.first);
      o.alive = false;
      tree.remove(it);
    }
    const std::size_t id = groups.size();
    groups.push_back(joined);
    tree.insert(Item(to_bbox(joined.box), id));
    work.push_back(id);
  }
  std::vector<const Group*> left;
  for (const Group& g : groups)
    if (g.alive) left.push_back(&g);
  std::sort(left.begin(), left.end(), [](const Group* a, const Group* b) { return a->first < b->first; });
  std::vector<Box> out;
  out.reserve(left.size());
  for (const Group* g : left) out.push_back(g->box);
  return out;
}

}  // namespace trg::detail
