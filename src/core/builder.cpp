// Wavefront construction of the TRG (paper Sec. III-B).
#include "trg/builder.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <random>
#include <vector>

namespace trg {

const char* to_string(BuildStatus s) {
  switch (s) {
    case BuildStatus::Ok: return "ok";
    case BuildStatus::StartOffMap: return "start is off the map";
    case BuildStatus::StartUnknown: return "too little terrain is known around the start";
    case BuildStatus::StartNotStandable: return "the robot cannot stand at the start (eq. 1)";
  }
  return "?";
}

GraphBuilder::GraphBuilder(const ElevationMap& map, const Params& params, const ZoneMask* zones) : risk_(map, params, zones) {}

namespace {
// A uniform double in [0, 1) from 53 random bits: unlike std::uniform_real_distribution, the
// same on every standard library, so a seed gives the same graph everywhere.
double unit_double(std::mt19937_64& rng) { return static_cast<double>(rng() >> 11) * 0x1.0p-53; }
}  // namespace

BuildResult GraphBuilder::build(Point2 start, const BuildProgress& progress, const Parallel* parallel, const Box* bounds) const {
  const ElevationMap& map = risk_.map();
  const Params& prm = risk_.params();
  BuildResult res;
  res.graph = Graph(map.x_min(), map.y_min(), map.x_max(), map.y_max(), prm.r_exp);
  if (!std::isfinite(start.x) || !std::isfinite(start.y) || !map.contains(start)) {
    res.status = BuildStatus::StartOffMap;
    return res;
  }
  const NodeEval root_eval = risk_.evaluate_node(start);
  if (root_eval.known_fraction < prm.min_known_fraction) {
    res.status = BuildStatus::StartUnknown;
    return res;
  }
  if (!root_eval.stable) {
    res.status = BuildStatus::StartNotStandable;
    return res;
  }

  std::mt19937_64 rng(prm.seed);
  res.root = res.graph.add_node({start.x, start.y, root_eval.z});
  expand(res.graph, {res.root}, rng, res.stats, bounds, progress, parallel);
  // eq. 2: valid = stable (every node is) and reachable (at least one edge)
  Graph& g = res.graph;
  for (int i = 0; i < g.node_count(); ++i)
    g.set_state(i, g.node(i).degree > 0 ? NodeState::Valid : NodeState::Invalid);
  if (progress) progress(g.node_count(), 0);
  return res;
}

namespace {
// What the workers computed ahead for one sample of a reference node (see GraphBuilder). The
// batch's samples are first sorted by what the wavefront will most likely do with them, in its
// order, assuming every sample that finds no node near it becomes one ("tentative"); the
// workers then evaluate what that course needs, in two rounds (nodes, then edges, since an edge
// to a tentative node needs its height). A wrong guess costs work, never the result: the
// wavefront takes an evaluation only when its inputs are the ones it needs.
struct Ahead {
  enum class Guess : std::uint8_t { Skip, Merge, MergeTentative, New };
  Guess guess = Guess::Skip;
  int near = -1;       // Merge: the existing node within r_robot; MergeTentative: the sample index
  // round 0: the sample off the map (or the bounds), else the nearest node within r_robot of
  // the graph as it was at the batch's start (-1: none), its distance, and whether it takes
  // no edge from the ref (itself, Invalid, or wired to it already)
  bool off = false;
  int near_g = -1;
  double near_g_d = 0.0;
  bool near_g_done = false;
  bool has_node = false, has_ref_edge = false, has_merge_edge = false;
  NodeEval node;
  EdgeEval ref_edge, merge_edge;
  // New: edges from nodes within r_exp: (existing node index, or -1 - tentative sample index)
  std::vector<std::pair<int, EdgeEval>> wires;
};

// Items (sample indices or node indices) filed by cells of side `cell` [m] in a small hash
// grid: per occupied cell the head of a list through an array the caller keeps (open
// addressing; a batch occupies at most a few thousand cells, so the table stays under half
// full). Used for a batch's tentative nodes and for the nodes it made.
class CellLists {
 public:
  explicit CellLists(double cell, bool used) : cell_(cell), table_(used ? kSlots : 0, Slot{0, -1}) {}
  /// Puts `item` at the head of p's cell; returns the old head (the caller's next link).
  int push(Point2 p, int item) {
    const std::int64_t k = key(col(p.x), col(p.y));
    Slot& s = find(k);
    if (s.head < 0) {
      s.key = k;
      used_.push_back(static_cast<std::size_t>(&s - table_.data()));
    }
    const int old = s.head;
    s.head = item;
    return old;
  }
  /// Calls f(head) for the list of every cell that meets the square [p - r, p + r].
  template <class F>
  void for_each_list_near(Point2 p, double r, F&& f) {
    for (long cy = col(p.y - r), cy1 = col(p.y + r); cy <= cy1; ++cy)
      for (long cx = col(p.x - r), cx1 = col(p.x + r); cx <= cx1; ++cx) f(find(key(cx, cy)).head);
  }
  void clear() {
    for (const std::size_t h : used_) table_[h] = Slot{0, -1};
    used_.clear();
  }

 private:
  static constexpr std::size_t kSlots = 1u << 15;
  struct Slot {
    std::int64_t key;
    int head;
  };
  long col(double v) const { return std::lround(std::floor(v / cell_)); }
  static std::int64_t key(long cx, long cy) { return (static_cast<std::int64_t>(cx) << 32) ^ (cy & 0xffffffffL); }
  Slot& find(std::int64_t k) {
    std::size_t h = static_cast<std::size_t>((static_cast<std::uint64_t>(k) * 0x9E3779B97F4A7C15ull) >> 49);
    for (;; h = (h + 1) & (kSlots - 1))
      if (table_[h].head < 0 || table_[h].key == k) return table_[h];
  }
  double cell_;
  std::vector<Slot> table_;
  std::vector<std::size_t> used_;  // slots in use, to clear them
};
}  // namespace

std::vector<int> GraphBuilder::expand(Graph& g, std::vector<int> queue, std::mt19937_64& rng, BuildStats& st,
                                      const Box* bounds, const BuildProgress& progress, const Parallel* parallel) const {
  const ElevationMap& map = risk_.map();
  const Params& prm = risk_.params();
  const int S = prm.samples_per_expansion;
  std::vector<int> added;
  std::size_t head = 0;  // FIFO: queue[head] is the next reference node
  std::vector<int> tried;            // nodes already wired (or refused) from the current ref
  const double two_pi = 2.0 * std::numbers::pi;
  const bool ahead_mode = parallel && parallel->workers > 1 && parallel->run;

  // evaluating ahead: per batch of reference nodes, their samples' angles (drawn from rng in
  // the order the wavefront draws them) and what the workers computed for them
  std::vector<double> theta;        // batch ref b, sample k -> theta[b * S + k]
  std::vector<Point2> where;        // the sample's position
  std::vector<Ahead> ahead;         // same index
  std::vector<int> created;         // sample index -> the node it created (-1: none yet)
  std::vector<int> tentative;       // sample indices guessed New, in order
  // one model per worker (a model keeps scratch memory), each on cache lines of its own: the
  // scratch vectors' ends change with every height read, and a neighbour's parameters on the
  // same line would travel between the cores
  struct alignas(128) WorkerModel {
    RiskModel risk;
  };
  std::vector<WorkerModel> models;
  std::mt19937_64 batch_rng;        // rng as it was at the start of the batch
  std::size_t batch_begin = 0, batch_end = 0;  // queue[batch_begin, batch_end) have angles
  int batch_nodes = 0;              // nodes in the graph when the batch started
  std::uint64_t drawn_in_batch = 0;  // angles the wavefront has taken from this batch
  // the tentative nodes of a batch by cells of r_exp (a list through grid_next per cell)
  CellLists grid(prm.r_exp, ahead_mode);
  std::vector<int> grid_next;
  const auto for_each_tentative_within = [&](Point2 p, double r, auto&& f) {
    grid.for_each_list_near(p, r, [&](int head) {
      for (int j = head; j >= 0; j = grid_next[j]) {
        const double dx = where[j].x - p.x, dy = where[j].y - p.y;
        if (dx * dx + dy * dy <= r * r) f(j, std::sqrt(dx * dx + dy * dy));
      }
    });
  };
  if (ahead_mode) models.assign(static_cast<std::size_t>(parallel->workers), WorkerModel{risk_});
  // the nodes created in the current batch, in a hash grid like the tentative ones: with round
  // 0's nearest node they give the nearest node of the graph as it is now
  CellLists made(prm.r_exp, ahead_mode);
  std::vector<int> made_next;  // node batch_nodes + i -> next node of its cell
  // the nearest node within r_robot of sample j's position s now, as g.nearest_node_within
  // would find it (the same distances; ties to the lower index): round 0's node, or one made since
  const auto nearest_now = [&](const Ahead& a, Point2 s) {
    int best = a.near_g;
    double best_d = a.near_g_d;
    const double r = prm.r_robot, r2 = r * r;
    made.for_each_list_near(s, r, [&](int head) {
      for (int n = head; n >= 0; n = made_next[n - batch_nodes]) {
        const Point3& q = g.node(n).p;
        const double dx = q.x - s.x, dy = q.y - s.y;
        const double dd = dx * dx + dy * dy;
        if (dd > r2) continue;
        const double d = std::sqrt(dd);
        if (best < 0 || d < best_d || (d == best_d && n < best)) best = n, best_d = d;
      }
    });
    return best;
  };
  const auto start_batch = [&] {
    batch_rng = rng;
    batch_begin = head;
    batch_nodes = g.node_count();
    // a batch: the queue's head, at most 512 refs
    batch_end = std::min(queue.size(), head + 512);
    const std::size_t n = batch_end - batch_begin;
    theta.resize(n * S);
    where.resize(n * S);
    for (double& t : theta) t = two_pi * unit_double(rng);
    ahead.resize(n * S);
    made.clear();
    made_next.clear();
    // round 0: positions and the nearest existing nodes (the graph does not change meanwhile)
    parallel->run(static_cast<int>(n), [&](int b, int) {
      const int ref = queue[batch_begin + b];
      const Point3 pref = g.node(ref).p;
      for (int k = 0; k < S; ++k) {
        const std::size_t j = static_cast<std::size_t>(b) * S + k;
        Ahead& a = ahead[j];
        const Point2 s{pref.x + prm.r_exp * std::cos(theta[j]), pref.y + prm.r_exp * std::sin(theta[j])};
        where[j] = s;
        a.off = !map.contains(s) || (bounds && !bounds->contains(s));
        a.near_g = -1;
        if (a.off) continue;
        // the distance as for_each_node_within computes it, so that nearest_now compares alike
        a.near_g = g.nearest_node_within(s, prm.r_robot);
        if (a.near_g < 0) continue;
        const Point3& q = g.node(a.near_g).p;
        const double dx = q.x - s.x, dy = q.y - s.y;
        a.near_g_d = std::sqrt(dx * dx + dy * dy);
        a.near_g_done = a.near_g == ref || g.node(a.near_g).state == NodeState::Invalid || g.has_edge(ref, a.near_g);
      }
    });
    created.assign(n * S, -1);
    tentative.clear();
    drawn_in_batch = 0;
    grid.clear();
    grid_next.assign(n * S, -1);
    // the guesses, in the wavefront's order
    std::vector<int> guessed;  // this ref's targets so far (node index, or -1 - sample index)
    for (std::size_t b = 0; b < n; ++b) {
      const int ref = queue[batch_begin + b];
      const Point3 pref = g.node(ref).p;
      guessed.clear();
      const auto seen = [&](int key) {
        if (std::find(guessed.begin(), guessed.end(), key) != guessed.end()) return true;
        guessed.push_back(key);
        return false;
      };
      for (int k = 0; k < S; ++k) {
        const std::size_t j = b * S + k;
        Ahead& a = ahead[j];
        a.guess = Ahead::Guess::Skip;
        a.has_node = a.has_ref_edge = a.has_merge_edge = false;
        a.wires.clear();
        const Point2 s = where[j];
        if (a.off) continue;
        int near_t = -1;
        double near_t_d = 0.0;
        for_each_tentative_within(s, prm.r_robot, [&](int t, double d) {
          if (near_t < 0 || d < near_t_d) near_t = t, near_t_d = d;
        });
        const int near_g = a.near_g;
        if (near_t >= 0 && (near_g < 0 || near_t_d < a.near_g_d)) {
          // merges with a node an earlier sample of the batch will likely add: not one of this
          // ref's own (tried already), not one within r_exp of the ref (wired to it when added),
          // not one this ref met already
          const bool wired = std::hypot(where[near_t].x - pref.x, where[near_t].y - pref.y) <= prm.r_exp;
          if (static_cast<std::size_t>(near_t) / S != b && !wired && !seen(-1 - near_t))
            a.guess = Ahead::Guess::MergeTentative, a.near = near_t;
          continue;
        }
        if (near_g >= 0) {
          if (!a.near_g_done && !seen(near_g))
            a.guess = Ahead::Guess::Merge, a.near = near_g;
          continue;
        }
        a.guess = Ahead::Guess::New;
        tentative.push_back(static_cast<int>(j));
        grid_next[j] = grid.push(s, static_cast<int>(j));
      }
    }
    // round 1: the nodes
    parallel->run(static_cast<int>(n), [&](int b, int worker) {
      const RiskModel& risk = models[static_cast<std::size_t>(worker)].risk;
      for (int k = 0; k < S; ++k) {
        Ahead& a = ahead[static_cast<std::size_t>(b) * S + k];
        if (a.guess == Ahead::Guess::Skip) continue;
        a.node = risk.evaluate_node(where[static_cast<std::size_t>(b) * S + k]);
        a.has_node = true;
      }
    });
    // round 2: the edges those nodes would get
    parallel->run(static_cast<int>(n), [&](int b, int worker) {
      const RiskModel& risk = models[static_cast<std::size_t>(worker)].risk;
      const int ref = queue[batch_begin + b];
      const Point3 pref = g.node(ref).p;
      for (int k = 0; k < S; ++k) {
        const std::size_t j = static_cast<std::size_t>(b) * S + k;
        Ahead& a = ahead[j];
        if (a.guess == Ahead::Guess::Skip || !a.node.stable) continue;
        if (a.guess == Ahead::Guess::Merge) {
          a.merge_edge = risk.evaluate_edge(pref, g.node(a.near).p);
          a.has_merge_edge = true;
          continue;
        }
        if (a.guess == Ahead::Guess::MergeTentative) {
          const Ahead& t = ahead[static_cast<std::size_t>(a.near)];
          if (!t.node.stable) continue;
          a.merge_edge = risk.evaluate_edge(pref, {where[a.near].x, where[a.near].y, t.node.z});
          a.has_merge_edge = true;
          continue;
        }
        const Point2 s = where[j];
        const Point3 ps{s.x, s.y, a.node.z};
        a.ref_edge = risk.evaluate_edge(pref, ps);
        a.has_ref_edge = true;
        if (!a.ref_edge.feasible()) continue;
        g.for_each_node_within(s, prm.r_exp, [&](int other, double) {
          if (other == ref || g.node(other).state == NodeState::Invalid) return;
          a.wires.emplace_back(other, risk.evaluate_edge(g.node(other).p, ps));
        });
        // tentative nodes of earlier samples (other refs', and this ref's own earlier ones)
        for_each_tentative_within(s, prm.r_exp, [&](int t, double) {
          if (static_cast<std::size_t>(t) >= j) return;
          const Ahead& at = ahead[static_cast<std::size_t>(t)];
          if (!at.node.stable || !at.has_node) return;
          a.wires.emplace_back(-1 - t, risk.evaluate_edge({where[t].x, where[t].y, at.node.z}, ps));
        });
        std::sort(a.wires.begin(), a.wires.end(), [](const auto& x, const auto& y) { return x.first < y.first; });
      }
    });
  };
  // a node's key in a batch's wire lists: its index if it existed at the batch's start, else
  // -1 - (the sample that created it)
  std::vector<int> created_by;  // node batch_nodes + i was created by sample created_by[i]
  const auto key_of = [&](int node) { return node < batch_nodes ? node : -1 - created_by[node - batch_nodes]; };

  while (head < queue.size()) {
    if (ahead_mode && head >= batch_end) {
      start_batch();
      created_by.clear();
    }
    const int ref = queue[head++];
    const Point3 pref = g.node(ref).p;
    const std::size_t j0 = ahead_mode ? (head - 1 - batch_begin) * S : 0;  // the ref's first sample
    tried.clear();
    for (int k = 0; k < S; ++k) {
      Ahead* const a = ahead_mode ? &ahead[j0 + k] : nullptr;
      Point2 s;
      if (a) {
        s = where[j0 + k];  // the same position, computed when the batch was guessed
        ++drawn_in_batch;
      } else {
        const double t = two_pi * unit_double(rng);
        s = {pref.x + prm.r_exp * std::cos(t), pref.y + prm.r_exp * std::sin(t)};
      }
      ++st.samples;
      if (a ? a->off : !map.contains(s) || (bounds && !bounds->contains(s))) {
        ++st.discarded_off_map;
        continue;
      }
      // A sample within r_robot of an existing node merges with it (case ii) if it is stable,
      // and is discarded otherwise (case i). Either way nothing changes once ref and that node
      // are wired (or the edge was refused), so the stability test is skipped then: the same
      // graph with fewer tests. The counters count such samples as merged.
      const int near = a ? nearest_now(*a, s) : g.nearest_node_within(s, prm.r_robot);
      // (an Invalid node, which graph management leaves in place, takes no new edges)
      const bool near_done = near >= 0 && (near == ref || g.node(near).state == NodeState::Invalid ||
                                           std::find(tried.begin(), tried.end(), near) != tried.end() ||
                                           g.has_edge(ref, near));
      if (near_done) {
        ++st.merged;
        continue;
      }
      // case (i): discard a sample the robot cannot stand on (eq. 1)
      ++st.node_checks;
      const NodeEval ne = a && a->has_node ? a->node : risk_.evaluate_node(s);
      if (!ne.stable) {
        ++st.discarded_unstable;
        continue;
      }
      // case (ii): an existing node within r_robot: merge, wire ref to it
      if (near >= 0) {
        ++st.merged;
        tried.push_back(near);
        ++st.edge_checks;
        // computed ahead for this node: an existing one, or the one a tentative sample created
        const bool same = a && a->has_merge_edge &&
                          ((a->guess == Ahead::Guess::Merge && a->near == near) ||
                           (a->guess == Ahead::Guess::MergeTentative && created[static_cast<std::size_t>(a->near)] == near));
        const EdgeEval e = same ? a->merge_edge : risk_.evaluate_edge(pref, g.node(near).p);
        if (e.feasible()) g.add_edge(ref, near, e.d, e.w, static_cast<float>(e.avoid));
        continue;
      }
      // case (i), reachability: the motion from ref to the sample must be feasible (eq. 3)
      const Point3 ps{s.x, s.y, ne.z};
      ++st.edge_checks;
      const EdgeEval eref = a && a->has_ref_edge ? a->ref_edge : risk_.evaluate_edge(pref, ps);
      if (!eref.feasible()) {
        ++st.discarded_unreachable;
        continue;
      }
      if (g.node_count() >= prm.max_nodes) {
        st.truncated = true;
        head = queue.size();
        break;
      }
      // case (iii): add the node, queue it, wire ref and every node within r_exp
      ++st.added;
      const int id = g.add_node(ps);
      if (ahead_mode) {
        created[j0 + k] = id;
        created_by.push_back(static_cast<int>(j0 + k));
        made_next.push_back(made.push(s, id));
      }
      added.push_back(id);
      queue.push_back(id);
      g.add_edge(ref, id, eref.d, eref.w, static_cast<float>(eref.avoid));
      tried.push_back(id);
      g.for_each_node_within(s, prm.r_exp, [&](int other, double) {
        if (other == id || other == ref || g.node(other).state == NodeState::Invalid) return;
        ++st.edge_checks;
        EdgeEval e;
        bool have = false;
        if (a && !a->wires.empty()) {
          const int key = key_of(other);
          const auto it = std::lower_bound(a->wires.begin(), a->wires.end(), key, [](const auto& x, int o) { return x.first < o; });
          if (it != a->wires.end() && it->first == key) {
            e = it->second;
            have = true;
          }
        }
        if (!have) e = risk_.evaluate_edge(g.node(other).p, ps);
        if (e.feasible()) g.add_edge(other, id, e.d, e.w, static_cast<float>(e.avoid));
      });
    }
    if (progress && (head & 1023) == 0) progress(g.node_count(), static_cast<int>(queue.size() - head));
  }
  // the wavefront took drawn_in_batch angles of the last batch: leave rng where one thread would
  if (ahead_mode && batch_end > batch_begin) {
    rng = batch_rng;
    rng.discard(drawn_in_batch);
  }
  return added;
}

}  // namespace trg
