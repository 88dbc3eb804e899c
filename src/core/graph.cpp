#include "trg/graph.hpp"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

#include "huge_pages.hpp"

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

std::uint64_t Graph::new_lineage() {
  static std::atomic<std::uint64_t> next{1};  // the only process-wide state of the core: a counter
  return next.fetch_add(1, std::memory_order_relaxed);
}

void Graph::note(int node) {
  // bounded: past the cap the older half goes, and with it the revisions it covered
  const std::size_t cap = std::max<std::size_t>(8192, nodes_.size() / 8);
  if (journal_.size() >= cap) {
    const std::size_t drop = journal_.size() / 2;
    journal_start_ = journal_[drop - 1].first;
    journal_.erase(journal_.begin(), journal_.begin() + static_cast<std::ptrdiff_t>(drop));
  }
  journal_.emplace_back(revision_, node);
}

bool Graph::changed_since(std::uint64_t since, std::vector<int>& out) const {
  if (since < journal_start_ || since > revision_) return false;
  auto it = std::upper_bound(journal_.begin(), journal_.end(), since,
                             [](std::uint64_t r, const std::pair<std::uint64_t, int>& e) { return r < e.first; });
  for (; it != journal_.end(); ++it) out.push_back(it->second);
  return true;
}

void Graph::advance_revision_past(std::uint64_t other) {
  revision_ = (revision_ > other ? revision_ : other) + 1;
  journal_.clear();
  journal_start_ = revision_;
  lineage_ = new_lineage();
}

void Graph::set_state(int i, NodeState s) {
  const bool was_usable = nodes_[i].state != NodeState::Invalid, usable = s != NodeState::Invalid;
  nodes_[i].state = s;
  ++revision_;
  if (was_usable != usable) {
    note(i);
    for_each_edge(i, [&](int, int other) { note(other); });
  }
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
  detail::reserve_huge(nodes_, nodes_.size() + 1);
  detail::reserve_huge(bucket_next_, bucket_next_.size() + 1);
  nodes_.push_back(n);
  const std::size_t b = static_cast<std::size_t>(bucket_row(p.y)) * bucket_cols_ + bucket_col(p.x);
  bucket_next_.push_back(bucket_head_[b]);
  bucket_head_[b] = id;
  ++revision_;
  note(id);
  return id;
}

int Graph::add_edge(int a, int b, double d, double w, float avoid) {
  if (a < 0 || b < 0 || a >= node_count() || b >= node_count() || a == b)
    throw std::invalid_argument("Graph::add_edge: bad node index");
  int e;
  if (!free_edges_.empty()) {
    e = free_edges_.back();
    free_edges_.pop_back();
    edges_[e] = {a, b, d, w, avoid, true};
  } else {
    e = edge_count();
    detail::reserve_huge(edges_, edges_.size() + 1);
    detail::reserve_huge(next_half_, next_half_.size() + 2);
    edges_.push_back({a, b, d, w, avoid, true});
    next_half_.resize(next_half_.size() + 2);
  }
  next_half_[2 * e] = nodes_[a].first_half;
  nodes_[a].first_half = 2 * e;
  next_half_[2 * e + 1] = nodes_[b].first_half;
  nodes_[b].first_half = 2 * e + 1;
  ++nodes_[a].degree;
  ++nodes_[b].degree;
  ++revision_;
  note(a);
  note(b);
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
  note(edges_[e].a);
  note(edges_[e].b);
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

GraphData Graph::data() const {
  GraphData d = index_layout();
  d.nodes = nodes_;
  d.edges = edges_;
  d.next_half = next_half_;
  d.free_edges = free_edges_;
  return d;
}

namespace {
[[noreturn]] void bad_data(const std::string& what) { throw std::invalid_argument("graph data: " + what); }
}  // namespace

Graph Graph::from_data(GraphData d) {
  if (!std::isfinite(d.index_x_min) || !std::isfinite(d.index_y_min) || !(d.bucket_size > 0.0) ||
      !std::isfinite(d.bucket_size))
    bad_data("spatial index origin or bucket size is not finite and positive");
  if (d.bucket_cols < 1 || d.bucket_rows < 1 || static_cast<double>(d.bucket_cols) * d.bucket_rows > 4.0e8)
    bad_data("spatial index of " + std::to_string(d.bucket_cols) + " x " + std::to_string(d.bucket_rows) +
             " buckets (1 to 4e8 allowed)");
  const std::size_t n_nodes = d.nodes.size(), n_edges = d.edges.size();
  if (n_nodes > static_cast<std::size_t>(std::numeric_limits<int>::max() / 2) ||
      n_edges > static_cast<std::size_t>(std::numeric_limits<int>::max() / 2))
    bad_data("too many nodes or edges for 32-bit indices");
  if (d.next_half.size() != 2 * n_edges)
    bad_data(std::to_string(d.next_half.size()) + " half-edge links for " + std::to_string(n_edges) + " edges");
  for (std::size_t i = 0; i < n_nodes; ++i) {
    const Node& n = d.nodes[i];
    if (!std::isfinite(n.p.x) || !std::isfinite(n.p.y) || !std::isfinite(n.p.z))
      bad_data("node " + std::to_string(i) + " has a non-finite position");
    if (n.state != NodeState::Valid && n.state != NodeState::Invalid && n.state != NodeState::Frontier)
      bad_data("node " + std::to_string(i) + " has an unknown state");
    if (n.first_half < -1 || n.first_half >= static_cast<int>(2 * n_edges))
      bad_data("node " + std::to_string(i) + " has an adjacency head out of range");
  }
  std::size_t dead = 0;
  for (std::size_t e = 0; e < n_edges; ++e) {
    const Edge& ed = d.edges[e];
    if (!ed.alive) {
      ++dead;
      continue;
    }
    if (ed.a < 0 || ed.b < 0 || ed.a >= static_cast<int>(n_nodes) || ed.b >= static_cast<int>(n_nodes) || ed.a == ed.b)
      bad_data("edge " + std::to_string(e) + " has bad endpoints");
    if (!std::isfinite(ed.d) || !std::isfinite(ed.w) || ed.d < 0.0 || ed.w < 0.0)
      bad_data("edge " + std::to_string(e) + " has a non-finite or negative length or weight");
    if (!std::isfinite(ed.avoid) || ed.avoid < 0.0f || ed.avoid > 1e6f)
      bad_data("edge " + std::to_string(e) + " has an avoid factor that is not in [0, 1e6]");
  }
  // Walk every adjacency list: each step must land on a live edge's half that belongs to this
  // node and was not seen before (which also bounds the walk, so a cycle cannot hang us).
  std::vector<char> seen(2 * n_edges, 0);
  for (std::size_t i = 0; i < n_nodes; ++i) {
    int count = 0;
    for (int h = d.nodes[i].first_half; h >= 0; h = d.next_half[h]) {
      if (h >= static_cast<int>(2 * n_edges)) bad_data("node " + std::to_string(i) + ": half-edge link out of range");
      const Edge& ed = d.edges[h >> 1];
      if (!ed.alive) bad_data("node " + std::to_string(i) + " lists removed edge " + std::to_string(h >> 1));
      if (((h & 1) ? ed.b : ed.a) != static_cast<int>(i))
        bad_data("node " + std::to_string(i) + " lists edge " + std::to_string(h >> 1) + " that does not end at it");
      if (seen[h]) bad_data("node " + std::to_string(i) + ": adjacency list loops or shares a half-edge");
      seen[h] = 1;
      ++count;
    }
    if (count != d.nodes[i].degree) bad_data("node " + std::to_string(i) + ": degree does not match its edge list");
  }
  for (std::size_t e = 0; e < n_edges; ++e)
    if (d.edges[e].alive && (!seen[2 * e] || !seen[2 * e + 1]))
      bad_data("edge " + std::to_string(e) + " is missing from an endpoint's list");
  if (d.free_edges.size() != dead) bad_data("free slot list does not match the removed edges");
  std::vector<char> freed(n_edges, 0);
  for (int e : d.free_edges) {
    if (e < 0 || e >= static_cast<int>(n_edges) || d.edges[e].alive || freed[e])
      bad_data("free slot list names a live, repeated or out-of-range edge");
    freed[e] = 1;
  }

  Graph g;
  g.x_min_ = d.index_x_min;
  g.y_min_ = d.index_y_min;
  g.bucket_size_ = d.bucket_size;
  g.bucket_cols_ = d.bucket_cols;
  g.bucket_rows_ = d.bucket_rows;
  g.bucket_head_.assign(static_cast<std::size_t>(d.bucket_cols) * d.bucket_rows, -1);
  g.bucket_next_.resize(n_nodes);
  for (std::size_t i = 0; i < n_nodes; ++i) {
    const std::size_t b = static_cast<std::size_t>(g.bucket_row(d.nodes[i].p.y)) * g.bucket_cols_ + g.bucket_col(d.nodes[i].p.x);
    g.bucket_next_[i] = g.bucket_head_[b];
    g.bucket_head_[b] = static_cast<int>(i);
  }
  g.nodes_ = std::move(d.nodes);
  g.edges_ = std::move(d.edges);
  g.next_half_ = std::move(d.next_half);
  g.free_edges_ = std::move(d.free_edges);
  g.revision_ = 1;
  g.journal_start_ = 1;
  return g;
}

}  // namespace trg
