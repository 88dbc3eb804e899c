// trg: the Traversal Risk Graph as flat arrays (nodes, edges, intrusive adjacency lists) with a
// uniform-grid spatial index. No per-node heap allocation.
#pragma once

#include <cmath>
#include <cstdint>
#include <utility>
#include <vector>

#include "trg/terrain.hpp"

namespace trg {

/// Node state (eq. 2; Frontier comes with graph management, eq. 5).
enum class NodeState : std::uint8_t { Valid = 0, Invalid = 1, Frontier = 2 };

/// Human-readable name of a node state.
const char* to_string(NodeState s);

/// A standable circle of radius r_robot centred at p (z = median height).
struct Node {
  Point3 p;
  NodeState state = NodeState::Valid;
  int first_half = -1;  ///< head of this node's adjacency list (a half-edge index)
  int degree = 0;
};

/// An undirected edge between nodes a and b with length d [m] and risk weight w (eq. 4).
/// A removed edge stays in the array with alive = false until add_edge reuses its slot.
struct Edge {
  int a = -1;
  int b = -1;
  double d = 0.0;
  double w = 0.0;
  float avoid = 0.0f;  ///< avoid zones: the eq. 7 cost of the edge is multiplied by 1 + avoid
  bool alive = true;
};

/// Everything that defines a graph, as plain arrays: what Graph::data() gives and
/// Graph::from_data() takes back (graph files, bindings). The spatial index is not part of it:
/// from_data() rebuilds it from the nodes in index order, which is how add_node() filed them.
struct GraphData {
  double index_x_min = 0.0, index_y_min = 0.0, bucket_size = 1.0;
  int bucket_cols = 1, bucket_rows = 1;
  std::vector<Node> nodes;
  std::vector<Edge> edges;
  std::vector<int> next_half;   ///< 2 per edge: next half-edge in the same node's list, or -1
  std::vector<int> free_edges;  ///< removed edge slots, in reuse order (last one reused first)
};

/// The graph. Node and edge indices are stable: nothing is ever moved.
class Graph {
 public:
  Graph() = default;
  /// An empty graph whose spatial index covers [x_min, x_max] x [y_min, y_max] with buckets of
  /// `bucket_size` [m]; nodes outside the box are filed in the nearest border bucket.
  Graph(double x_min, double y_min, double x_max, double y_max, double bucket_size);

  int node_count() const { return static_cast<int>(nodes_.size()); }
  /// Size of the edge array, removed (not alive) slots included.
  int edge_count() const { return static_cast<int>(edges_.size()); }
  /// Number of edges that are alive.
  int live_edge_count() const { return edge_count() - static_cast<int>(free_edges_.size()); }
  const Node& node(int i) const { return nodes_[i]; }
  const Edge& edge(int e) const { return edges_[e]; }
  const std::vector<Node>& nodes() const { return nodes_; }
  const std::vector<Edge>& edges() const { return edges_; }

  /// Appends a node at p and files it in the spatial index; returns its index.
  int add_node(const Point3& p, NodeState state = NodeState::Valid);
  /// Adds the edge a-b (in a removed edge's slot if there is one, else at the end) and links it
  /// into both adjacency lists; returns its index.
  int add_edge(int a, int b, double d, double w, float avoid = 0.0f);
  /// Unlinks edge e from both adjacency lists and marks it not alive.
  void remove_edge(int e);
  /// Sets the length and weight of edge e.
  void set_edge(int e, double d, double w, float avoid = 0.0f) {
    edges_[e].d = d;
    edges_[e].w = w;
    edges_[e].avoid = avoid;
    ++revision_;
    note(edges_[e].a);
    note(edges_[e].b);
  }
  /// Sets the height of node i (its x, y never change).
  void set_height(int i, double z) {
    nodes_[i].p.z = z;
    ++revision_;
    note(i);
  }
  /// Sets the state of node i.
  void set_state(int i, NodeState s);
  /// Counter that changes with every change to the graph (planners use it to refresh caches).
  std::uint64_t revision() const { return revision_; }
  /// Moves the counter past `other`: for a graph that replaces another in place, so that caches
  /// made from the old one are refreshed (its change journal starts again, see changed_since).
  void advance_revision_past(std::uint64_t other);
  /// Identifies the history the revisions count: a new graph (built, loaded, or one that
  /// replaced another in place) gets a new one; copies share it.
  std::uint64_t lineage() const { return lineage_; }

  /// The change journal: appends to `out` every node whose position, usability (Invalid or
  /// not) or edges (added, removed, new d or w) changed after revision `since`, and nodes added
  /// after it; a node may appear more than once. Returns false when the journal no longer
  /// reaches back to `since` (it keeps about node_count() / 8 entries): then the caller must
  /// look at the whole graph. A node that turns Invalid or usable again also notes its
  /// neighbours, whose edges to it became unusable or usable.
  bool changed_since(std::uint64_t since, std::vector<int>& out) const;
  /// Index of the edge a-b, or -1 when there is none.
  int find_edge(int a, int b) const;
  /// True when an edge a-b exists.
  bool has_edge(int a, int b) const { return find_edge(a, b) >= 0; }

  /// Calls f(edge_index, other_node) for every edge of `node`.
  template <class F>
  void for_each_edge(int node, F&& f) const {
    for (int h = nodes_[node].first_half; h >= 0; h = next_half_[h]) {
      const Edge& e = edges_[h >> 1];
      f(h >> 1, (h & 1) ? e.a : e.b);
    }
  }

  /// Calls f(node_index) for every node whose position lies in [x0, x1] x [y0, y1].
  template <class F>
  void for_each_node_in_box(double x0, double y0, double x1, double y1, F&& f) const {
    if (nodes_.empty()) return;
    const int c0 = bucket_col(x0), c1 = bucket_col(x1), r0 = bucket_row(y0), r1 = bucket_row(y1);
    for (int r = r0; r <= r1; ++r)
      for (int c = c0; c <= c1; ++c)
        for (int n = bucket_head_[static_cast<std::size_t>(r) * bucket_cols_ + c]; n >= 0; n = bucket_next_[n]) {
          const Point3& p = nodes_[n].p;
          if (p.x >= x0 && p.x <= x1 && p.y >= y0 && p.y <= y1) f(n);
        }
  }

  /// Calls f(node_index, distance_xy) for every node within `radius` [m] of p (horizontal
  /// distance), in no particular order.
  template <class F>
  void for_each_node_within(Point2 p, double radius, F&& f) const {
    if (nodes_.empty()) return;
    const int c0 = bucket_col(p.x - radius), c1 = bucket_col(p.x + radius);
    const int r0 = bucket_row(p.y - radius), r1 = bucket_row(p.y + radius);
    const double r2 = radius * radius;
    for (int r = r0; r <= r1; ++r)
      for (int c = c0; c <= c1; ++c)
        for (int n = bucket_head_[static_cast<std::size_t>(r) * bucket_cols_ + c]; n >= 0;
             n = bucket_next_[n]) {
          const double dx = nodes_[n].p.x - p.x, dy = nodes_[n].p.y - p.y;
          const double dd = dx * dx + dy * dy;
          if (dd <= r2) f(n, std::sqrt(dd));
        }
  }

  /// Heap memory held by the graph [bytes].
  std::size_t memory_bytes() const {
    return nodes_.capacity() * sizeof(Node) + edges_.capacity() * sizeof(Edge) +
           (next_half_.capacity() + bucket_head_.capacity() + bucket_next_.capacity() + free_edges_.capacity()) *
               sizeof(int) +
           journal_.capacity() * sizeof(journal_[0]);
  }

  /// Index of the nearest node within `radius` [m] of p (horizontal distance), or -1. Ties go
  /// to the lower index, so the answer does not depend on the index layout.
  int nearest_node_within(Point2 p, double radius) const;

  /// A copy of the graph's arrays (adjacency order and removed slots included), so that
  /// from_data(data()) behaves exactly like this graph.
  GraphData data() const;
  /// What data() holds without copying it, for writers of big graphs: the spatial index's
  /// fields (GraphData with empty arrays), the half-edge links and the removed slots.
  GraphData index_layout() const {
    GraphData d;
    d.index_x_min = x_min_, d.index_y_min = y_min_, d.bucket_size = bucket_size_;
    d.bucket_cols = bucket_cols_, d.bucket_rows = bucket_rows_;
    return d;
  }
  const std::vector<int>& next_half() const { return next_half_; }
  const std::vector<int>& free_edges() const { return free_edges_; }
  /// Rebuilds a graph from its arrays. Every index, link and value is checked first (positions
  /// and d, w finite, d, w >= 0, endpoints in range, each live edge in both endpoints' lists
  /// exactly once, degrees right, free slots exactly the removed edges); throws
  /// std::invalid_argument naming the first inconsistency, so that no file or caller can hand
  /// the planner a graph that would make it read out of bounds or loop.
  static Graph from_data(GraphData data);

 private:
  int bucket_col(double x) const;
  int bucket_row(double y) const;

  std::vector<Node> nodes_;
  std::vector<Edge> edges_;
  std::vector<int> next_half_;  // half-edge 2e belongs to edges_[e].a, 2e+1 to edges_[e].b
  // spatial index: singly linked lists through bucket_next_, one head per bucket
  double x_min_ = 0, y_min_ = 0, bucket_size_ = 1;
  int bucket_rows_ = 1, bucket_cols_ = 1;
  std::vector<int> bucket_head_ = std::vector<int>(1, -1);
  std::vector<int> bucket_next_;
  std::vector<int> free_edges_;  // removed edge slots, reused last-in first-out
  std::uint64_t revision_ = 0;
  // change journal: (revision of the change, node), in revision order; it holds every change
  // made after revision journal_start_
  void note(int node);
  std::vector<std::pair<std::uint64_t, int>> journal_;
  std::uint64_t journal_start_ = 0;
  std::uint64_t lineage_ = new_lineage();
  static std::uint64_t new_lineage();
};

}  // namespace trg
