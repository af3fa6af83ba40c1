#include "linalg/ordering.h"

#include <cholmod.h>

#include <string>

#include "common/index.h"

namespace deform {
namespace {

// BFS from `start` over unvisited vertices (marked with `stamp`), appending to `out`; returns
// the last vertex reached.
int bfs(const VertexAdjacency& g, int start, std::vector<int>& mark, int stamp,
        std::vector<int>& out) {
  const std::size_t first = out.size();
  mark[start] = stamp;
  out.push_back(start);
  for (std::size_t q = first; q < out.size(); ++q) {
    const int v = out[q];
    for (int p = g.offsets[v]; p < g.offsets[v + 1]; ++p) {
      const int w = g.neighbors[p];
      if (mark[w] != stamp) {
        mark[w] = stamp;
        out.push_back(w);
      }
    }
  }
  return out.back();
}

}  // namespace

std::vector<int> breadth_first_order(const VertexAdjacency& g) {
  const int n = g.vertex_count();
  std::vector<int> order;
  order.reserve(to_size(n));
  std::vector<int> mark(to_size(n), 0);  // 0 unvisited, 1 probed, 2 ordered
  std::vector<int> probe;
  for (int s = 0; s < n; ++s) {
    if (mark[s] == 2) continue;
    probe.clear();
    const int far = bfs(g, s, mark, 1, probe);  // marks the component with 1
    bfs(g, far, mark, 2, order);                // orders it from the far end
  }
  return order;
}

Result<std::vector<int>> fill_reducing_order(const VertexAdjacency& g, CholeskyOrdering ordering) {
  const int n = g.vertex_count();
  std::vector<int> order(to_size(n));
  if (n == 0) return order;
  cholmod_common c;
  cholmod_start(&c);
  c.print = 0;
  c.error_handler = nullptr;
  // The symmetric pattern (both triangles present; stype 1 reads the upper one).
  cholmod_sparse a{};
  a.nrow = a.ncol = static_cast<std::size_t>(n);
  a.nzmax = g.neighbors.size();
  a.p = const_cast<int*>(g.offsets.data());
  a.i = const_cast<int*>(g.neighbors.data());
  a.stype = 1;
  a.itype = CHOLMOD_INT;
  a.xtype = CHOLMOD_PATTERN;
  a.dtype = CHOLMOD_DOUBLE;
  a.sorted = 1;
  a.packed = 1;
  const int ok = ordering == CholeskyOrdering::Metis
                     ? cholmod_metis(&a, nullptr, 0, 0, order.data(), &c)
                     : cholmod_amd(&a, nullptr, 0, order.data(), &c);
  const int status = c.status;
  cholmod_finish(&c);
  if (!ok || status < CHOLMOD_OK) {
    if (status == CHOLMOD_OUT_OF_MEMORY)
      return resource_exhausted("out of memory computing a fill-reducing order");
    return numerical_failure("CHOLMOD could not order the mesh graph (status " +
                             std::to_string(status) + ")");
  }
  return order;
}

std::vector<int> inverse_permutation(const std::vector<int>& order) {
  std::vector<int> rank(order.size());
  for (std::size_t k = 0; k < order.size(); ++k) rank[order[k]] = static_cast<int>(k);
  return rank;
}

}  // namespace deform
