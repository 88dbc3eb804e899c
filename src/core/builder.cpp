// Wavefront construction of the TRG (paper Sec. III-B).
#include "trg/builder.hpp"

#include <algorithm>
#include <cmath>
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

GraphBuilder::GraphBuilder(const ElevationMap& map, const Params& params) : risk_(map, params) {}

namespace {
// A uniform double in [0, 1) from 53 random bits: unlike std::uniform_real_distribution, the
// same on every standard library, so a seed gives the same graph everywhere.
double unit_double(std::mt19937_64& rng) { return static_cast<double>(rng() >> 11) * 0x1.0p-53; }
}  // namespace

BuildResult GraphBuilder::build(Point2 start, const BuildProgress& progress) const {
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
  expand(res.graph, {res.root}, rng, res.stats, nullptr, progress);
  // eq. 2: valid = stable (every node is) and reachable (at least one edge)
  Graph& g = res.graph;
  for (int i = 0; i < g.node_count(); ++i)
    g.set_state(i, g.node(i).degree > 0 ? NodeState::Valid : NodeState::Invalid);
  if (progress) progress(g.node_count(), 0);
  return res;
}

std::vector<int> GraphBuilder::expand(Graph& g, std::vector<int> queue, std::mt19937_64& rng, BuildStats& st,
                                      const Box* bounds, const BuildProgress& progress) const {
  const ElevationMap& map = risk_.map();
  const Params& prm = risk_.params();
  std::vector<int> added;
  std::size_t head = 0;  // FIFO: queue[head] is the next reference node
  std::vector<int> tried;            // nodes already wired (or refused) from the current ref
  const double two_pi = 2.0 * std::numbers::pi;

  while (head < queue.size()) {
    const int ref = queue[head++];
    const Point3 pref = g.node(ref).p;
    tried.clear();
    for (int k = 0; k < prm.samples_per_expansion; ++k) {
      const double theta = two_pi * unit_double(rng);
      const Point2 s{pref.x + prm.r_exp * std::cos(theta), pref.y + prm.r_exp * std::sin(theta)};
      ++st.samples;
      if (!map.contains(s) || (bounds && !bounds->contains(s))) {
        ++st.discarded_off_map;
        continue;
      }
      // A sample within r_robot of an existing node merges with it (case ii) if it is stable,
      // and is discarded otherwise (case i). Either way nothing changes once ref and that node
      // are wired (or the edge was refused), so the stability test is skipped then: the same
      // graph with fewer tests. The counters count such samples as merged.
      const int near = g.nearest_node_within(s, prm.r_robot);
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
      const NodeEval ne = risk_.evaluate_node(s);
      if (!ne.stable) {
        ++st.discarded_unstable;
        continue;
      }
      // case (ii): an existing node within r_robot: merge, wire ref to it
      if (near >= 0) {
        ++st.merged;
        tried.push_back(near);
        ++st.edge_checks;
        const EdgeEval e = risk_.evaluate_edge(pref, g.node(near).p);
        if (e.feasible()) g.add_edge(ref, near, e.d, e.w);
        continue;
      }
      // case (i), reachability: the motion from ref to the sample must be feasible (eq. 3)
      const Point3 ps{s.x, s.y, ne.z};
      ++st.edge_checks;
      const EdgeEval eref = risk_.evaluate_edge(pref, ps);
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
      added.push_back(id);
      queue.push_back(id);
      g.add_edge(ref, id, eref.d, eref.w);
      tried.push_back(id);
      g.for_each_node_within(s, prm.r_exp, [&](int other, double) {
        if (other == id || other == ref || g.node(other).state == NodeState::Invalid) return;
        ++st.edge_checks;
        const EdgeEval e = risk_.evaluate_edge(g.node(other).p, ps);
        if (e.feasible()) g.add_edge(other, id, e.d, e.w);
      });
    }
    if (progress && (head & 1023) == 0) progress(g.node_count(), static_cast<int>(queue.size() - head));
  }
  return added;
}

}  // namespace trg
