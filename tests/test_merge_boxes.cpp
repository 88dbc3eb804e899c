// detail::merge_near (graph management's re-check regions) against the plain process it
// replaces: join any two boxes that come within gap of each other, pass after pass, until none do.
#include <gtest/gtest.h>

#include <algorithm>
#include <limits>
#include <random>
#include <vector>

#include "core/merge_boxes.hpp"

namespace {
using trg::Box;

bool near(const Box& a, const Box& b, double gap) {
  return a.x0 <= b.x1 + gap && b.x0 <= a.x1 + gap && a.y0 <= b.y1 + gap && b.y0 <= a.y1 + gap;
}

// The plain process: every pass joins the first near pair it finds, in index order, until none
// is left; the groups keep the order of their first boxes.
std::vector<Box> plain_merge(std::vector<Box> b, double gap) {
  for (bool joined = true; joined;) {
    joined = false;
    for (std::size_t i = 0; i < b.size() && !joined; ++i)
      for (std::size_t j = i + 1; j < b.size(); ++j)
        if (near(b[i], b[j], gap)) {
          b[i] = {std::min(b[i].x0, b[j].x0), std::min(b[i].y0, b[j].y0), std::max(b[i].x1, b[j].x1), std::max(b[i].y1, b[j].y1)};
          b.erase(b.begin() + static_cast<std::ptrdiff_t>(j));
          joined = true;
          break;
        }
  }
  return b;
}

void expect_same(const std::vector<Box>& got, const std::vector<Box>& want) {
  ASSERT_EQ(got.size(), want.size());
  for (std::size_t k = 0; k < got.size(); ++k) {
    EXPECT_EQ(got[k].x0, want[k].x0) << "box " << k;
    EXPECT_EQ(got[k].y0, want[k].y0) << "box " << k;
    EXPECT_EQ(got[k].x1, want[k].x1) << "box " << k;
    EXPECT_EQ(got[k].y1, want[k].y1) << "box " << k;
  }
}
}  // namespace

TEST(MergeNear, GivesWhatThePlainProcessGivesOnRandomBoxes) {
  std::mt19937_64 rng(7);
  int multi = 0;
  for (int trial = 0; trial < 300; ++trial) {
    const int n = 1 + static_cast<int>(rng() % 60);
    const double span = 5.0 + static_cast<double>(rng() % 200);
    std::uniform_real_distribution<double> at(0.0, span), size(0.0, 3.0);
    std::vector<Box> boxes;
    for (int k = 0; k < n; ++k) {
      const double x = at(rng), y = at(rng);
      // some on a grid, so that edges meet exactly at the gap
      const bool grid = rng() % 3 == 0;
      const double gx = grid ? std::floor(x) : x, gy = grid ? std::floor(y) : y;
      boxes.push_back({gx, gy, gx + (grid ? 0.5 : size(rng)), gy + (grid ? 0.5 : size(rng))});
    }
    const double gap = (rng() % 4 == 0) ? 0.5 : 0.1 * static_cast<double>(rng() % 20);
    const std::vector<Box> want = plain_merge(boxes, gap);
    multi += want.size() > 1 && want.size() < boxes.size();
    SCOPED_TRACE("trial " + std::to_string(trial));
    expect_same(trg::detail::merge_near(boxes, gap), want);
  }
  EXPECT_GT(multi, 50);  // the cases joined some boxes and left others apart
}

TEST(MergeNear, BoxesExactlyTheGapApartOnAMapGridJoinAsInThePlainProcess) {
  // the boxes of ZoneMask::difference lie on the map's cells (x_min + col * res) and the gap is
  // 4 reach: edges exactly the gap apart are common, and b.x0 - gap <= c.x1 rounds otherwise
  // than b.x0 <= c.x1 + gap. Found by an attack pass: the R-tree's one-sided window joined two
  // boxes the plain test keeps apart (y: -5.35 - 2.6 <= -7.95 but -5.35 > -7.95 + 2.6) ...
  expect_same(trg::detail::merge_near({{0, -5.3500000000000005, 1, -4.3500000000000005}, {0, -8.9500000000000011, 1, -7.9500000000000011}},
                                      2.6000000000000001),
              plain_merge({{0, -5.3500000000000005, 1, -4.3500000000000005}, {0, -8.9500000000000011, 1, -7.9500000000000011}},
                          2.6000000000000001));
  // ... and left two near ones apart: the union on the right missed the box to its left
  const std::vector<Box> apart{{7.2200000000000015, -2.6799999999999997, 7.5200000000000005, -2.1799999999999997},
                               {4.8200000000000012, -0.37999999999999989, 4.9200000000000008, -0.17999999999999972},
                               {9.9200000000000017, 3.2200000000000015, 10.220000000000002, 3.7200000000000015},
                               {12.520000000000003, 1.2200000000000006, 12.920000000000002, 1.7199999999999998}};
  expect_same(trg::detail::merge_near(apart, 2.4000000000000004), plain_merge(apart, 2.4000000000000004));
  ASSERT_EQ(plain_merge(apart, 2.4000000000000004).size(), 1u);
  // and at random: boxes of cells of maps with odd origins, gaps of 4 reach (and some < 0)
  std::mt19937_64 rng(3);
  for (int trial = 0; trial < 3000; ++trial) {
    const double res = rng() % 2 ? 0.1 : 0.05, origin = -7.35 + 0.01 * static_cast<double>(rng() % 100);
    const double gap = (trial % 10 == 9 ? -0.5 : 4.0) * 0.1 * static_cast<double>(1 + rng() % 10);
    std::vector<Box> boxes;
    for (int k = 0, n = 2 + static_cast<int>(rng() % 30); k < n; ++k) {
      const int c = static_cast<int>(rng() % 200), r = static_cast<int>(rng() % 200);
      const int w = 1 + static_cast<int>(rng() % 5), h = 1 + static_cast<int>(rng() % 5);
      boxes.push_back({origin + res * c, origin + res * r, origin + res * (c + w), origin + res * (r + h)});
    }
    SCOPED_TRACE("trial " + std::to_string(trial));
    expect_same(trg::detail::merge_near(boxes, gap), plain_merge(boxes, gap));
  }
}

TEST(MergeNear, ANaNGapJoinsNothing) {
  const std::vector<Box> boxes{{0, 0, 1, 1}, {0.5, 0.5, 6, 6}, {100, 100, 101, 101}};
  expect_same(trg::detail::merge_near(boxes, std::numeric_limits<double>::quiet_NaN()), boxes);
}

TEST(MergeNear, AChainJoinsIntoOneBoxAndFarBoxesStayApart) {
  // a chain along x: each box near only the next; and a box far from it
  std::vector<Box> boxes;
  for (int k = 0; k < 2000; ++k) boxes.push_back({3.0 * k, 0.0, 3.0 * k + 1.0, 1.0});
  boxes.push_back({0.0, 100.0, 1.0, 101.0});
  const std::vector<Box> out = trg::detail::merge_near(boxes, 2.0);
  ASSERT_EQ(out.size(), 2u);
  EXPECT_EQ(out[0].x0, 0.0);
  EXPECT_EQ(out[0].x1, 3.0 * 1999 + 1.0);
  EXPECT_EQ(out[1].y0, 100.0);
  // just over the gap: nothing joins
  EXPECT_EQ(trg::detail::merge_near(boxes, 1.999).size(), boxes.size());
}

TEST(MergeNear, ASpiralWhereEachBoxIsNearOnlyTheUnionBeforeItBecomesOneBox) {
  // box k lies just outside the union of boxes 0..k-1 (one side after the other, growing), and
  // is near no single earlier box but that union: the plain process needs one pass per box
  std::vector<Box> boxes{{0.0, 0.0, 1.0, 1.0}};
  Box u = boxes[0];
  const double gap = 0.5;
  for (int k = 1; k < 3000; ++k) {
    Box b;
    switch (k % 4) {
      case 0: b = {u.x1 + 0.4, u.y0, u.x1 + 0.9, u.y0 + 0.1}; break;  // east, at the bottom
      case 1: b = {u.x1 - 0.1, u.y1 + 0.4, u.x1, u.y1 + 0.9}; break;  // north, at the right
      case 2: b = {u.x0 - 0.9, u.y1 - 0.1, u.x0 - 0.4, u.y1}; break;  // west, at the top
      default: b = {u.x0, u.y0 - 0.9, u.x0 + 0.1, u.y0 - 0.4}; break; // south, at the left
    }
    boxes.push_back(b);
    u = {std::min(u.x0, b.x0), std::min(u.y0, b.y0), std::max(u.x1, b.x1), std::max(u.y1, b.y1)};
  }
  const std::vector<Box> out = trg::detail::merge_near(boxes, gap);
  ASSERT_EQ(out.size(), 1u);
  EXPECT_EQ(out[0].x0, u.x0);
  EXPECT_EQ(out[0].y0, u.y0);
  EXPECT_EQ(out[0].x1, u.x1);
  EXPECT_EQ(out[0].y1, u.y1);
  // the first 200 boxes: the same as the plain process
  const std::vector<Box> head(boxes.begin(), boxes.begin() + 200);
  expect_same(trg::detail::merge_near(head, gap), plain_merge(head, gap));
}

TEST(MergeNear, BoxesThatAreNotBoxesAreNearNothingAndComeBackAsTheyAre) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const std::vector<Box> boxes{{0, 0, 1, 1}, {nan, 0, 1, 1}, {1.5, 0, 2, 1}, {5, 5, 4, 6}, {0.5, 0.5, 0.6, 0.6}};
  const std::vector<Box> out = trg::detail::merge_near(boxes, 1.0);
  ASSERT_EQ(out.size(), 3u);
  EXPECT_EQ(out[0].x1, 2.0);  // 0, 2 and 4 joined
  EXPECT_TRUE(std::isnan(out[1].x0));
  EXPECT_EQ(out[2].x0, 5.0);  // the inverted box, as it was
  EXPECT_TRUE(trg::detail::merge_near({}, 1.0).empty());
}
