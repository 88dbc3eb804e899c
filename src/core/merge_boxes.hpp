// trg: merging boxes that come near each other (the re-check windows of graph management).
// Internal to the core; declared here so that the tests can hold it to a plain reference.
#pragma once

#include <vector>

#include "trg/terrain.hpp"

namespace trg::detail {

/// Boxes that come within `gap` of each other (closed intervals: their x ranges and their y
/// ranges each within gap) are replaced by their union (bounding box), until no two are: the
/// groups are those the plain process gives (join any near pair, repeat), in the order of each
/// group's first box in `boxes`. O(n log n) with an R-tree: every join removes a box, and only a
/// box that grew is looked at again, so a chain or a spiral of n boxes costs n joins, not n passes.
/// A box that is not finite with x0 <= x1 and y0 <= y1 is near nothing and comes back as it is;
/// a NaN gap joins nothing. Near is the plain test (a.x0 <= b.x1 + gap, ...) both ways round.
/// Boxes piled on one another cost more: up to n^2 / 2 node visits when all n cover one point
/// (the tree searches every node that covers a box it removes; 80,000 such boxes ~1.2 s).
std::vector<Box> merge_near(const std::vector<Box>& boxes, double gap);

}  // namespace trg::detail
