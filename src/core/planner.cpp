// Risk-aware A* on the TRG (paper Sec. III-D, eq. 7).
#include "trg/planner.hpp"

#include "huge_pages.hpp"

#include <algorithm>
#include <atomic>
#include <initializer_list>
#include <bit>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <new>
#include <functional>
#include <limits>
#include <queue>
#include <string>
#include <utility>

namespace trg {

const char* to_string(PlanStatus s) {
  switch (s) {
    case PlanStatus::Found: return "found";
    case PlanStatus::NoPath: return "no_path";
    case PlanStatus::StartOffMap: return "start_off_map";
    case PlanStatus::GoalOffMap: return "goal_off_map";
    case PlanStatus::StartUnknown: return "start_unknown";
    case PlanStatus::GoalUnknown: return "goal_unknown";
    case PlanStatus::StartNotStandable: return "start_not_standable";
    case PlanStatus::GoalNotStandable: return "goal_not_standable";
    case PlanStatus::StartNotOnGraph: return "start_not_on_graph";
    case PlanStatus::GoalNotOnGraph: return "goal_not_on_graph";
    case PlanStatus::InvalidRequest: return "invalid_request";
    case PlanStatus::StartInZone: return "start_in_zone";
    case PlanStatus::GoalInZone: return "goal_in_zone";
  }
  return "?";
}

const char* describe(PlanStatus s) {
  switch (s) {
    case PlanStatus::Found: return "found";
    case PlanStatus::NoPath: return "no path";
    case PlanStatus::StartOffMap: return "start off map";
    case PlanStatus::GoalOffMap: return "goal off map";
    case PlanStatus::StartUnknown: return "start on unknown terrain";
    case PlanStatus::GoalUnknown: return "goal on unknown terrain";
    case PlanStatus::StartNotStandable: return "start not standable";
    case PlanStatus::GoalNotStandable: return "goal not standable";
    case PlanStatus::StartNotOnGraph: return "start not on graph";
    case PlanStatus::GoalNotOnGraph: return "goal not on graph";
    case PlanStatus::InvalidRequest: return "invalid request";
    case PlanStatus::StartInZone: return "start in a keep-out zone or outside the allowed area";
    case PlanStatus::GoalInZone: return "goal in a keep-out zone or outside the allowed area";
  }
  return "?";
}

namespace {
std::string at(Point2 p) {
  char buf[96];
  std::snprintf(buf, sizeof buf, " at (%.3f, %.3f)", p.x, p.y);
  return buf;
}

/// Why a point on the map counts as off it.
std::string edge_note(bool footprint_off_map) {
  return footprint_off_map ? ": the robot's circle (r_robot) reaches past the map's edge, which is not known ground" : "";
}

double dist3(const Point3& a, const Point3& b) {
  const double dx = a.x - b.x, dy = a.y - b.y, dz = a.z - b.z;
  return std::sqrt(dx * dx + dy * dy + dz * dz);
}

/// f as an unsigned integer in the same order as f (for every f but NaN; -0 counts as +0).
std::uint64_t order_bits(double f) {
  const std::uint64_t b = std::bit_cast<std::uint64_t>(f + 0.0);
  return b ^ ((std::uint64_t{0} - (b >> 63)) | (std::uint64_t{1} << 63));  // flip negatives
}

/// Position of cell (x, y) along the Hilbert curve that fills a 2^bits x 2^bits grid.
std::uint32_t hilbert_index(std::uint32_t x, std::uint32_t y, int bits) {
  std::uint32_t d = 0;
  for (int i = bits - 1; i >= 0; --i) {
    const std::uint32_t rx = (x >> i) & 1u, ry = (y >> i) & 1u;
    d += ((3u * rx) ^ ry) << (2 * i);
    // rotate the quadrant (without branches: the bits are random)
    const std::uint32_t flip = (0u - (rx & (ry ^ 1u))) & ((1u << i) - 1u);  // rx = 1, ry = 0
    x ^= flip;
    y ^= flip;
    const std::uint32_t swap = (x ^ y) & (0u - (ry ^ 1u));  // ry = 0
    x ^= swap;
    y ^= swap;
  }
  return d;
}

// Open list entry, ordered by (f, graph node index): ties resolve as with the graph's own
// numbering, whatever the slot order. f_bits is f mapped to an integer of the same order.
struct OpenEntry {
  std::uint64_t f_bits;
  std::uint32_t node;  ///< graph node index
  std::uint32_t slot;
};
bool comes_first(const OpenEntry& a, const OpenEntry& b) {
  return (a.f_bits < b.f_bits) | ((a.f_bits == b.f_bits) & (a.node < b.node));
}
// fills the open list past its end; comes after every real entry
constexpr OpenEntry kSentinel{~std::uint64_t{0}, ~std::uint32_t{0}, 0};

// Slots come in pages of kPageSlots: a graph change rebuilds only the pages it touches.
constexpr int kPageBits = 10;
constexpr int kPageSlots = 1 << kPageBits;
constexpr int kPageMask = kPageSlots - 1;
}  // namespace

// The search runs on a compact copy of the usable part of the graph: its nodes ("slots") are
// the graph's non-Invalid nodes, numbered along a Hilbert curve over their positions when the
// copy is made whole, so that nodes near each other on the terrain are near each other in
// memory, and cut into pages of kPageSlots slots, each with its own arc arrays (CSR). A version
// is never changed once made, so any number of queries read it at once. A graph change makes
// the next version from the graph's change journal: it shares every page the change did not
// touch and rebuilds the others; nodes that become usable get new slots at the end. When the
// journal does not reach back, or the change (or the slots added since the last whole copy)
// is large, the next version is made whole.
struct Planner::SearchGraph {
  struct Place {  // per slot; read when the heuristic of the slot is needed
    double x, y, z;
    int node;  ///< graph node index, -1 for a slot no longer in use
  };
  struct ArcData {
    double d;  ///< edge length [m] times 1 + its avoid factor (eq. 7's cost is d (Gamma w + 1) of these)
    double w;  ///< edge risk weight
  };
  struct Page {
    int size = 0;                       // slots in this page (kPageSlots but in the last page)
    Place place[kPageSlots];            // per slot (inline: one load fewer in the heuristic)
    int first_arc[kPageSlots + 1];      // local slot -> its first arc
    const int* arc_to = nullptr;        // arc -> head slot (first_arc[size] arcs)
    const ArcData* arc_data = nullptr;  // (both in the page's own storage or the whole copy's)
    int arcs() const { return first_arc[size]; }
  };
  struct SlotPage {  // graph node -> slot (-1: none) for kPageSlots consecutive nodes
    int slot[kPageSlots];
  };
  // The pages and arcs of a whole copy in three arrays, shared by the versions patched from
  // it. A page no version holds any more gives its part back (a patch replaced it), unless the
  // whole copy is going anyway (`dropping`: one syscall per page for memory about to be freed).
  struct Arena {
    std::vector<Page> pages;
    std::vector<int> to;
    std::vector<ArcData> data;
    std::atomic<int> alive{0};  // pages still held
    std::atomic<bool> dropping{false};
  };

  std::uint64_t lineage = 0, revision = 0;
  std::uint64_t numbering = 0;  // the whole copy this version descends from: its slots mean the same nodes
  int slots = 0;            // slots in use or retired
  int nodes = 0;            // graph nodes slot_of covers
  int appended = 0;         // slots added by patches since the copy was made whole
  std::uint64_t patches = 0;  // versions since the copy was made whole
  std::vector<std::shared_ptr<const Page>> pages;
  std::vector<const Page*> page_ptr;  // pages[k].get(), for the search's inner loop
  std::vector<std::shared_ptr<const SlotPage>> slot_of;
  std::weak_ptr<Arena> arena;  // of the whole copy this version descends from (its pages hold it)

  int slot(int node) const { return slot_of[node >> kPageBits]->slot[node & kPageMask]; }
  const Place& place(int s) const { return pages[s >> kPageBits]->place[s & kPageMask]; }

  /// The whole graph, in Hilbert order.
  explicit SearchGraph(const Graph& g);
  ~SearchGraph();
  SearchGraph(const SearchGraph&) = delete;
  SearchGraph& operator=(const SearchGraph&) = delete;
  /// The next version of `old` for graph `g`, rebuilding the pages of the slots of `changed`;
  /// nullptr when a whole copy is the better choice.
  static std::shared_ptr<const SearchGraph> patched(const SearchGraph& old, const Graph& g, std::vector<int>& changed);

 private:
  SearchGraph() = default;
  /// Arcs page p would hold (node per slot from `node_of`).
  int count_arcs(const Graph& g, int p, const int* node_of) const;
  /// Fills `page` as page p from the graph: positions and arcs of its slots (node per slot from
  /// `node_of`), the arcs into `to` and `data` (count_arcs() of them).
  void fill_page(const Graph& g, int p, const int* node_of, Page& page, int* to, ArcData* data) const;
  /// Replaces page p by a page of its own (a patch).
  void rebuild_page(const Graph& g, int p, const std::vector<int>& node_of);
  void index_pages() {
    page_ptr.resize(pages.size());
    for (std::size_t k = 0; k < pages.size(); ++k) page_ptr[k] = pages[k].get();
  }
};

namespace {
bool usable(const Graph& g, int u) { return g.node(u).state != NodeState::Invalid; }
}  // namespace

int Planner::SearchGraph::count_arcs(const Graph& g, int p, const int* node_of) const {
  const int s0 = p << kPageBits, s1 = std::min(slots, s0 + kPageSlots);
  int count = 0;
  for (int s = s0; s < s1; ++s) {
    const int u = node_of[s - s0];
    if (u >= 0 && usable(g, u)) g.for_each_edge(u, [&](int, int v) { count += usable(g, v) && slot(v) >= 0; });
  }
  return count;
}

void Planner::SearchGraph::fill_page(const Graph& g, int p, const int* node_of, Page& page, int* to, ArcData* data) const {
  const int s0 = p << kPageBits, s1 = std::min(slots, s0 + kPageSlots);
  page.size = s1 - s0;
  page.first_arc[0] = 0;
  page.arc_to = to;
  page.arc_data = data;
  int k = 0;
  for (int s = s0; s < s1; ++s) {
    const int u = node_of[s - s0];
    Place& pl = page.place[s - s0];
    if (u < 0) {
      pl = {0.0, 0.0, 0.0, -1};
    } else {
      const Point3& q = g.node(u).p;
      pl = {q.x, q.y, q.z, u};
      if (usable(g, u))
        g.for_each_edge(u, [&](int e, int v) {
          if (!usable(g, v)) return;
          const int sv = slot(v);
          if (sv < 0) return;
          to[k] = sv;
          data[k] = {g.edge(e).d * (1.0 + g.edge(e).avoid), g.edge(e).w};
          ++k;
        });
    }
    page.first_arc[s - s0 + 1] = k;
  }
}

void Planner::SearchGraph::rebuild_page(const Graph& g, int p, const std::vector<int>& node_of) {
  struct OwnPage {  // a patched page and its arcs
    Page page;
    std::vector<int> to;
    std::vector<ArcData> data;
  };
  auto own = std::make_shared<OwnPage>();
  const int count = count_arcs(g, p, node_of.data());
  own->to.resize(static_cast<std::size_t>(count));
  own->data.resize(static_cast<std::size_t>(count));
  fill_page(g, p, node_of.data(), own->page, own->to.data(), own->data.data());
  pages[p] = std::shared_ptr<const Page>(own, &own->page);
}

namespace {
std::uint64_t new_numbering() {
  static std::atomic<std::uint64_t> next{1};
  return next.fetch_add(1, std::memory_order_relaxed);
}
}  // namespace

Planner::SearchGraph::SearchGraph(const Graph& g) : lineage(g.lineage()), revision(g.revision()), numbering(new_numbering()) {
  const int n = g.node_count();
  // Slot order: usable nodes ordered by the Hilbert index of the cell they fall in, on a grid
  // over their bounding box with about one cell per node (a counting sort; nodes that share a
  // cell keep the graph's order).
  double x0 = 0, y0 = 0, x1 = 0, y1 = 0;
  int m = 0;  // usable nodes
  for (int u = 0; u < n; ++u) {
    if (!usable(g, u)) continue;
    const Point3& p = g.node(u).p;
    if (m++ == 0) {
      x0 = x1 = p.x;
      y0 = y1 = p.y;
    }
    x0 = std::min(x0, p.x), x1 = std::max(x1, p.x);
    y0 = std::min(y0, p.y), y1 = std::max(y1, p.y);
  }
  const int bits = std::clamp((static_cast<int>(std::bit_width(static_cast<unsigned>(m))) + 1) / 2, 1, 15);
  const std::uint32_t side = 1u << bits;
  const double span = std::max(x1 - x0, y1 - y0);
  const double scale = span > 0 ? (side - 1) / span : 0.0;
  const auto cell = [&](double offset) {  // grid column or row of an offset, clamped
    const double c = offset * scale;
    return c >= 0 ? std::min(static_cast<std::uint32_t>(c), side - 1) : 0u;  // NaN goes to 0
  };
  std::vector<std::uint32_t> key(static_cast<std::size_t>(n));
  std::vector<int> start(static_cast<std::size_t>(side) * side + 1, 0);  // per key: first slot
  for (int u = 0; u < n; ++u) {
    if (!usable(g, u)) continue;
    const Point3& p = g.node(u).p;
    key[u] = hilbert_index(cell(p.x - x0), cell(p.y - y0), bits);
    ++start[key[u] + 1];
  }
  for (std::size_t k = 1; k < start.size(); ++k) start[k] += start[k - 1];
  std::vector<int> node_of(static_cast<std::size_t>(m));
  nodes = n;
  slots = m;
  slot_of.resize(static_cast<std::size_t>((n + kPageSlots - 1) >> kPageBits));
  std::vector<std::shared_ptr<SlotPage>> own(slot_of.size());
  for (auto& sp : own) {
    sp = std::make_shared<SlotPage>();
    std::fill(std::begin(sp->slot), std::end(sp->slot), -1);
  }
  for (int u = 0; u < n; ++u) {
    if (!usable(g, u)) continue;
    const int i = start[key[u]]++;
    own[u >> kPageBits]->slot[u & kPageMask] = i;
    node_of[i] = u;
  }
  for (std::size_t k = 0; k < own.size(); ++k) slot_of[k] = std::move(own[k]);
  // the pages and their arcs in three arrays (on huge pages: a whole copy of a big graph is
  // hundreds of MB of new memory, and 4 kB page faults were a good part of its time), shared
  // by every page of this copy and of the patched versions that keep them. A page that no
  // version holds any more (a patch replaced it) gives its memory back at once, as a page of
  // its own would, so that patches do not make the copy grow.
  const int page_count = (m + kPageSlots - 1) >> kPageBits;
  auto whole = std::make_shared<Arena>();
  arena = whole;
  std::vector<int> first(static_cast<std::size_t>(page_count) + 1, 0);  // page -> its first arc
  for (int p = 0; p < page_count; ++p) first[p + 1] = first[p] + count_arcs(g, p, node_of.data() + (p << kPageBits));
  detail::reserve_huge(whole->pages, static_cast<std::size_t>(page_count));
  whole->pages.resize(static_cast<std::size_t>(page_count));
  detail::reserve_huge(whole->to, static_cast<std::size_t>(first[page_count]));
  whole->to.resize(static_cast<std::size_t>(first[page_count]));
  detail::reserve_huge(whole->data, static_cast<std::size_t>(first[page_count]));
  whole->data.resize(static_cast<std::size_t>(first[page_count]));
  pages.resize(static_cast<std::size_t>(page_count));
  for (int p = 0; p < page_count; ++p) {
    fill_page(g, p, node_of.data() + (p << kPageBits), whole->pages[p], whole->to.data() + first[p], whole->data.data() + first[p]);
  }
  whole->alive.store(page_count, std::memory_order_relaxed);
  for (int p = 0; p < page_count; ++p)
    pages[p] = std::shared_ptr<const Page>(&whole->pages[p], [whole](const Page* page) {
      if (whole->alive.fetch_sub(1, std::memory_order_acq_rel) == 1) return;  // the last: all of it goes now
      if (whole->dropping.load(std::memory_order_relaxed)) return;
      detail::release_pages(page->arc_to, static_cast<std::size_t>(page->arcs()) * sizeof(int));
      detail::release_pages(page->arc_data, static_cast<std::size_t>(page->arcs()) * sizeof(ArcData));
      detail::release_pages(page, sizeof(Page));
    });
  index_pages();
}

Planner::SearchGraph::~SearchGraph() {
  // the last holder of every page of its arena that is still held: they all go now, and the
  // arena with them, so its pages need not be given back one by one
  const std::shared_ptr<Arena> a = arena.lock();
  if (!a) return;
  const Page* const first = a->pages.data();
  const Page* const end = first + a->pages.size();
  int unique = 0;
  for (const auto& p : pages)
    if (p && p.get() >= first && p.get() < end && p.use_count() == 1) ++unique;
  if (unique == a->alive.load(std::memory_order_acquire)) a->dropping.store(true, std::memory_order_relaxed);
}

std::shared_ptr<const Planner::SearchGraph> Planner::SearchGraph::patched(const SearchGraph& old, const Graph& g,
                                                                          std::vector<int>& changed) {
  const int n = g.node_count();
  if (n < old.nodes) return nullptr;  // nodes are never removed: not this graph's history
  std::sort(changed.begin(), changed.end());
  changed.erase(std::unique(changed.begin(), changed.end()), changed.end());
  // a large change, or many slots out of Hilbert order: a whole copy is worth it
  if (changed.size() > static_cast<std::size_t>(old.slots / 4 + 64)) return nullptr;
  std::shared_ptr<SearchGraph> next(new SearchGraph());
  next->lineage = g.lineage();
  next->revision = g.revision();
  next->numbering = old.numbering;
  next->arena = old.arena;
  next->slots = old.slots;
  next->nodes = n;
  next->appended = old.appended;
  next->patches = old.patches + 1;
  next->pages = old.pages;
  next->slot_of = old.slot_of;
  next->slot_of.resize(static_cast<std::size_t>((n + kPageSlots - 1) >> kPageBits));
  // copy-on-write node -> slot pages
  std::vector<std::shared_ptr<SlotPage>> own(next->slot_of.size());
  const auto writable = [&](int u) -> int& {
    const std::size_t k = static_cast<std::size_t>(u >> kPageBits);
    if (!own[k]) {
      own[k] = std::make_shared<SlotPage>();
      if (next->slot_of[k]) {
        *own[k] = *next->slot_of[k];
      } else {
        std::fill(std::begin(own[k]->slot), std::end(own[k]->slot), -1);
      }
      next->slot_of[k] = own[k];
    }
    return own[k]->slot[u & kPageMask];
  };
  for (int u = old.nodes; u < n; ++u) writable(u) = -1;  // new nodes have no slot yet
  // new slots at the end for changed nodes that are usable and have none
  std::vector<std::pair<int, int>> added;  // (slot, node)
  for (const int u : changed) {
    if (u < 0 || u >= n) return nullptr;
    if (usable(g, u) && next->slot(u) < 0) {
      writable(u) = next->slots;
      added.emplace_back(next->slots++, u);
    }
  }
  next->appended += static_cast<int>(added.size());
  if (next->appended > next->slots / 4 + 1024) return nullptr;
  next->pages.resize(static_cast<std::size_t>((next->slots + kPageSlots - 1) >> kPageBits));
  // the pages to rebuild: those of changed nodes' slots and of the new slots
  std::vector<int> dirty;
  for (const int u : changed)
    if (const int s = next->slot(u); s >= 0) dirty.push_back(s >> kPageBits);
  std::sort(dirty.begin(), dirty.end());
  dirty.erase(std::unique(dirty.begin(), dirty.end()), dirty.end());
  std::vector<int> page_nodes;
  std::size_t a = 0;  // next entry of `added` (in slot order)
  for (const int p : dirty) {
    const int s0 = p << kPageBits, s1 = std::min(next->slots, s0 + kPageSlots);
    page_nodes.assign(static_cast<std::size_t>(s1 - s0), -1);
    if (old.pages.size() > static_cast<std::size_t>(p) && old.pages[p]) {
      const Page& op = *old.pages[p];
      for (int k = 0; k < op.size; ++k) page_nodes[k] = op.place[k].node;
    }
    while (a < added.size() && added[a].first < s0) ++a;
    for (std::size_t b = a; b < added.size() && added[b].first < s1; ++b) page_nodes[added[b].first - s0] = added[b].second;
    next->rebuild_page(g, p, page_nodes);
  }
  next->index_pages();
  return next;
}

// One query's state: per slot g, tag, parent and heap position, in one flat array of zeros
// from calloc: for an array this large the system hands out zero pages only when they are
// first written, so a query on a big graph costs memory only where its search goes, and the
// search indexes the array directly. Reused by later queries (tags tell which are current).
struct Planner::Search {
  struct State {  // per slot; g and parent are valid where (tag >> 1) == generation
    double g;           ///< best cost so far, -inf once closed
    std::uint32_t tag;  ///< generation << 1, bit 0 set once closed; 0: never reached
    int parent;         ///< slot from which it was reached (-1 at the start)
  };
  struct Free {
    void operator()(void* p) const { std::free(p); }
  };
  RiskModel risk;  // its own: the model keeps scratch buffers
  std::unique_ptr<State[], Free> state;
  std::unique_ptr<int[], Free> heap_pos;  // slot -> its index in the open list while open
  std::size_t state_capacity = 0;
  std::vector<OpenEntry> open;  // indexed 4-ary min-heap, padded with sentinels
  std::uint32_t generation = 0;
  std::vector<std::pair<double, int>> candidates;  // attach() scratch
  std::vector<int> chain;                          // path reconstruction scratch
  struct Region {  // a region changed since the landmarks were made, and its distance to the goal
    Box box;
    double to_goal;
  };
  std::vector<Region> regions;

  Search(const ElevationMap& map, const Params& params, const ZoneMask* zones) : risk(map, params, zones) {}
  /// Starts a query on a graph of `slots` slots: a new generation of tags.
  void begin(int slots) {
    if (static_cast<std::size_t>(slots) > state_capacity) {
      const std::size_t cap = static_cast<std::size_t>(slots) + static_cast<std::size_t>(slots) / 2 + 1024;
      State* p = static_cast<State*>(std::calloc(cap, sizeof(State)));
      int* h = static_cast<int*>(std::calloc(cap, sizeof(int)));
      if (!p || !h) {
        std::free(p);
        std::free(h);
        throw std::bad_alloc();
      }
      state.reset(p);
      heap_pos.reset(h);
      state_capacity = cap;
      generation = 0;  // every tag is 0 again
    }
    if (++generation >= (1u << 31)) {  // wrapped: forget every old tag
      for (std::size_t k = 0; k < state_capacity; ++k) state[k].tag = 0;
      generation = 1;
    }
    if (open.size() < 64) open.assign(64, kSentinel);
  }
};

// ALT lower bounds: for `count` landmarks, the eq. 7 cost (Gamma = gamma) from each landmark
// to every slot of the search graphs of one numbering (so that the rows of slots near each
// other on the terrain lie near each other in memory, as the search reads them), rounded down
// to float; kUnreachable where a slot cannot be reached or was added after the table was made.
// When the search graph is made whole (new slot numbers), the table is carried over to the new
// numbering (remapped). `slack` is subtracted from every bound: float rounding can make a
// difference of two rounded distances exceed the true one by an ulp.
namespace {
// What a landmark table is of, apart from its distances: copied whole when the table follows
// new slot numbers, so that no field is left behind.
struct LandmarkFacts {
  std::uint64_t lineage = 0, revision = 0;
  std::uint64_t numbering = 0;  // of the search graphs whose slots index the table
  double gamma = 0.0;
  double w_max = 0.0;  // the largest risk weight of an arc the table was made on
  int count = 0;
  int slots = 0;  // slots with a row
  double slack = 0.0;
};
}  // namespace

struct Planner::Landmarks : LandmarkFacts {
  static constexpr float kUnreachable = 1e30f;
  std::vector<float> dist;  // slot * count + l
  const float* of(int slot) const { return dist.data() + static_cast<std::size_t>(slot) * count; }
  /// This table for the slots of `to` (a whole copy of the same graph's history) from those of
  /// `from` (a version of the table's numbering): rows follow their nodes.
  std::shared_ptr<const Landmarks> remapped(const SearchGraph& from, const SearchGraph& to) const {
    auto out = std::make_shared<Landmarks>();  // (not a copy: the table is rewritten)
    static_cast<LandmarkFacts&>(*out) = *this;
    out->numbering = to.numbering;
    out->slots = to.slots;
    detail::assign_huge(out->dist, static_cast<std::size_t>(to.slots) * count, kUnreachable);
    for (int s = 0; s < to.slots; ++s) {
      const int node = to.place(s).node;
      if (node < 0 || node >= from.nodes) continue;
      const int fs = from.slot(node);
      if (fs < 0 || fs >= slots) continue;
      std::copy_n(of(fs), count, out->dist.data() + static_cast<std::size_t>(s) * count);
    }
    return out;
  }
};

Planner::Planner(const Graph& graph, const ElevationMap& map, const Params& params, const ZoneMask* zones)
    : graph_(&graph), map_(&map), params_(params), zones_(zones) {
  params_.validate();
  if (zones_ && !zones_->empty() && !zones_->fits(map)) throw ParamError("the zones do not lie on the map's grid");
  // build the compact copy and one search state now, so that the first plan costs what the
  // others do
  auto q = take_search();
  q->begin(search_graph()->slots);
  give_back(std::move(q));
}

Planner::~Planner() = default;

namespace {
constexpr std::size_t kMaxChangedRegions = 32;  // beyond this the landmarks need a refresh
}  // namespace

std::shared_ptr<const Planner::SearchGraph> Planner::search_graph() const {
  std::lock_guard lock(mutex_);
  const Graph& g = *graph_;
  if (graph_copy_ && graph_copy_->lineage == g.lineage() && graph_copy_->revision == g.revision()) return graph_copy_;
  std::shared_ptr<const SearchGraph> next;
  bool known = false;  // do we know which nodes changed since the last version?
  if (graph_copy_ && graph_copy_->lineage == g.lineage()) {
    std::vector<int> changed;
    if (g.changed_since(graph_copy_->revision, changed)) {
      known = true;
      // the region of the change, for the landmarks' bounds
      Box box{std::numeric_limits<double>::infinity(), std::numeric_limits<double>::infinity(),
              -std::numeric_limits<double>::infinity(), -std::numeric_limits<double>::infinity()};
      for (const int u : changed) {
        if (u < 0 || u >= g.node_count()) continue;
        const Point3& p = g.node(u).p;
        box = {std::min(box.x0, p.x), std::min(box.y0, p.y), std::max(box.x1, p.x), std::max(box.y1, p.y)};
      }
      if (!changed.empty()) change_log_.emplace_back(g.revision(), box);
      next = SearchGraph::patched(*graph_copy_, g, changed);
    }
  }
  if (!known || change_log_.size() > kMaxChangedRegions) {  // the landmarks no longer know the graph
    change_log_.clear();
    change_log_start_ = g.revision();
  }
  if (!next) next = std::make_shared<const SearchGraph>(g);  // queries running keep theirs
  carry_landmarks(*next);
  graph_copy_ = std::move(next);
  return graph_copy_;
}

namespace {
/// Dijkstra over a search graph from slot `src` with eq. 7 costs for Gamma; dist per slot.
template <class SG>
void dijkstra_slots(const SG& sg, int src, double Gamma, std::vector<double>& dist) {
  dist.assign(static_cast<std::size_t>(sg.slots), std::numeric_limits<double>::infinity());
  using Item = std::pair<double, int>;
  std::priority_queue<Item, std::vector<Item>, std::greater<>> open;
  dist[src] = 0.0;
  open.emplace(0.0, src);
  while (!open.empty()) {
    const auto [d, u] = open.top();
    open.pop();
    if (d > dist[u]) continue;
    const auto& page = *sg.page_ptr[u >> kPageBits];
    const int lu = u & kPageMask;
    for (int k = page.first_arc[lu]; k < page.first_arc[lu + 1]; ++k) {
      const double nd = d + page.arc_data[k].d * (Gamma * page.arc_data[k].w + 1.0);
      const int v = page.arc_to[k];
      if (nd < dist[v]) {
        dist[v] = nd;
        open.emplace(nd, v);
      }
    }
  }
}
}  // namespace

Planner::Snapshot Planner::snapshot() const {
  Snapshot s;
  s.graph_ = search_graph();
  s.owner_ = this;
  return s;
}

void Planner::prepare_landmarks(int count) const { prepare_landmarks(snapshot(), count); }

void Planner::prepare_landmarks(const Snapshot& snapshot, int count) const {
  if (count < 1 || count > 64) throw ParamError("landmark count must lie in [1, 64], got " + std::to_string(count));
  if (!snapshot.graph_) throw std::invalid_argument("prepare_landmarks: an empty snapshot");
  if (snapshot.owner_ != this) throw std::invalid_argument("prepare_landmarks: a snapshot of another planner");
  const std::shared_ptr<const SearchGraph> sg = snapshot.graph_;  // no lock held below
  auto lm = std::make_shared<Landmarks>();
  lm->lineage = sg->lineage;
  lm->revision = sg->revision;
  lm->gamma = params_.safety_factor;
  // for a smaller Gamma the bound is scaled by the least ratio of an arc's two costs,
  // (1 + Gamma w) / (1 + Gamma_L w), which is at the largest w: 1 for graphs of eq. 4, but a
  // graph from a file or a caller may hold any w >= 0
  for (const SearchGraph::Page* page : sg->page_ptr)
    for (int k = 0; k < page->arcs(); ++k) lm->w_max = std::max(lm->w_max, page->arc_data[k].w);
  lm->count = count;
  lm->numbering = sg->numbering;
  lm->slots = sg->slots;
  detail::assign_huge(lm->dist, static_cast<std::size_t>(lm->slots) * count, Landmarks::kUnreachable);
  std::vector<double> dist, nearest(static_cast<std::size_t>(sg->slots), std::numeric_limits<double>::infinity());
  double farthest = 0.0;
  // farthest-first: the first landmark is the slot farthest from slot 0, each next one the slot
  // farthest from the landmarks so far (ties: the lower slot); unreachable slots never qualify
  const auto farthest_slot = [&](const std::vector<double>& d) {
    int best = -1;
    for (int s = 0; s < sg->slots; ++s)
      if (std::isfinite(d[s]) && sg->place(s).node >= 0 && (best < 0 || d[s] > d[best])) best = s;
    return best;
  };
  int next = -1;
  if (sg->slots > 0) {
    dijkstra_slots(*sg, 0, lm->gamma, dist);
    next = farthest_slot(dist);
  }
  for (int l = 0; l < count && next >= 0; ++l) {
    dijkstra_slots(*sg, next, lm->gamma, dist);
    for (int s = 0; s < sg->slots; ++s) {
      const int node = sg->place(s).node;
      if (node < 0 || !std::isfinite(dist[s])) continue;
      float f = static_cast<float>(dist[s]);
      if (static_cast<double>(f) > dist[s]) f = std::nextafter(f, 0.0f);  // round down
      lm->dist[static_cast<std::size_t>(s) * count + l] = f;
      farthest = std::max(farthest, dist[s]);
      nearest[s] = std::min(nearest[s], dist[s]);
    }
    next = farthest_slot(nearest);
    if (next >= 0 && nearest[next] == 0.0) break;  // every reachable slot is a landmark already
  }
  lm->slack = 4.0 * farthest * std::numeric_limits<float>::epsilon();
  std::lock_guard lock(mutex_);
  landmarks_wanted_ = true;
  // the graph's latest version (not the graph itself, which may be changing now)
  if (graph_copy_ && lm->lineage == graph_copy_->lineage && lm->revision >= change_log_start_ &&
      lm->revision <= graph_copy_->revision) {
    // made whole meanwhile: the table follows the new slot numbers
    landmarks_ = lm->numbering == graph_copy_->numbering ? std::move(lm) : lm->remapped(*sg, *graph_copy_);
  }
}

void Planner::carry_landmarks(const SearchGraph& next) const {
  if (!landmarks_ || !graph_copy_ || landmarks_->numbering == next.numbering) return;
  if (landmarks_->lineage != next.lineage || landmarks_->revision < change_log_start_ ||
      landmarks_->numbering != graph_copy_->numbering) {
    landmarks_.reset();  // out of date: prepare_landmarks() makes new ones
    return;
  }
  landmarks_ = landmarks_->remapped(*graph_copy_, next);
}

bool Planner::needs_landmarks() const {
  std::lock_guard lock(mutex_);
  if (!landmarks_wanted_) return false;
  if (!landmarks_ || !graph_copy_ || landmarks_->lineage != graph_copy_->lineage || landmarks_->revision < change_log_start_)
    return true;
  std::size_t regions = 0;
  for (const auto& [rev, box] : change_log_) regions += rev > landmarks_->revision;
  return regions > kMaxChangedRegions / 2;
}

PlannerInfo Planner::info() const {
  const std::shared_ptr<const SearchGraph> sg = search_graph();
  PlannerInfo out;
  out.slots = sg->slots;
  out.pages = static_cast<int>(sg->pages.size());
  out.appended_slots = sg->appended;
  out.patches = sg->patches;
  std::size_t bytes = sg->slot_of.size() * sizeof(SearchGraph::SlotPage) + sg->pages.size() * sizeof(SearchGraph::Page);
  for (const auto& p : sg->pages)
    bytes += static_cast<std::size_t>(p->arcs()) * (sizeof(int) + sizeof(SearchGraph::ArcData));
  out.memory_bytes = bytes;
  std::lock_guard lock(mutex_);
  if (landmarks_ && landmarks_->lineage == sg->lineage && landmarks_->numbering == sg->numbering &&
      landmarks_->revision >= change_log_start_) {
    out.landmarks = landmarks_->count;
    for (const auto& [rev, box] : change_log_) out.changed_regions += rev > landmarks_->revision;
    out.landmark_bytes = landmarks_->dist.capacity() * sizeof(float);
  }
  return out;
}

void Planner::compact() const {
  search_graph();  // the change log (the landmarks' changed regions) up to the graph as it is
  auto whole = std::make_shared<const SearchGraph>(*graph_);
  std::lock_guard lock(mutex_);
  carry_landmarks(*whole);
  graph_copy_ = std::move(whole);
}

std::unique_ptr<Planner::Search> Planner::take_search() const {
  {
    std::lock_guard lock(mutex_);
    if (!idle_.empty()) {
      std::unique_ptr<Search> q = std::move(idle_.back());
      idle_.pop_back();
      return q;
    }
  }
  return std::make_unique<Search>(*map_, params_, zones_);
}

void Planner::give_back(std::unique_ptr<Search> q) const {
  std::lock_guard lock(mutex_);
  idle_.push_back(std::move(q));
}

Planner::Attach Planner::attach(Search& search, Point2 q, bool is_start) const {
  Attach out;
  const RiskModel& risk = search.risk;
  const ElevationMap& map = *map_;
  if (!std::isfinite(q.x) || !std::isfinite(q.y)) {
    out.status = PlanStatus::InvalidRequest;
    return out;
  }
  if (!map.contains(q)) {
    out.status = is_start ? PlanStatus::StartOffMap : PlanStatus::GoalOffMap;
    return out;
  }
  const NodeEval ne = risk.evaluate_node(q);
  if (ne.off_map && params_.footprint_on_map) {  // on the map, but the robot's circle is not
    out.status = is_start ? PlanStatus::StartOffMap : PlanStatus::GoalOffMap;
    out.footprint_off_map = true;
    return out;
  }
  if (ne.in_zone) {
    out.status = is_start ? PlanStatus::StartInZone : PlanStatus::GoalInZone;
    return out;
  }
  if (ne.known_fraction < params_.min_known_fraction) {
    out.status = is_start ? PlanStatus::StartUnknown : PlanStatus::GoalUnknown;
    return out;
  }
  if (!ne.stable) {
    out.status = is_start ? PlanStatus::StartNotStandable : PlanStatus::GoalNotStandable;
    return out;
  }
  out.p = {q.x, q.y, ne.z};
  // candidates: usable nodes within r_exp, nearest first (ties by index)
  std::vector<std::pair<double, int>>& cand = search.candidates;
  cand.clear();
  graph_->for_each_node_within(q, params_.r_exp, [&](int n, double d) {
    if (graph_->node(n).state != NodeState::Invalid) cand.emplace_back(d, n);
  });
  std::sort(cand.begin(), cand.end());
  for (const auto& [dxy, n] : cand) {
    const Point3& pn = graph_->node(n).p;
    if (dxy < 1e-9) {  // on the node itself
      out.node = n;
      out.d = std::abs(pn.z - out.p.z);
      return out;
    }
    const EdgeEval e = is_start ? risk.evaluate_edge(out.p, pn) : risk.evaluate_edge(pn, out.p);
    if (e.feasible()) {
      out.node = n;
      out.d = e.d;
      out.w = e.w;
      out.avoid = e.avoid;
      return out;
    }
  }
  out.status = is_start ? PlanStatus::StartNotOnGraph : PlanStatus::GoalNotOnGraph;
  return out;
}

PlanResult Planner::plan(Point2 start, Point2 goal) const { return plan(start, goal, params_.safety_factor); }

PlanResult Planner::plan(Point2 start, Point2 goal, double safety_factor) const {
  PlanResult res;
  if (!std::isfinite(safety_factor) || safety_factor < 0.0) {
    res.status = PlanStatus::InvalidRequest;
    res.message = "safety factor Gamma must be a finite number >= 0";
    return res;
  }
  // this query's own state, back to the pool however the query ends
  struct Lease {
    const Planner& planner;
    std::unique_ptr<Search> q;
    ~Lease() { planner.give_back(std::move(q)); }
  } lease{*this, take_search()};
  Search& q = *lease.q;
  const Attach s = attach(q, start, true);
  if (s.status != PlanStatus::Found) {
    res.status = s.status;
    res.message = std::string(describe(s.status)) + at(start) + edge_note(s.footprint_off_map) + zone_note(s.status, start);
    return res;
  }
  const Attach t = attach(q, goal, false);
  if (t.status != PlanStatus::Found) {
    res.status = t.status;
    res.message = std::string(describe(t.status)) + at(goal) + edge_note(t.footprint_off_map) + zone_note(t.status, goal);
    return res;
  }
  const Graph& g = *graph_;
  // start and goal at the same place: nothing to travel (not an out-and-back to a node)
  if (std::hypot(goal.x - start.x, goal.y - start.y) < 1e-9) {
    const Point3 p = s.p;
    res.path.points = {p, p};
    res.path.node_ids = {-1, -1};
    res.path.segment_w = {0.0};
    res.metrics = path_metrics(res.path);
    res.smoothed = {p, p};
    res.risk = path_risk(res.path.points, q.risk);
    res.status = PlanStatus::Found;
    return res;
  }

  const std::shared_ptr<const SearchGraph> sg_owner = search_graph();  // kept while we read it
  const SearchGraph& sg = *sg_owner;
  q.begin(sg.slots);
  const std::uint32_t open_tag = q.generation << 1, closed_tag = open_tag | 1u;
  const double Gamma = safety_factor;
  const SearchGraph::Page* const* const pages = sg.page_ptr.data();
  Search::State* const state = q.state.get();
  int* const pos = q.heap_pos.get();

  std::size_t size = 0;  // heap[size..] are sentinels
  std::size_t capacity = q.open.size();
  OpenEntry* heap = q.open.data();
  // ALT: the landmarks' bound where they know the graph, and the changed regions' bound
  std::shared_ptr<const Landmarks> lm;
  q.regions.clear();
  {
    std::lock_guard lock(mutex_);
    if (landmarks_ && landmarks_->lineage == sg.lineage && landmarks_->numbering == sg.numbering &&
        landmarks_->revision >= change_log_start_ && landmarks_->revision <= sg.revision) {
      lm = landmarks_;
      for (const auto& [rev, box] : change_log_)
        if (rev > lm->revision && rev <= sg.revision) q.regions.push_back({box, 0.0});
    }
  }
  const bool alt = lm != nullptr;
  const double gx = t.p.x, gy = t.p.y, gz = t.p.z;
  const auto box_distance = [](const Box& b, double x, double y) {
    const double dx = std::max({b.x0 - x, 0.0, x - b.x1}), dy = std::max({b.y0 - y, 0.0, y - b.y1});
    return std::sqrt(dx * dx + dy * dy);
  };
  for (Search::Region& r : q.regions) r.to_goal = box_distance(r.box, gx, gy);
  const int lm_count = alt ? lm->count : 0;
  const int s_slot = sg.slot(s.node), t_slot = sg.slot(t.node);
  const float* const goal_row = alt && t_slot < lm->slots ? lm->of(t_slot) : nullptr;
  double lm_scale = alt ? std::min(1.0, (1.0 + safety_factor * lm->w_max) / (1.0 + lm->gamma * lm->w_max)) : 0.0;
  if (!(lm_scale >= 0.0)) lm_scale = 0.0;  // weights so large that the ratio is inf / inf
  const double lm_slack = alt ? lm->slack : 0.0;
  // a lower bound of the cost from a slot to the goal beyond the Euclidean one (ALT case)
  const auto alt_bound = [&](int v, const SearchGraph::Place& pv) {
    double a = std::numeric_limits<double>::infinity();  // unknown to the table: changed
    if (goal_row && v < lm->slots) {
      const float* row = lm->of(v);
      float m = 0.0f;
      for (int l = 0; l < lm_count; ++l) m = std::max(m, std::abs(goal_row[l] - row[l]));
      a = std::max(0.0, static_cast<double>(m) - lm_slack) * lm_scale;
    }
    for (const Search::Region& r : q.regions) a = std::min(a, box_distance(r.box, pv.x, pv.y) + r.to_goal);
    return a;
  };
  // open list entry of slot v reached with cost gv: f = gv + h, h the Euclidean distance to the
  // goal (eq. 7), or with landmarks the larger of it and their bound
  const auto entry = [&](int v, double gv) {
    const SearchGraph::Place& pv = pages[v >> kPageBits]->place[v & kPageMask];
    const double dx = pv.x - gx, dy = pv.y - gy, dz = pv.z - gz;
    double h = std::sqrt(dx * dx + dy * dy + dz * dz);
    if (alt) h = std::max(h, alt_bound(v, pv));
    return OpenEntry{order_bits(gv + h), static_cast<std::uint32_t>(pv.node), static_cast<std::uint32_t>(v)};
  };
  // The open list: an indexed 4-ary min-heap on (f, graph node index) with decrease-key, so
  // it pops exactly what a heap of (f, node) pairs with lazy deletion would.
  const auto sift_up = [&](std::size_t i, OpenEntry e) {  // e goes to index i or above
    while (i > 0) {
      const std::size_t parent = (i - 1) >> 2;
      if (!comes_first(e, heap[parent])) break;
      heap[i] = heap[parent];
      pos[heap[i].slot] = static_cast<int>(i);
      i = parent;
    }
    heap[i] = e;
    pos[e.slot] = static_cast<int>(i);
  };
  const auto grow = [&] {  // room for one more entry and 4 sentinel children below every entry
    if (size + 5 <= capacity) return;
    q.open.resize(2 * capacity, kSentinel);
    capacity = q.open.size();
    heap = q.open.data();
  };
  const auto earlier = [&](std::size_t a, std::size_t b) {  // index of the entry that comes first
    bool b_first = heap[b].f_bits < heap[a].f_bits;
    if (heap[b].f_bits == heap[a].f_bits) [[unlikely]]
      b_first = heap[b].node < heap[a].node;
    return a + ((b - a) & (std::size_t{0} - b_first));  // no branch to mispredict
  };
  const auto pop = [&]() {  // removes the first entry and returns its slot; size > 0
    const int top = static_cast<int>(heap[0].slot);
    const OpenEntry last = heap[--size];
    heap[size] = kSentinel;
    if (size == 0) return top;
    std::size_t i = 0;  // the hole, moving down
    for (;;) {
      const std::size_t c = 4 * i + 1;  // children c .. c + 3
      if (c >= size) break;
      const std::size_t best = earlier(earlier(c, c + 1), earlier(c + 2, c + 3));
      if (!comes_first(heap[best], last)) break;
      heap[i] = heap[best];
      pos[heap[i].slot] = static_cast<int>(i);
      i = best;
    }
    heap[i] = last;
    pos[last.slot] = static_cast<int>(i);
    return top;
  };

  // A* (eq. 7). Without landmarks a closed slot gets g = -inf, so that no arc improves it and
  // one test on g covers both closed and open slots (the Euclidean heuristic is consistent). The
  // landmarks' bound is consistent but for float rounding, so with it a closed slot keeps its g
  // and is opened again if an arc improves it: the path stays optimal.
  constexpr double inf = std::numeric_limits<double>::infinity();
  state[s_slot] = {s.d * (1.0 + s.avoid) * (Gamma * s.w + 1.0), open_tag, -1};
  grow();
  sift_up(size++, entry(s_slot, state[s_slot].g));
  double goal_g = 0;
  int expanded = 0;
  bool reached = false;
  while (size > 0) {
    const int u = pop();
    Search::State& su = state[u];
    const double gu = su.g;
    if (!alt) su.g = -inf;
    su.tag = closed_tag;
    ++expanded;
    if (u == t_slot) {
      goal_g = gu;
      reached = true;
      break;
    }
    const SearchGraph::Page& pu = *pages[u >> kPageBits];
    const int lu = u & kPageMask;
    const int k0 = pu.first_arc[lu], k1 = pu.first_arc[lu + 1];
    const int* const arc_to = pu.arc_to;
    const SearchGraph::ArcData* const arc_data = pu.arc_data;
    for (int k = k0; k < k1; ++k) {
      const int v = arc_to[k];
      Search::State& sv = state[v];
      const double gv = gu + arc_data[k].d * (Gamma * arc_data[k].w + 1.0);  // eq. 7
      const bool seen = (sv.tag | 1u) == closed_tag;  // open or closed in this search
      if (!seen | (gv < sv.g)) {  // v is new, or reached more cheaply
        std::size_t i;
        if (sv.tag == open_tag) {
          i = static_cast<std::size_t>(pos[v]);
        } else {
          grow();
          i = size++;
        }
        sv.g = gv;
        sv.tag = open_tag;
        sv.parent = u;
        sift_up(i, entry(v, gv));
      }
    }
  }
  std::fill(heap, heap + size, kSentinel);  // leave the open list empty
  res.expanded = expanded;
  if (!reached) {
    res.status = PlanStatus::NoPath;
    res.message = "start and goal are not connected on the graph" + zone_note(PlanStatus::NoPath, goal);
    return res;
  }

  // walk back from the goal slot to the start
  std::vector<int>& chain = q.chain;  // slots, goal first
  chain.clear();
  for (int v = t_slot; v >= 0; v = state[v].parent) chain.push_back(v);
  // the weight of the arc the search took from slot a to slot b (the cheapest, as the search)
  const auto arc_w = [&](int a, int b) {
    const SearchGraph::Page& pa = *pages[a >> kPageBits];
    const int la = a & kPageMask;
    double best_cost = inf, w = 0.0;
    for (int k = pa.first_arc[la]; k < pa.first_arc[la + 1]; ++k)
      if (pa.arc_to[k] == b) {
        const double c = pa.arc_data[k].d * (Gamma * pa.arc_data[k].w + 1.0);
        if (c < best_cost) best_cost = c, w = pa.arc_data[k].w;
      }
    return w;
  };
  Path& path = res.path;
  const std::size_t waypoints = chain.size() + 2;
  path.points.reserve(waypoints);
  path.node_ids.reserve(waypoints);
  path.segment_w.reserve(waypoints);
  const auto add = [&](const Point3& p, int id, double w_in) {
    if (!path.points.empty()) path.segment_w.push_back(w_in);
    path.points.push_back(p);
    path.node_ids.push_back(id);
  };
  const bool start_on_node = s.d == 0.0 && dist3(s.p, g.node(s.node).p) < 1e-9;
  const bool goal_on_node = t.d == 0.0 && dist3(t.p, g.node(t.node).p) < 1e-9;
  if (!start_on_node) add(s.p, -1, 0.0);
  add(g.node(s.node).p, s.node, s.w);
  for (std::size_t k = chain.size() - 1; k-- > 0;) {
    const int v = sg.place(chain[k]).node;
    add(g.node(v).p, v, arc_w(chain[k + 1], chain[k]));  // the weight of the edge the search took
  }
  if (!goal_on_node) add(t.p, -1, t.w);
  if (path.points.size() == 1) add(path.points.front(), path.node_ids.front(), 0.0);
  res.cost = goal_g + t.d * (1.0 + t.avoid) * (Gamma * t.w + 1.0);
  res.metrics = path_metrics(path);
  res.metrics.direct_distance = std::hypot(goal.x - start.x, goal.y - start.y);
  res.smoothed = smooth_moving_average(path.points, params_.smoothing_step, params_.smoothing_window);
  res.risk = path_risk(path.points, q.risk);
  res.status = PlanStatus::Found;
  return res;
}

std::string Planner::zone_note(PlanStatus s, Point2 p) const {
  if (!zones_ || zones_->empty()) return "";
  if (s == PlanStatus::StartInZone || s == PlanStatus::GoalInZone) {
    const Cell c = map_->cell_of(p);
    if (zones_->keep_out(c.row, c.col)) return ": the point lies in a keep-out zone";
    if (zones_->has_allowed() && !zones_->allowed(c.row, c.col)) return ": the point lies outside every allowed area";
    return ": the robot's circle (r_robot) there meets a keep-out zone or leaves the allowed area";
  }
  if (s == PlanStatus::NoPath || s == PlanStatus::StartNotOnGraph || s == PlanStatus::GoalNotOnGraph) {
    if (zones_->keep_out_cells() == 0 && !zones_->has_allowed()) return "";
    std::string note = " (zones in force: ";
    if (zones_->keep_out_cells() > 0) note += std::to_string(zones_->keep_out_cells()) + " cells of keep-out zones";
    if (zones_->has_allowed()) {
      if (zones_->keep_out_cells() > 0) note += ", ";
      note += "ground only inside the allowed area (" + std::to_string(zones_->allowed_cells()) + " cells)";
    }
    return note + "; they may cut the way)";
  }
  return "";
}

}  // namespace trg
