// Hierarchical graph management (paper Sec. III-C).
#include "trg/manager.hpp"

#include "merge_boxes.hpp"

#include <algorithm>
#include <initializer_list>
#include <cmath>
#include <stdexcept>

namespace trg {

namespace {
// Seed of the management expansions, apart from the initial build's stream.
constexpr std::uint64_t kManagerStream = 0x9e3779b97f4a7c15ULL;

Box shrink(const Box& b, double by) { return {b.x0 + by, b.y0 + by, b.x1 - by, b.y1 - by}; }

/// Turns node i invalid (eq. 1 failed) and removes its edges; returns how many it had.
int drop_node(Graph& g, int i) {
  g.set_state(i, NodeState::Invalid);
  int removed = 0;
  for (; g.node(i).first_half >= 0; ++removed) g.remove_edge(g.node(i).first_half >> 1);
  return removed;
}

enum class EdgeCheck { Kept, Reweighted, Removed };
/// Re-checks live edge e between its nodes' current positions (eq. 3-4): removes it when it is no
/// longer feasible, else stores its new length, weight and avoid factor when they changed.
EdgeCheck recheck_edge(Graph& g, const RiskModel& risk, int e) {
  const Edge ed = g.edge(e);
  const EdgeEval ev = risk.evaluate_edge(g.node(ed.a).p, g.node(ed.b).p);
  if (!ev.feasible()) {
    g.remove_edge(e);
    return EdgeCheck::Removed;
  }
  if (ev.d == ed.d && ev.w == ed.w && static_cast<float>(ev.avoid) == ed.avoid) return EdgeCheck::Kept;
  g.set_edge(e, ev.d, ev.w, static_cast<float>(ev.avoid));
  return EdgeCheck::Reweighted;
}
}  // namespace

GraphManager::GraphManager(ElevationMap known, const Params& params)
    : params_(params), map_(std::move(known)), zones_(map_), builder_(map_, params_, &zones_),
      graph_(map_.x_min(), map_.y_min(), map_.x_max(), map_.y_max(), params_.r_exp),
      rng_(params_.seed ^ kManagerStream) {}

BuildStatus GraphManager::build_from(Point2 start, const BuildProgress& progress, const Parallel* parallel) {
  BuildResult r = builder_.build(start, progress, parallel);
  if (r.status == BuildStatus::Ok) adopt(std::move(r.graph));
  return r.status;
}

Box GraphManager::integrate(const ElevationMap& local) {
  const double res = map_.resolution();
  if (local.empty()) throw std::invalid_argument("local measurement is empty");
  if (std::abs(local.resolution() - res) > 1e-9 * res)
    throw std::invalid_argument("local measurement resolution " + std::to_string(local.resolution()) +
                                " m differs from the map's " + std::to_string(res) + " m");
  const double fc = (local.x_min() - map_.x_min()) / res, fr = (map_.y_max() - local.y_max()) / res;
  const double c0 = std::round(fc), r0 = std::round(fr);
  if (std::abs(fc - c0) > 1e-6 || std::abs(fr - r0) > 1e-6)
    throw std::invalid_argument("local measurement is not aligned to the map's grid");
  const int dc = static_cast<int>(c0), dr = static_cast<int>(r0);
  const int row_lo = std::max(0, dr), row_hi = std::min(map_.rows(), dr + local.rows());
  const int col_lo = std::max(0, dc), col_hi = std::min(map_.cols(), dc + local.cols());
  if (row_lo >= row_hi || col_lo >= col_hi) return {0, 0, -1, -1};  // empty: off the map
  for (int r = row_lo; r < row_hi; ++r)
    for (int c = col_lo; c < col_hi; ++c) {
      const float h = local.at(r - dr, c - dc);
      if (!std::isnan(h)) map_.at(r, c) = h;  // a cell not measured keeps what was known
    }
  return {map_.x_min() + col_lo * res, map_.y_max() - row_hi * res, map_.x_min() + col_hi * res,
          map_.y_max() - row_lo * res};
}

bool GraphManager::covered(Point2 u, int self) const {
  bool hit = false;
  graph_.for_each_node_within(u, params_.r_exp, [&](int n, double) { hit = hit || n != self; });
  return hit;
}

bool GraphManager::outward_uncovered(int i, Point2 robot, Point2* outward) const {
  const Node& n = graph_.node(i);
  if (n.state == NodeState::Invalid) return false;
  const double dx = n.p.x - robot.x, dy = n.p.y - robot.y, len = std::hypot(dx, dy);
  if (len < 1e-9) return false;  // the robot stands on it: no outward direction
  // eq. 5: u_i = p_i + 2 r_robot (p_i - p_cur) / |p_i - p_cur|
  const Point2 u{n.p.x + 2.0 * params_.r_robot * dx / len, n.p.y + 2.0 * params_.r_robot * dy / len};
  if (outward) *outward = u;
  return !covered(u, i);
}

RecheckStats recheck_graph(Graph& graph, const ElevationMap& map, const Params& params, const ZoneMask* zones) {
  RecheckStats st;
  const RiskModel risk(map, params, zones);
  std::vector<char> was_valid(graph.node_count(), 0);
  // nodes (eq. 1): an unstable node loses its edges
  for (int i = 0; i < graph.node_count(); ++i) {
    const Node& n = graph.node(i);
    if (n.state == NodeState::Invalid) continue;
    was_valid[i] = 1;
    ++st.nodes_checked;
    const NodeEval ne = risk.evaluate_node({n.p.x, n.p.y});
    if (!ne.stable) {
      st.edges_dropped += drop_node(graph, i);
    } else if (ne.z != n.p.z) {
      graph.set_height(i, ne.z);
    }
  }
  // edges between the nodes that stayed (eq. 3-4), with their new heights
  for (int e = 0; e < graph.edge_count(); ++e) {
    if (!graph.edge(e).alive) continue;
    ++st.edges_checked;
    switch (recheck_edge(graph, risk, e)) {
      case EdgeCheck::Removed: ++st.edges_dropped; break;
      case EdgeCheck::Reweighted: ++st.edges_reweighted; break;
      case EdgeCheck::Kept: break;
    }
  }
  // reachability (eq. 2)
  for (int i = 0; i < graph.node_count(); ++i) {
    if (graph.node(i).state != NodeState::Invalid && graph.node(i).degree == 0) graph.set_state(i, NodeState::Invalid);
    if (was_valid[i] && graph.node(i).state == NodeState::Invalid) ++st.nodes_dropped;
  }
  return st;
}

UpdateStats GraphManager::update(const ElevationMap& local, Point2 robot) {
  const Box b = integrate(local);
  return update(robot, b);
}

void GraphManager::recheck_window(const Box& window, const std::vector<int>& local, const std::vector<int>& seeds,
                                  UpdateStats& st) {
  const RiskModel& risk = builder_.risk();
  const auto is_seed = [&](int i) { return std::binary_search(seeds.begin(), seeds.end(), i); };

  // stability of the other local nodes on the new terrain (eq. 1); an invalid node loses its edges
  for (int i : local) {
    if (is_seed(i)) continue;
    const Node& n = graph_.node(i);
    const NodeEval ne = risk.evaluate_node({n.p.x, n.p.y});
    if (ne.stable) {
      if (ne.z != n.p.z) graph_.set_height(i, ne.z);
      if (n.state == NodeState::Invalid) {
        graph_.set_state(i, NodeState::Valid);  // reachability is settled below
        ++st.revalidated;
      }
    } else if (n.state != NodeState::Invalid) {
      st.edges_removed += drop_node(graph_, i);
      ++st.invalidated;
    }
  }

  // edges between valid local nodes (eq. 3-4): re-check and re-weight the existing ones, wire
  // the feasible pairs within r_exp that have none (as construction would)
  const auto usable = [&](int v) {
    return graph_.node(v).state != NodeState::Invalid && window.contains({graph_.node(v).p.x, graph_.node(v).p.y});
  };
  std::vector<int> edges_of;
  std::vector<std::pair<double, int>> near;  // reused for every local node
  for (int u : local) {
    if (graph_.node(u).state == NodeState::Invalid) continue;
    edges_of.clear();
    graph_.for_each_edge(u, [&](int e, int v) {
      if (v > u && usable(v)) edges_of.push_back(e);
    });
    std::sort(edges_of.begin(), edges_of.end());
    for (int e : edges_of) {
      ++st.edges_checked;
      if (recheck_edge(graph_, risk, e) == EdgeCheck::Removed) ++st.edges_removed;
    }
    near.clear();
    const Point3 pu = graph_.node(u).p;
    graph_.for_each_node_within({pu.x, pu.y}, params_.r_exp, [&](int v, double d) {
      if (v > u && usable(v)) near.emplace_back(d, v);
    });
    std::sort(near.begin(), near.end());
    for (const auto& [d, v] : near) {
      if (graph_.has_edge(u, v)) continue;
      ++st.edges_checked;
      const EdgeEval ev = risk.evaluate_edge(pu, graph_.node(v).p);
      if (ev.feasible()) {
        graph_.add_edge(u, v, ev.d, ev.w, static_cast<float>(ev.avoid));
        ++st.edges_added;
      }
    }
  }

  // Ours: the ring just outside the window. A node whose circle reaches into the window, and an
  // edge whose ellipse does, see newly measured cells too: re-checked as well (removed or
  // re-weighted, never wired anew), so that no edge with both ends outside crosses a wall the
  // window has just seen at its corner (the paper re-checks edges between local nodes only).
  {
    const double reach = params_.r_exp + params_.r_robot;
    std::vector<int> ring;
    graph_.for_each_node_in_box(window.x0 - reach, window.y0 - reach, window.x1 + reach, window.y1 + reach, [&](int n) {
      if (!window.contains({graph_.node(n).p.x, graph_.node(n).p.y})) ring.push_back(n);
    });
    std::sort(ring.begin(), ring.end());
    const auto box_distance = [&](double x, double y) {
      const double dx = std::max({window.x0 - x, 0.0, x - window.x1}), dy = std::max({window.y0 - y, 0.0, y - window.y1});
      return std::hypot(dx, dy);
    };
    for (int i : ring) {
      const Node& n = graph_.node(i);
      if (box_distance(n.p.x, n.p.y) > params_.r_robot) continue;  // its circle stays outside
      const NodeEval ne = risk.evaluate_node({n.p.x, n.p.y});
      if (ne.stable) {
        if (ne.z != n.p.z && n.state != NodeState::Invalid) graph_.set_height(i, ne.z);
      } else if (n.state != NodeState::Invalid) {
        st.edges_removed += drop_node(graph_, i);
        ++st.invalidated;
      }
    }
    for (int u : ring) {
      if (graph_.node(u).state == NodeState::Invalid) continue;
      edges_of.clear();
      graph_.for_each_edge(u, [&](int e, int v) {
        // edges between two local nodes were re-checked above; between two ring nodes, once
        const bool v_local = window.contains({graph_.node(v).p.x, graph_.node(v).p.y});
        if (v_local || v > u) edges_of.push_back(e);
      });
      std::sort(edges_of.begin(), edges_of.end());
      for (int e : edges_of) {
        const Edge ed = graph_.edge(e);
        const Point3 &pa = graph_.node(ed.a).p, &pb = graph_.node(ed.b).p;
        // the ellipse lies within r_robot of the segment: skip edges that stay clear of the window
        const double mx = 0.5 * (pa.x + pb.x), my = 0.5 * (pa.y + pb.y), half = 0.5 * std::hypot(pb.x - pa.x, pb.y - pa.y);
        if (box_distance(mx, my) > half + params_.r_robot) continue;
        ++st.edges_checked;
        if (recheck_edge(graph_, risk, e) == EdgeCheck::Removed) ++st.edges_removed;
      }
      if (graph_.node(u).degree == 0) graph_.set_state(u, NodeState::Invalid);
    }
  }

}

UpdateStats GraphManager::update(Point2 robot, const Box& window) {
  UpdateStats st;
  const RiskModel& risk = builder_.risk();
  const Box expand_box = shrink(window, params_.r_exp);  // expansion wires only inside the window

  if (graph_.node_count() == 0) {  // no prior graph: root it at the robot
    if (!map_.contains(robot) || !window.contains(robot)) return st;
    const NodeEval ne = risk.evaluate_node(robot);
    if (!ne.stable) return st;
    const int root = graph_.add_node({robot.x, robot.y, ne.z});
    st.rooted = true;
    const std::vector<int> added = builder_.expand(graph_, {root}, rng_, stats_, &expand_box);
    st.nodes_added = static_cast<int>(added.size());
  }

  // V_l: the nodes in the window, ascending (the spatial index's order is not)
  std::vector<int> local;
  graph_.for_each_node_in_box(window.x0, window.y0, window.x1, window.y1, [&](int n) { local.push_back(n); });
  std::sort(local.begin(), local.end());
  st.local_nodes = static_cast<int>(local.size());

  // frontier nodes before the update (eq. 5): expansion seeds, not re-checked (Sec. III-C)
  std::vector<int> seeds;
  for (int i : local)
    if (outward_uncovered(i, robot, nullptr)) seeds.push_back(i);
  recheck_window(window, local, seeds, st);

  // expansion from the frontier nodes, inside the window (Sec. III-C), then eq. 6: the new
  // nodes and edges are part of the global graph already
  if (!seeds.empty()) {
    const std::vector<int> added = builder_.expand(graph_, seeds, rng_, stats_, &expand_box);
    st.nodes_added += static_cast<int>(added.size());
    for (int n : added)
      if (window.contains({graph_.node(n).p.x, graph_.node(n).p.y})) local.push_back(n);
  }

  // reachability (eq. 2) and frontier states (eq. 5) of the local nodes. Ours: a node whose
  // outward point is off the map, on known ground the robot cannot stand on, or on known ground
  // where expansion could have placed a node but did not, borders ground the graph can never
  // take and is no frontier (eq. 5 alone would keep it one forever and offer it as a sub-goal).
  for (int i : local) {
    const Node& n = graph_.node(i);
    if (n.state == NodeState::Invalid) continue;
    if (n.degree == 0) {
      graph_.set_state(i, NodeState::Invalid);
      continue;
    }
    Point2 u;
    bool frontier = outward_uncovered(i, robot, &u);
    if (frontier) {
      if (!map_.contains(u)) {
        frontier = false;
      } else {
        const NodeEval ue = risk.evaluate_node(u);
        const bool known = ue.known_fraction >= params_.min_known_fraction;
        if (ue.off_map && params_.footprint_on_map) frontier = false;  // the map's edge: no ground beyond
        else if (known && (!ue.stable || expand_box.contains(u))) frontier = false;
      }
    }
    const NodeState s = frontier ? NodeState::Frontier : NodeState::Valid;
    if (n.state != s) graph_.set_state(i, s);
    st.frontier += frontier;
  }
  return st;
}

UpdateStats GraphManager::set_zones(ZoneMask zones) {
  if (!zones.empty() && !zones.fits(map_)) throw std::invalid_argument("set_zones: the zones do not lie on the map's grid");
  if (zones.empty()) zones = ZoneMask(map_);
  const double reach = params_.r_robot + params_.r_exp;
  // regions whose windows or rings would overlap are one (many small zones on a fine grid
  // re-checked the same nodes once per region: 729 zones cost 2x a build on olinda at 1 cm)
  // boxes within 4 reach of each other are joined: a box's re-check window (grown by reach) and
  // its ring (another reach) reach 2 reach out, so those of the boxes left overlap nowhere and
  // no node is re-checked twice; at worst one box
  const std::vector<Box> changed = detail::merge_near(zones.difference(zones_, map_), 4.0 * reach);
  const std::vector<Box> freed = zones.freed(zones_, map_);
  zones_ = std::move(zones);
  UpdateStats st;
  if (changed.empty()) return st;
  // every node whose circle meets a changed cell lies within r_robot of its region's box, and
  // both ends of every edge whose ellipse meets one within r_robot + r_exp (the ellipse lies
  // within r_robot of its segment): with them all local, a zone that goes gives back the nodes
  // and the edges it took (the ring re-check outside a window only removes). One window per
  // region: two small zones far apart re-check two small windows, not the map between them.
  const auto grown = [&](const Box& b) { return Box{b.x0 - reach, b.y0 - reach, b.x1 + reach, b.y1 + reach}; };
  std::vector<int> local, in_window;
  for (const Box& region : changed) {
    const Box window = grown(region);
    in_window.clear();
    graph_.for_each_node_in_box(window.x0, window.y0, window.x1, window.y1, [&](int n) { in_window.push_back(n); });
    std::sort(in_window.begin(), in_window.end());
    st.local_nodes += static_cast<int>(in_window.size());
    recheck_window(window, in_window, {}, st);
    local.insert(local.end(), in_window.begin(), in_window.end());
  }
  // Ground the old zones forbade and no node covers (a graph built round a zone that is now
  // gone): grown into from the nodes around it, as construction would (Sec. III-B), inside the
  // freed region and the reach around it. Ground whose nodes came back above needs no growth:
  // the check walks the freed region at r_robot spacing for a standable point with no node
  // within r_exp. The seeds are the nodes near those points, not every node of the region (a
  // region can be the whole map: re-expanding all its nodes cost more than the build).
  const RiskModel& risk = builder_.risk();
  const double step = params_.r_robot, seed_r = 2.0 * params_.r_exp + step;
  for (const Box& region : freed) {
    std::vector<int> seeds;
    for (double y = region.y0 + 0.5 * step; y < region.y1 + 0.5 * step; y += step)
      for (double x = region.x0 + 0.5 * step; x < region.x1 + 0.5 * step; x += step) {
        const Point2 q{std::min(x, region.x1), std::min(y, region.y1)};
        bool near = false;
        graph_.for_each_node_within(q, params_.r_exp, [&](int n, double) { near = near || graph_.node(n).state != NodeState::Invalid; });
        if (near || !risk.evaluate_node(q).stable) continue;
        graph_.for_each_node_within(q, seed_r, [&](int n, double) {
          if (graph_.node(n).state != NodeState::Invalid) seeds.push_back(n);
        });
      }
    if (seeds.empty()) continue;
    std::sort(seeds.begin(), seeds.end());
    seeds.erase(std::unique(seeds.begin(), seeds.end()), seeds.end());
    const Box grow = grown(region);
    const std::vector<int> added = builder_.expand(graph_, seeds, rng_, stats_, &grow);
    st.nodes_added += static_cast<int>(added.size());
    local.insert(local.end(), added.begin(), added.end());
  }
  // reachability (eq. 2) of the nodes it touched
  for (int i : local)
    if (graph_.node(i).state != NodeState::Invalid && graph_.node(i).degree == 0) graph_.set_state(i, NodeState::Invalid);
  return st;
}

std::vector<int> GraphManager::frontier_nodes() const {
  std::vector<int> out;
  for (int i = 0; i < graph_.node_count(); ++i)
    if (graph_.node(i).state == NodeState::Frontier) out.push_back(i);
  return out;
}

}  // namespace trg
