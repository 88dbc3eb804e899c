#include "trg/graph.hpp"

#include <algorithm>
#include <stdexcept>

namespace trg {

const char* to_string(NodeState s) {
  switch (s) {
    case NodeState::Valid: return "valid";
    case NodeState::Invalid: return "invalid";
    case NodeState::Frontier: return "frontier";
  }
  return "?";
}

Graph::Graph(double x_min, double y_min, double x_max, double y_max, double bucket_size)
    : x_min_(x_min), y_min_(y_min), bucket_size_(bucket_size) {
  if (!(bucket_size > 0.0) || !(x_max >= x_min) || !(y_max >= y_min))
    throw std::invalid_argument("Graph: bad spatial index box or bucket size");
  const double cols = std::ceil((x_max - x_min) / bucket_size) + 1.0;
  const double rows = std::ceil((y_max - y_min) / bucket_size) + 1.0;
  if (cols * rows > 4.0e8) throw std::invalid_argument("Graph: spatial index would need more than 4e8 buckets");
  bucket_cols_ = static_cast<int>(cols);
  bucket_rows_ = static_cast<int>(rows);
  bucket_head_.assign(static_cast<std::size_t>(bucket_cols_) * bucket_rows_, -1);
}

int Graph::bucket_col(double x) const {
  const double c = std::floor((x - x_min_) / bucket_size_);
  return static_cast<int>(std::clamp(c, 0.0, static_cast<double>(bucket_cols_ - 1)));
}

int Graph::bucket_row(double y) const {
  const double r = std::floor((y - y_min_) / bucket_size_);
  return static_cast<int>(std::clamp(r, 0.0, static_cast<double>(bucket_rows_ - 1)));
}

int Graph::add_node(const Point3& p, NodeState state) {
  const int id = node_count();
  Node n;
  n.p = p;
  n.state = state;
  nodes_.push_back(n);
  const std::size_t b = static_cast<std::size_t>(bucket_row(p.y)) * bucket_cols_ + bucket_col(p.x);
  bucket_next_.push_back(bucket_head_[b]);
  bucket_head_[b] = id;
  ++revision_;
  return id;
}

int Graph::add_edge(int a, int b, double d, double w) {
  if (a < 0 || b < 0 || a >= node_count() || b >= node_count() || a == b)
    throw std::invalid_argument("Graph::add_edge: bad node index");
  int e;
  if (!free_edges_.empty()) {
    e = free_edges_.back();
    free_edges_.pop_back();
    edges_[e] = {a, b, d, w, true};
  } else {
    e = edge_count();
    edges_.push_back({a, b, d, w, true});
    next_half_.resize(next_half_.size() + 2);
  }
  next_half_[2 * e] = nodes_[a].first_half;
  nodes_[a].first_half = 2 * e;
  next_half_[2 * e + 1] = nodes_[b].first_half;
  nodes_[b].first_half = 2 * e + 1;
  ++nodes_[a].degree;
  ++nodes_[b].degree;
  ++revision_;
  return e;
}

void Graph::remove_edge(int e) {
  if (e < 0 || e >= edge_count() || !edges_[e].alive) throw std::invalid_argument("Graph::remove_edge: no such edge");
  const auto unlink = [&](int node, int half) {
    int* link = &nodes_[node].first_half;
    while (*link != half) link = &next_half_[*link];
    *link = next_half_[half];
    --nodes_[node].degree;
  };
  unlink(edges_[e].a, 2 * e);
  unlink(edges_[e].b, 2 * e + 1);
  edges_[e].alive = false;
  free_edges_.push_back(e);
  ++revision_;
}

int Graph::find_edge(int a, int b) const {
  if (nodes_[a].degree > nodes_[b].degree) std::swap(a, b);
  for (int h = nodes_[a].first_half; h >= 0; h = next_half_[h]) {
    const Edge& e = edges_[h >> 1];
    if (((h & 1) ? e.a : e.b) == b) return h >> 1;
  }
  return -1;
}

int Graph::nearest_node_within(Point2 p, double radius) const {
  int best = -1;
  double best_d = 0.0;
  for_each_node_within(p, radius, [&](int n, double d) {
    if (best < 0 || d < best_d || (d == best_d && n < best)) {
      best = n;
      best_d = d;
    }
  });
  return best;
}

}  // namespace trg
