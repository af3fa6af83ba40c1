#include "laplacian/adjacency.h"

#include <algorithm>

#include "common/index.h"

namespace deform {
namespace {

// Builds the CSR graph from a list of undirected element edges, given as a callable that
// reports each (a, b) pair of each element.
template <class ForEachEdge>
VertexAdjacency build(int vertex_count, ForEachEdge&& for_each_edge) {
  const std::size_t n = to_size(vertex_count);
  // Pass 1: count directed half-edges (with repetitions) per vertex.
  std::vector<int> start(n + 1, 0);
  for_each_edge([&](int a, int b) {
    ++start[a + 1];
    ++start[b + 1];
  });
  for (std::size_t v = 0; v < n; ++v) start[v + 1] += start[v];
  std::vector<int> raw(to_size(start[n]));
  {
    std::vector<int> fill(start.begin(), start.end() - 1);
    for_each_edge([&](int a, int b) {
      raw[fill[a]++] = b;
      raw[fill[b]++] = a;
    });
  }
  // Pass 2: sort and deduplicate each row in place, then compact.
  VertexAdjacency g;
  g.offsets.assign(n + 1, 0);
  std::size_t out = 0;
  for (std::size_t v = 0; v < n; ++v) {
    auto first = raw.begin() + start[v], last = raw.begin() + start[v + 1];
    std::sort(first, last);
    last = std::unique(first, last);
    for (auto it = first; it != last; ++it) {
      if (*it != static_cast<int>(v)) raw[out++] = *it;  // (self loops cannot occur for valid
    }                                                    //  elements, but are dropped anyway)
    g.offsets[v + 1] = static_cast<int>(out);
  }
  raw.resize(out);
  raw.shrink_to_fit();
  g.neighbors = std::move(raw);
  return g;
}

}  // namespace

int VertexAdjacency::find(int i, int j) const {
  const auto first = neighbors.begin() + offsets[i];
  const auto last = neighbors.begin() + offsets[i + 1];
  const auto it = std::lower_bound(first, last, j);
  return it != last && *it == j ? static_cast<int>(it - neighbors.begin()) : -1;
}

VertexAdjacency vertex_adjacency(int vertex_count, const Eigen::MatrixX3i& F) {
  return build(vertex_count, [&F](auto&& emit) {
    for (Eigen::Index f = 0; f < F.rows(); ++f) {
      emit(F(f, 0), F(f, 1));
      emit(F(f, 1), F(f, 2));
      emit(F(f, 2), F(f, 0));
    }
  });
}

VertexAdjacency vertex_adjacency(int vertex_count, const Eigen::MatrixX4i& T) {
  return build(vertex_count, [&T](auto&& emit) {
    for (Eigen::Index t = 0; t < T.rows(); ++t) {
      for (int a = 0; a < 4; ++a)
        for (int b = a + 1; b < 4; ++b) emit(T(t, a), T(t, b));
    }
  });
}

std::vector<int> reverse_entries(const VertexAdjacency& g) {
  std::vector<int> rev(g.neighbors.size());
  // Rows are sorted, so walking the rows in order visits the entries (j -> i) of each column j
  // in increasing i: a cursor per row finds them without searching.
  std::vector<int> cursor(g.offsets.begin(), g.offsets.end() - 1);
  for (int i = 0; i < g.vertex_count(); ++i) {
    for (int p = g.offsets[i]; p < g.offsets[i + 1]; ++p) {
      const int j = g.neighbors[p];
      int& q = cursor[j];
      // Entries of row j before i that point to vertices < i were consumed already.
      while (g.neighbors[q] < i) ++q;
      rev[p] = q;
    }
  }
  return rev;
}

Eigen::SparseMatrix<double> laplacian_from_weights(const VertexAdjacency& g,
                                                   std::span<const double> w) {
  const int n = g.vertex_count();
  Eigen::SparseMatrix<double> L(n, n);
  L.resizeNonZeros(static_cast<Eigen::Index>(g.neighbors.size()) + n);
  int* outer = L.outerIndexPtr();
  int* inner = L.innerIndexPtr();
  double* value = L.valuePtr();
  int k = 0;
  for (int i = 0; i < n; ++i) {
    outer[i] = k;
    double diagonal = 0;
    bool placed = false;
    for (int p = g.offsets[i]; p < g.offsets[i + 1]; ++p) {
      const int j = g.neighbors[p];
      if (!placed && j > i) {
        inner[k++] = i;  // the diagonal's value is written once the row sum is known
        placed = true;
      }
      inner[k] = j;
      value[k++] = -w[p];
      diagonal += w[p];
    }
    if (!placed) inner[k++] = i;
    // Find the diagonal slot just written (rows are short).
    for (int q = outer[i]; q < k; ++q) {
      if (inner[q] == i) value[q] = diagonal;
    }
  }
  outer[n] = k;
  return L;
}

}  // namespace deform
