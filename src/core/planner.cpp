// Risk-aware A* on the TRG (paper Sec. III-D, eq. 7).
#include "trg/planner.hpp"

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstdio>
#include <limits>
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
  }
  return "?";
}

namespace {
std::string at(Point2 p) {
  char buf[96];
  std::snprintf(buf, sizeof buf, " at (%.3f, %.3f)", p.x, p.y);
  return buf;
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
}  // namespace

// The search runs on a compact copy of the usable part of the graph (CSR), made when the
// graph's revision changes. Its nodes ("slots") are the graph's non-Invalid nodes renumbered
// along a Hilbert curve over their positions, so that nodes near each other on the terrain are
// near each other in memory. Never changed once made: any number of queries read it at once.
struct Planner::SearchGraph {
  struct Place {  // per slot; read when the heuristic of the slot is needed
    double x, y, z;
    int node;  ///< graph node index
  };
  struct ArcData {
    double d;  ///< edge length [m]
    double w;  ///< edge risk weight
  };
  std::uint64_t revision = 0;
  std::vector<int> slot_of;    // graph node -> slot, -1 for Invalid nodes
  std::vector<Place> place;    // slot -> position and graph node
  std::vector<int> first_arc;  // slot -> its first arc, size slots + 1
  std::vector<int> arc_to;     // arc -> head slot
  std::vector<ArcData> arc_data;
  int slots() const { return static_cast<int>(place.size()); }

  explicit SearchGraph(const Graph& g);
};

// One query's state, sized for one search graph and reused by later queries on it.
struct Planner::Search {
  struct State {  // per slot; g and parent_arc are valid where (tag >> 1) == generation
    double g;           ///< best cost so far, -inf once closed
    std::uint32_t tag;  ///< generation << 1, bit 0 set once closed
    int parent_arc;     ///< arc by which the slot was reached (-1 at the start)
  };
  RiskModel risk;                       // its own: the model keeps scratch buffers
  const SearchGraph* sized_for = nullptr;  // the buffers below fit this graph (compared, never read)
  std::uint64_t sized_revision = ~std::uint64_t{0};
  std::vector<State> state;
  std::vector<OpenEntry> open;  // indexed 4-ary min-heap, padded with sentinels
  std::vector<int> heap_pos;    // slot -> its index in open while open
  std::uint32_t generation = 0;
  // arc -> its eq. 7 cost d (Gamma w + 1) for Gamma = cost_gamma, computed when the tail slot
  // is first expanded with that Gamma (then cost_stamp[tail] == cost_generation)
  std::vector<double> arc_cost;
  std::vector<std::uint32_t> cost_stamp;
  std::uint32_t cost_generation = 0;  // 0: no costs yet
  double cost_gamma = 0;
  std::vector<std::pair<double, int>> candidates;  // attach() scratch
  std::vector<int> chain;                          // path reconstruction scratch

  Search(const ElevationMap& map, const Params& params) : risk(map, params) {}
  /// Makes the buffers fit `sg` (a new search graph forgets every tag and cached cost).
  void fit(const SearchGraph& sg) {
    if (sized_for == &sg && sized_revision == sg.revision) return;
    const std::size_t m = static_cast<std::size_t>(sg.slots());
    arc_cost.assign(sg.arc_to.size(), 0.0);
    cost_stamp.assign(m, 0);
    cost_generation = 0;
    state.assign(m, State{0.0, 0, -1});
    heap_pos.assign(m, 0);
    // a slot is on the open list at most once; 3 more sentinels let every node have 4 children
    open.assign(m + 4, kSentinel);
    generation = 0;
    sized_for = &sg;
    sized_revision = sg.revision;
  }
};

Planner::Planner(const Graph& graph, const ElevationMap& map, const Params& params)
    : graph_(&graph), map_(&map), params_(params) {
  params_.validate();
  // build the compact copy and one search state now, so that the first plan costs what the
  // others do
  auto q = take_search();
  q->fit(*search_graph());
  give_back(std::move(q));
}

Planner::~Planner() = default;

std::shared_ptr<const Planner::SearchGraph> Planner::search_graph() const {
  std::lock_guard lock(mutex_);
  if (!graph_copy_ || graph_copy_->revision != graph_->revision())
    graph_copy_ = std::make_shared<const SearchGraph>(*graph_);  // queries running keep theirs
  return graph_copy_;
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
  return std::make_unique<Search>(*map_, params_);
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
      return out;
    }
  }
  out.status = is_start ? PlanStatus::StartNotOnGraph : PlanStatus::GoalNotOnGraph;
  return out;
}

Planner::SearchGraph::SearchGraph(const Graph& g) : revision(g.revision()) {
  const int n = g.node_count();
  const auto usable = [&](int u) { return g.node(u).state != NodeState::Invalid; };

  // Slot order: usable nodes ordered by the Hilbert index of the cell they fall in, on a grid
  // over their bounding box with about one cell per node (a counting sort; nodes that share a
  // cell keep the graph's order).
  double x0 = 0, y0 = 0, x1 = 0, y1 = 0;
  int m = 0;  // usable nodes
  for (int u = 0; u < n; ++u) {
    if (!usable(u)) continue;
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
    if (!usable(u)) continue;
    const Point3& p = g.node(u).p;
    key[u] = hilbert_index(cell(p.x - x0), cell(p.y - y0), bits);
    ++start[key[u] + 1];
  }
  for (std::size_t k = 1; k < start.size(); ++k) start[k] += start[k - 1];
  slot_of.assign(static_cast<std::size_t>(n), -1);
  place.resize(static_cast<std::size_t>(m));
  for (int u = 0; u < n; ++u) {
    if (!usable(u)) continue;
    const int i = start[key[u]]++;
    slot_of[u] = i;
    const Point3& p = g.node(u).p;
    place[i] = {p.x, p.y, p.z, u};
  }

  // Arcs, laid out in slot order: count each slot's arcs in one pass over the edges, then
  // fill the ranges walking the graph's nodes in their own order. Each node keeps the graph's
  // order of its edges.
  first_arc.assign(static_cast<std::size_t>(m) + 1, 0);
  for (const Edge& e : g.edges()) {
    if (!e.alive) continue;
    const int a = slot_of[e.a], b = slot_of[e.b];
    if (a < 0 || b < 0) continue;  // an Invalid end
    ++first_arc[a + 1];
    ++first_arc[b + 1];
  }
  for (int i = 0; i < m; ++i) first_arc[i + 1] += first_arc[i];
  arc_to.resize(static_cast<std::size_t>(first_arc[m]));
  arc_data.resize(static_cast<std::size_t>(first_arc[m]));
  for (int u = 0; u < n; ++u) {
    if (slot_of[u] < 0) continue;
    int k = first_arc[slot_of[u]];
    g.for_each_edge(u, [&](int e, int v) {
      if (slot_of[v] < 0) return;
      arc_to[k] = slot_of[v];
      arc_data[k] = {g.edge(e).d, g.edge(e).w};
      ++k;
    });
  }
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
    res.message = std::string(describe(s.status)) + at(start);
    return res;
  }
  const Attach t = attach(q, goal, false);
  if (t.status != PlanStatus::Found) {
    res.status = t.status;
    res.message = std::string(describe(t.status)) + at(goal);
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
    res.status = PlanStatus::Found;
    return res;
  }

  const std::shared_ptr<const SearchGraph> sg_owner = search_graph();  // kept while we read it
  const SearchGraph& sg = *sg_owner;
  q.fit(sg);
  if (++q.generation >= (1u << 31)) {  // wrapped: forget every old tag
    for (Search::State& st : q.state) st.tag = 0;
    q.generation = 1;
  }
  const std::uint32_t open_tag = q.generation << 1, closed_tag = open_tag | 1u;
  const double Gamma = safety_factor;
  if (q.cost_generation == 0 || Gamma != q.cost_gamma) {  // the cached arc costs are stale
    if (++q.cost_generation == 0) {
      std::fill(q.cost_stamp.begin(), q.cost_stamp.end(), 0);
      q.cost_generation = 1;
    }
    q.cost_gamma = Gamma;
  }
  const std::uint32_t cost_generation = q.cost_generation;

  // raw views of the buffers for the inner loop
  Search::State* const state = q.state.data();
  const SearchGraph::Place* const place = sg.place.data();
  const int* const first_arc = sg.first_arc.data();
  const int* const arc_to = sg.arc_to.data();
  const SearchGraph::ArcData* const arc_data = sg.arc_data.data();
  double* const arc_cost = q.arc_cost.data();
  std::uint32_t* const cost_stamp = q.cost_stamp.data();
  int* const pos = q.heap_pos.data();
  OpenEntry* const heap = q.open.data();
  std::size_t size = 0;  // heap[size..] are sentinels

  // open list entry of slot v reached with cost gv: f = gv + h, h the Euclidean distance to the
  // goal (eq. 7)
  const double gx = t.p.x, gy = t.p.y, gz = t.p.z;
  const auto entry = [&](int v, double gv) {
    const SearchGraph::Place& pv = place[v];
    const double dx = pv.x - gx, dy = pv.y - gy, dz = pv.z - gz;
    return OpenEntry{order_bits(gv + std::sqrt(dx * dx + dy * dy + dz * dz)),
                     static_cast<std::uint32_t>(pv.node), static_cast<std::uint32_t>(v)};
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

  // A* (eq. 7). A closed slot gets g = -inf, so that no arc improves it and one test on g
  // covers both closed and open slots.
  constexpr double inf = std::numeric_limits<double>::infinity();
  const int s_slot = sg.slot_of[s.node], t_slot = sg.slot_of[t.node];
  state[s_slot] = {s.d * (Gamma * s.w + 1.0), open_tag, -1};
  sift_up(size++, entry(s_slot, state[s_slot].g));
  double goal_g = 0;
  int expanded = 0;
  bool reached = false;
  while (size > 0) {
    const int u = pop();
#if defined(__GNUC__) || defined(__clang__)
    if (size > 0) {  // the next slot to expand is often the current first: fetch its arcs
      __builtin_prefetch(arc_to + first_arc[heap[0].slot]);
      __builtin_prefetch(arc_cost + first_arc[heap[0].slot]);
    }
#endif
    Search::State& su = state[u];
    const double gu = su.g;
    su.g = -inf;
    su.tag = closed_tag;
    ++expanded;
    if (u == t_slot) {
      goal_g = gu;
      reached = true;
      break;
    }
    const int k0 = first_arc[u], k1 = first_arc[u + 1];
    if (cost_stamp[u] != cost_generation) {  // first expansion of u with this Gamma
      for (int k = k0; k < k1; ++k)
        arc_cost[k] = arc_data[k].d * (Gamma * arc_data[k].w + 1.0);  // eq. 7
      cost_stamp[u] = cost_generation;
    }
    for (int k = k0; k < k1; ++k) {
      const int v = arc_to[k];
      Search::State& sv = state[v];
      const double gv = gu + arc_cost[k];
      const bool seen = (sv.tag | 1u) == closed_tag;  // open or closed in this search
      if (!seen | (gv < sv.g)) {  // v is new, or open and reached more cheaply
        const std::size_t i = seen ? static_cast<std::size_t>(pos[v]) : size++;
        sv = {gv, open_tag, k};
        sift_up(i, entry(v, gv));
      }
    }
  }
  std::fill(heap, heap + size, kSentinel);  // leave the open list empty
  res.expanded = expanded;
  if (!reached) {
    res.status = PlanStatus::NoPath;
    res.message = "start and goal are not connected on the graph";
    return res;
  }

  // walk back from the goal slot, arc by arc; the tail of arc k is the slot whose arc range
  // holds k
  std::vector<int>& chain = q.chain;  // arcs, goal end first
  chain.clear();
  for (int v = t_slot; state[v].parent_arc >= 0;) {
    const int k = state[v].parent_arc;
    chain.push_back(k);
    v = static_cast<int>(std::upper_bound(sg.first_arc.begin(), sg.first_arc.end(), k) - sg.first_arc.begin()) - 1;
  }
  Path& path = res.path;
  const std::size_t waypoints = chain.size() + 3;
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
  for (auto it = chain.rbegin(); it != chain.rend(); ++it) {
    const int v = place[arc_to[*it]].node;
    add(g.node(v).p, v, arc_data[*it].w);  // the weight of the edge the search took
  }
  if (!goal_on_node) add(t.p, -1, t.w);
  if (path.points.size() == 1) add(path.points.front(), path.node_ids.front(), 0.0);
  res.cost = goal_g + t.d * (Gamma * t.w + 1.0);
  res.metrics = path_metrics(path);
  res.metrics.direct_distance = std::hypot(goal.x - start.x, goal.y - start.y);
  res.smoothed = smooth_moving_average(path.points, params_.smoothing_step, params_.smoothing_window);
  res.status = PlanStatus::Found;
  return res;
}

}  // namespace trg
