#include "linalg/sparse_cholesky.h"

#include <cholmod.h>
#include <dlfcn.h>

#include <Eigen/SparseCholesky>
#include <algorithm>
#include <cmath>
#include <cstring>
#include <mutex>
#include <new>
#include <string>
#include <vector>

#include "common/index.h"
#include "common/kernel_isa.h"
#include "common/timing.h"
#include "linalg/huge_pages.h"
#include "linalg/worker_pool.h"

// Dense kernels of the supernodal factorization (OpenBLAS / reference LAPACK, Fortran ABI).
extern "C" {
void dgemm_(const char* ta, const char* tb, const int* m, const int* n, const int* k,
            const double* alpha, const double* a, const int* lda, const double* b, const int* ldb,
            const double* beta, double* c, const int* ldc);
void dpotrf_(const char* uplo, const int* n, double* a, const int* lda, int* info);
void dtrsm_(const char* side, const char* uplo, const char* ta, const char* diag, const int* m,
            const int* n, const double* alpha, const double* a, const int* lda, double* b,
            const int* ldb);
}

namespace deform {
namespace {

// Auto = Supernodal at every size: on this project's meshes its numeric factorization and its
// solves are faster than cholmod_factorize / cholmod_solve2 on the same ordering, amalgamation
// and threads (the figures and the decision: sparse_cholesky.h, BM_CholeskyFair).

// Relaxed supernode amalgamation of the symbolic analysis (CHOLMOD's nrelax / zrelax: merge a
// child into its parent when the merged supernode has <= nrelax[k] columns, or <= zrelax[k] of
// its entries would be explicit zeros): none, only fundamental supernodes. CHOLMOD's defaults
// (4, 16, 48 / 0.8, 0.1, 0.05) pad the factor by ~45% on these meshes (armadillo 43k: 38 entries
// per row instead of 26) to save BLAS calls; our kernels handle small supernodes in plain loops,
// so the padding only costs memory and solve time (and no amalgamation factorizes as fast).
constexpr std::size_t kNrelax[3] = {0, 0, 0};
constexpr double kZrelax[3] = {0, 0, 0};

// Trees with less work than this (stored entries for solves, multiply-adds for factorizations)
// are not split for two threads.
constexpr double kMinParallelWork = 2e5;

// Dense updates below this many multiply-adds run in plain loops (BLAS call overhead dominates).
constexpr long kBlasMinFlops = 8192;

// OpenBLAS runs its own thread pool; when our two factorization threads call dgemm at once, its
// threads oversubscribe the cores (a 692k-vertex factorization takes about twice as long with
// them as without). With several sessions per server, parallelism at our level is
// the better use of the cores anyway, so the first Supernodal factorization sets OpenBLAS to one
// thread (if the BLAS in use is OpenBLAS; looked up at run time, the process-wide setting). It
// also makes factors independent of the thread count: OpenBLAS's threaded dgemm may sum in a
// different order.
void limit_blas_threads() {
  static std::once_flag once;
  std::call_once(once, [] {
    using SetThreads = void (*)(int);
    if (auto* set = reinterpret_cast<SetThreads>(dlsym(RTLD_DEFAULT, "openblas_set_num_threads")))
      set(1);
  });
}

void start_common(cholmod_common& c) {
  cholmod_start(&c);
  c.print = 0;  // core/ never prints; failures come back as Status
  c.error_handler = nullptr;
}

cholmod_sparse cholmod_view(const CscView& A) {
  cholmod_sparse a{};
  a.nrow = a.ncol = to_size(A.rows);
  a.nzmax = to_size(A.col_start[A.rows]);
  a.p = const_cast<int*>(A.col_start);
  a.i = const_cast<int*>(A.row);
  a.x = const_cast<double*>(A.value);
  a.stype = -1;  // lower triangle used, upper ignored
  a.itype = CHOLMOD_INT;
  a.xtype = CHOLMOD_REAL;
  a.dtype = CHOLMOD_DOUBLE;
  a.sorted = 1;
  a.packed = 1;
  return a;
}

Status cholmod_failure(const cholmod_common& c, const char* stage) {
  if (c.status == CHOLMOD_OUT_OF_MEMORY)
    return resource_exhausted(std::string("out of memory in the CHOLMOD ") + stage);
  return numerical_failure(std::string("CHOLMOD ") + stage + " failed (status " +
                           std::to_string(c.status) + ")");
}

// A supernodal LL^T factor (CHOLMOD's layout): supernode s holds columns super[s] ..
// super[s+1]-1, its row indices are s_rows[pi[s] .. pi[s+1]) (the first ones being its own
// columns), its values the column-major nsrow x nscol block at x[px[s]]. perm[k] is the row of
// A eliminated k-th.
struct SupernodalView {
  int n = 0;
  int nsuper = 0;
  const int* perm = nullptr;
  const int* super = nullptr;
  const int* pi = nullptr;
  const int* px = nullptr;
  const int* rows = nullptr;
  const double* x = nullptr;
  const double* inv_diag = nullptr;
  int maxesize = 0;  // the most off-diagonal rows of a supernode
};

// Offset of column j of a column-major block with `rows` rows: a 64-bit product (a large
// supernode's block passes 2^31 entries) of the int sizes the factor stores.
inline std::size_t column_offset(int j, int rows) {
  return static_cast<std::size_t>(j) * static_cast<std::size_t>(rows);
}

// A split of the supernodal elimination tree for two-thread solves: part A is the subtree of one
// supernode (a contiguous range in postorder), "top" the path from its parent to the root, part
// B everything else. A and B are independent (neither holds an ancestor of the other); both send
// forward updates into top rows only, which each thread accumulates in its own buffer.
struct TreeSplit {
  bool valid = false;
  int a_begin = 0, a_end = 0;     // A = supernodes a_begin..a_end
  std::vector<int> top;           // ascending
  std::vector<char> part;         // per supernode: 0 = B, 1 = A, 2 = top
  std::vector<char> touches_top;  // per supernode: an off-diagonal row is a top column
  std::vector<int> top_slot;      // per column: its slot among the top columns, or -1
  int top_columns = 0;

  std::size_t memory_bytes() const {
    return top.capacity() * sizeof(int) + part.capacity() + touches_top.capacity() +
           top_slot.capacity() * sizeof(int);
  }
};

// Factors with fewer stored entries are not split: their solve takes microseconds, less than
// handing half of it to another thread and buffering the top rows (~20% of a 500-row solve).
constexpr std::ptrdiff_t kMinSplitEntries = 1 << 15;

// Chooses the split that minimizes max(work(A), work(B)) + work(top), work = stored entries (the
// solves) or multiply-adds (the factorization); invalid when that saves less than 15% over
// serial work, the tree is not postordered or the factor is small (kMinSplitEntries).
TreeSplit split_tree(const SupernodalView& L, bool by_flops = false) {
  TreeSplit t;
  const int ns = L.nsuper;
  if (ns < 4 || L.px[ns] < kMinSplitEntries) return t;
  std::vector<int> super_of(to_size(L.n));
  for (int s = 0; s < ns; ++s)
    for (int j = L.super[s]; j < L.super[s + 1]; ++j) super_of[j] = s;
  std::vector<int> parent(to_size(ns), -1), first(to_size(ns));
  std::vector<double> w(to_size(ns)), W(to_size(ns)), P(to_size(ns), 0.0);
  for (int s = 0; s < ns; ++s) {
    const int nscol = L.super[s + 1] - L.super[s], nsrow = L.pi[s + 1] - L.pi[s];
    // Solve: stored entries. Factorization: ~ multiply-adds of the supernode's own block and of
    // the updates it sends (its rows squared times its columns).
    w[s] =
        by_flops ? static_cast<double>(nscol) * nsrow * nsrow : static_cast<double>(nscol) * nsrow;
    if (nsrow > nscol) parent[s] = super_of[L.rows[L.pi[s] + nscol]];
    first[s] = s;
  }
  double total = 0;
  for (int s = 0; s < ns; ++s) {
    W[s] += w[s];
    total += w[s];
    const int p = parent[s];
    if (p >= 0) {
      if (p <= s) return t;  // not topologically ordered
      W[p] += W[s];
      first[p] = std::min(first[p], first[s]);
    }
  }
  for (int s = ns - 1; s >= 0; --s) {
    const int p = parent[s];
    if (p >= 0) P[s] = P[p] + w[p];
  }
  int best = -1;
  double best_time = total;
  for (int v = 0; v < ns; ++v) {
    if (parent[v] < 0) continue;
    const double a = W[v], top = P[v];
    const double time = std::max(a, total - a - top) + top;
    if (time < best_time) best_time = time, best = v;
  }
  // Small systems: waking a second thread costs more than it saves (a split solve of a 500-row
  // system takes about six times as long as a serial one).
  if (total < kMinParallelWork) return t;
  if (best < 0 || best_time > 0.85 * total) return t;
  t.a_end = best;
  t.a_begin = first[best];
  // A must be the contiguous range a_begin..a_end (postorder).
  double range = 0;
  for (int s = t.a_begin; s <= t.a_end; ++s) range += w[s];
  if (range != W[best]) return t;
  t.part.assign(to_size(ns), 0);
  for (int s = t.a_begin; s <= t.a_end; ++s) t.part[s] = 1;
  for (int p = parent[best]; p >= 0; p = parent[p]) {
    t.top.push_back(p);
    t.part[p] = 2;
  }
  t.top_slot.assign(to_size(L.n), -1);
  for (int p : t.top)
    for (int j = L.super[p]; j < L.super[p + 1]; ++j) t.top_slot[j] = t.top_columns++;
  t.touches_top.assign(to_size(ns), 0);
  for (int s = 0; s < ns; ++s) {
    if (t.part[s] == 2) continue;
    const int nscol = L.super[s + 1] - L.super[s];
    for (int q = L.pi[s] + nscol; q < L.pi[s + 1]; ++q)
      if (t.top_slot[L.rows[q]] >= 0) t.touches_top[s] = 1;
  }
  t.valid = true;
  return t;
}

// Rows of the right-hand side are 4 doubles (x, y, z, padding), one 256-bit vector: each
// entry of the factor costs one vector multiply-add for the three right-hand sides (AVX2 + FMA),
// or two 128-bit ones (baseline SSE2).
constexpr int kRhsStride = 4;
typedef double Row4 __attribute__((vector_size(32)));
// Row4 never crosses a call (everything using it is inlined), so its ABI does not matter.
#pragma GCC diagnostic ignored "-Wpsabi"

DEFORM_ALWAYS_INLINE Row4 load_row(const double* p) {
  Row4 r;
  std::memcpy(&r, p, sizeof r);
  return r;
}
DEFORM_ALWAYS_INLINE void store_row(double* p, Row4 r) {
  std::memcpy(p, &r, sizeof r);
}

// Scatters -value into row r of y, or into the thread's top buffer when r is a top column.
struct Scatter {
  double* y;
  const int* top_slot = nullptr;  // null: everything goes to y
  double* top = nullptr;
  DEFORM_ALWAYS_INLINE double* row(int r) const {
    if (top_slot) {
      const int k = top_slot[r];
      if (k >= 0) return top + kRhsStride * k;
    }
    return y + kRhsStride * r;
  }
};

// Forward substitution of supernode sn (L y = b restricted to its columns, then its updates to
// the rows below). z: kRhsStride maxesize scratch.
DEFORM_ALWAYS_INLINE void forward_supernode(const SupernodalView& L, int sn, double* y,
                                            const Scatter& out, double* z) {
  const double* inv = L.inv_diag;
  const int k1 = L.super[sn], nscol = L.super[sn + 1] - k1;
  const int nsrow = L.pi[sn + 1] - L.pi[sn], m = nsrow - nscol;
  const int* rows = L.rows + L.pi[sn] + nscol;  // the off-diagonal rows
  const double* Xs = L.x + L.px[sn];
  double* ys = y + kRhsStride * k1;
  for (int j = 0; j < nscol; ++j) {
    const double* col = Xs + column_offset(j, nsrow);
    const Row4 yj = load_row(ys + kRhsStride * j) * inv[k1 + j];
    store_row(ys + kRhsStride * j, yj);
    for (int i = j + 1; i < nscol; ++i)
      store_row(ys + kRhsStride * i, load_row(ys + kRhsStride * i) - col[i] * yj);
  }
  if (nscol == 1) {
    const double* col = Xs + 1;
    const Row4 yj = load_row(ys);
    for (int i = 0; i < m; ++i) {
      double* yr = out.row(rows[i]);
      store_row(yr, load_row(yr) - col[i] * yj);
    }
    return;
  }
  std::fill(z, z + kRhsStride * m, 0.0);
  for (int j = 0; j < nscol; ++j) {
    const double* col = Xs + column_offset(j, nsrow) + nscol;
    const Row4 yj = load_row(ys + kRhsStride * j);
    for (int i = 0; i < m; ++i)
      store_row(z + kRhsStride * i, load_row(z + kRhsStride * i) + col[i] * yj);
  }
  for (int i = 0; i < m; ++i) {
    double* yr = out.row(rows[i]);
    store_row(yr, load_row(yr) - load_row(z + kRhsStride * i));
  }
}

// Backward substitution of supernode sn (L^T x = y restricted to its columns).
DEFORM_ALWAYS_INLINE void backward_supernode(const SupernodalView& L, int sn, double* y,
                                             double* z) {
  const double* inv = L.inv_diag;
  const int k1 = L.super[sn], nscol = L.super[sn + 1] - k1;
  const int nsrow = L.pi[sn + 1] - L.pi[sn], m = nsrow - nscol;
  const int* rows = L.rows + L.pi[sn] + nscol;
  const double* Xs = L.x + L.px[sn];
  double* ys = y + kRhsStride * k1;
  // The dot products run in two accumulators (even and odd entries): one chain of dependent
  // multiply-adds would wait on each one's latency.
  if (nscol == 1) {
    const double* col = Xs + 1;
    Row4 t0 = load_row(ys), t1 = Row4{0, 0, 0, 0};
    int i = 0;
    for (; i + 2 <= m; i += 2) {
      t0 -= col[i] * load_row(y + kRhsStride * rows[i]);
      t1 -= col[i + 1] * load_row(y + kRhsStride * rows[i + 1]);
    }
    if (i < m) t0 -= col[i] * load_row(y + kRhsStride * rows[i]);
    store_row(ys, (t0 + t1) * inv[k1]);
    return;
  }
  for (int i = 0; i < m; ++i) store_row(z + kRhsStride * i, load_row(y + kRhsStride * rows[i]));
  for (int j = nscol - 1; j >= 0; --j) {
    const double* col = Xs + column_offset(j, nsrow);
    Row4 t0 = load_row(ys + kRhsStride * j), t1 = Row4{0, 0, 0, 0};
    for (int i = j + 1; i < nscol; ++i) t0 -= col[i] * load_row(ys + kRhsStride * i);
    const double* cz = col + nscol;
    int i = 0;
    for (; i + 2 <= m; i += 2) {
      t0 -= cz[i] * load_row(z + kRhsStride * i);
      t1 -= cz[i + 1] * load_row(z + kRhsStride * (i + 1));
    }
    if (i < m) t0 -= cz[i] * load_row(z + kRhsStride * i);
    store_row(ys + kRhsStride * j, (t0 + t1) * inv[k1 + j]);
  }
}

// Scratch of one solve: y (kRhsStride n), two z buffers (kRhsStride maxesize each), two top
// buffers.
struct SolveScratch {
  double* y;
  double* z[2];
  double* top[2];
};

// The sweeps of one part of the tree (Part::All without a split), compiled for each kernel ISA.
enum class Part { All, A, B, Top };

DEFORM_ALWAYS_INLINE void forward_sweep_body(const SupernodalView& L, const TreeSplit& split,
                                             Part part, double* y, double* top, double* z) {
  const Scatter direct{y};
  switch (part) {
    case Part::All:
      for (int sn = 0; sn < L.nsuper; ++sn) forward_supernode(L, sn, y, direct, z);
      break;
    case Part::A:
    case Part::B: {
      // (No lambda here: it would not be compiled for the caller's target.)
      const Scatter buffered{y, split.top_slot.data(), top};
      const bool a = part == Part::A;
      for (int sn = a ? split.a_begin : 0; sn <= (a ? split.a_end : L.nsuper - 1); ++sn) {
        if (!a && split.part[sn] != 0) continue;
        forward_supernode(L, sn, y, split.touches_top[sn] ? buffered : direct, z);
      }
      break;
    }
    case Part::Top:
      for (int p : split.top) forward_supernode(L, p, y, direct, z);
      break;
  }
}

DEFORM_ALWAYS_INLINE void backward_sweep_body(const SupernodalView& L, const TreeSplit& split,
                                              Part part, double* y, double* z) {
  switch (part) {
    case Part::All:
      for (int sn = L.nsuper - 1; sn >= 0; --sn) backward_supernode(L, sn, y, z);
      break;
    case Part::A:
      for (int sn = split.a_end; sn >= split.a_begin; --sn) backward_supernode(L, sn, y, z);
      break;
    case Part::B:
      for (int sn = L.nsuper - 1; sn >= 0; --sn)
        if (split.part[sn] == 0) backward_supernode(L, sn, y, z);
      break;
    case Part::Top:
      for (auto it = split.top.rbegin(); it != split.top.rend(); ++it)
        backward_supernode(L, *it, y, z);
      break;
  }
}

void forward_sweep_generic(const SupernodalView& L, const TreeSplit& split, Part part, double* y,
                           double* top, double* z) {
  forward_sweep_body(L, split, part, y, top, z);
}
void backward_sweep_generic(const SupernodalView& L, const TreeSplit& split, Part part, double* y,
                            double* z) {
  backward_sweep_body(L, split, part, y, z);
}
#if DEFORM_HAVE_AVX2_KERNELS
DEFORM_TARGET_AVX2 void forward_sweep_avx2(const SupernodalView& L, const TreeSplit& split,
                                           Part part, double* y, double* top, double* z) {
  forward_sweep_body(L, split, part, y, top, z);
}
DEFORM_TARGET_AVX2 void backward_sweep_avx2(const SupernodalView& L, const TreeSplit& split,
                                            Part part, double* y, double* z) {
  backward_sweep_body(L, split, part, y, z);
}
#else
#define forward_sweep_avx2 forward_sweep_generic
#define backward_sweep_avx2 backward_sweep_generic
#endif

void forward_sweep(const SupernodalView& L, const TreeSplit& split, Part part, double* y,
                   double* top, double* z) {
  (kernel_isa() == KernelIsa::Avx2Fma ? forward_sweep_avx2 : forward_sweep_generic)(L, split, part,
                                                                                    y, top, z);
}
void backward_sweep(const SupernodalView& L, const TreeSplit& split, Part part, double* y,
                    double* z) {
  (kernel_isa() == KernelIsa::Avx2Fma ? backward_sweep_avx2 : backward_sweep_generic)(L, split,
                                                                                      part, y, z);
}

// Small factors (fewer than kMinSplitEntries stored entries) also keep the strictly lower part
// of L flat, by rows and by columns: the forward substitution then runs as one dot product per
// row (instead of read-modify-write updates of y, whose store-to-load chains and per-supernode
// bookkeeping dominate a 500-row solve) and the backward one per column. Twice the factor's
// entries, for factors of at most a few hundred kilobytes.
//
// A solve this small is bound by its chain of dependent rows (each row needs the one just
// computed), so the tables are laid out for a short chain: the values are divided by the
// diagonal entry of their row (forward) or column (backward), so that no multiplication follows
// the sum; each row or column ends with its "critical" entry, the one on the row computed last
// (the largest column of a row, the smallest row of a column), which is added after the others
// are summed: one multiply-add between a row's input and its result. The other entries come in
// pairs (two accumulators, no remainder loop): a row or column holds an odd count, padded at the
// front by entries of value 0 at its own offset (a finite value); a row without entries holds one
// such entry as its critical one. Indices are stored as offsets of their rows in the right-hand
// side (kRhsStride * index), so the sweeps spend no instructions scaling them.
struct FlatFactor {
  bool valid = false;
  // Entries ptr[i] .. ptr[i + 1] of row i (forward) / column i (backward): offsets and values.
  std::vector<int> row_ptr, row_off, col_ptr, col_off;
  std::vector<double> row_val, col_val;

  std::size_t memory_bytes() const {
    return (row_ptr.capacity() + row_off.capacity() + col_ptr.capacity() + col_off.capacity()) *
               sizeof(int) +
           (row_val.capacity() + col_val.capacity()) * sizeof(double);
  }
};

FlatFactor flatten(const SupernodalView& L) {
  FlatFactor f;
  if (L.px[L.nsuper] >= kMinSplitEntries) return f;
  const int n = L.n;
  // The entries of each row and column, in the order the supernodes hold them (rows of a column
  // ascending, so columns of a row ascending too).
  std::vector<std::vector<std::pair<int, double>>> rows(to_size(n)), cols(to_size(n));
  for (int sn = 0; sn < L.nsuper; ++sn) {
    const int k1 = L.super[sn], nscol = L.super[sn + 1] - k1;
    const int nsrow = L.pi[sn + 1] - L.pi[sn];
    const int* r = L.rows + L.pi[sn];
    for (int j = 0; j < nscol; ++j) {
      const double* col = L.x + L.px[sn] + column_offset(j, nsrow);
      for (int i = j + 1; i < nsrow; ++i) {
        rows[r[i]].emplace_back(k1 + j, col[i]);
        cols[k1 + j].emplace_back(r[i], col[i]);
      }
    }
  }
  // Lays out line k (critical entry last) into ptr/off/val, values divided by the diagonal.
  auto lay_out = [&L](int k, const std::vector<std::pair<int, double>>& e, bool critical_first,
                      std::vector<int>& off, std::vector<double>& val) {
    const int m = static_cast<int>(e.size());
    const int rest = std::max(m - 1, 0);
    for (int p = rest; p < (rest + 1) / 2 * 2; ++p) off.push_back(kRhsStride * k), val.push_back(0);
    const double inv = L.inv_diag[k];
    for (int p = 0; p < m; ++p) {
      // Forward: entries ascending, the last is critical. Backward: the first is critical.
      const auto& [j, v] = critical_first ? e[p + 1 < m ? p + 1 : 0] : e[p];
      off.push_back(kRhsStride * j), val.push_back(v * inv);
    }
    if (m == 0) off.push_back(kRhsStride * k), val.push_back(0);
  };
  f.row_ptr.assign(1, 0), f.col_ptr.assign(1, 0);
  for (int k = 0; k < n; ++k) {
    lay_out(k, rows[k], false, f.row_off, f.row_val);
    f.row_ptr.push_back(static_cast<int>(f.row_off.size()));
    lay_out(k, cols[k], true, f.col_off, f.col_val);
    f.col_ptr.push_back(static_cast<int>(f.col_off.size()));
  }
  f.valid = true;
  return f;
}

// y_i = y_i inv_i - sum of the entries of (ptr, off, val) row/column i times the rows of y at
// their offsets: the pairs in two accumulators, then the critical (last) entry; rows in order
// `begin` -> `end` (step +-1).
DEFORM_ALWAYS_INLINE void flat_sweep_body(const int* ptr, const int* off, const double* val,
                                          const double* inv, int begin, int end, int step,
                                          double* y) {
  for (int i = begin; i != end; i += step) {
    Row4 t0 = load_row(y + kRhsStride * i) * inv[i], t1 = Row4{0, 0, 0, 0};
    const int q = ptr[i + 1] - 1;
    for (int p = ptr[i]; p < q; p += 2) {
      t0 -= val[p] * load_row(y + off[p]);
      t1 -= val[p + 1] * load_row(y + off[p + 1]);
    }
    store_row(y + kRhsStride * i, (t0 + t1) - val[q] * load_row(y + off[q]));
  }
}

void flat_sweep_generic(const int* ptr, const int* off, const double* val, const double* inv,
                        int begin, int end, int step, double* y) {
  flat_sweep_body(ptr, off, val, inv, begin, end, step, y);
}
#if DEFORM_HAVE_AVX2_KERNELS
DEFORM_TARGET_AVX2 void flat_sweep_avx2(const int* ptr, const int* off, const double* val,
                                        const double* inv, int begin, int end, int step,
                                        double* y) {
  flat_sweep_body(ptr, off, val, inv, begin, end, step, y);
}
#else
#define flat_sweep_avx2 flat_sweep_generic
#endif

// L y = b, then L^T x = y, on the permuted right-hand side rows y.
void flat_solve(const FlatFactor& f, const double* inv, int n, double* y) {
  auto sweep = kernel_isa() == KernelIsa::Avx2Fma ? flat_sweep_avx2 : flat_sweep_generic;
  sweep(f.row_ptr.data(), f.row_off.data(), f.row_val.data(), inv, 0, n, 1, y);
  sweep(f.col_ptr.data(), f.col_off.data(), f.col_val.data(), inv, n - 1, -1, -1, y);
}

// Forward and backward substitution with three right-hand sides at once: one sweep over the
// factor per direction, the right-hand side row-major (x, y, z of a row together, padded to
// kRhsStride), no BLAS call per supernode (CHOLMOD's cholmod_solve2 makes two BLAS calls per
// supernode, whose overhead dominates on the small supernodes of surface meshes). The
// off-diagonal rows of a supernode with several columns are gathered once into z (forward:
// accumulated there, then scattered once) instead of once per column. With a valid split, parts
// A and B run concurrently when the pool has >= 2 threads, one after the other otherwise: the
// same arithmetic either way, so the result does not depend on the thread count.
void supernodal_solve(const SupernodalView& L, const TreeSplit& split, const FlatFactor& flat,
                      const Eigen::MatrixX3d& B, Eigen::MatrixX3d& X, const SolveScratch& w,
                      WorkerPool* pool) {
  const int n = L.n;
  double* y = w.y;
  for (int k = 0; k < n; ++k) {
    const int i = L.perm[k];
    double* yk = y + kRhsStride * k;
    yk[0] = B(i, 0), yk[1] = B(i, 1), yk[2] = B(i, 2), yk[3] = 0;
  }
  if (flat.valid) {
    flat_solve(flat, L.inv_diag, n, y);
  } else if (!split.valid) {
    forward_sweep(L, split, Part::All, y, nullptr, w.z[0]);
    backward_sweep(L, split, Part::All, y, w.z[0]);
  } else {
    const int tc = split.top_columns;
    std::fill(w.top[0], w.top[0] + kRhsStride * tc, 0.0);
    std::fill(w.top[1], w.top[1] + kRhsStride * tc, 0.0);
    auto run2 = [pool](auto&& fn) {
      if (pool && pool->threads() >= 2) {
        pool->run(2, fn);
      } else {
        fn(0);
        fn(1);
      }
    };
    run2([&](int part) {
      forward_sweep(L, split, part == 0 ? Part::A : Part::B, y, w.top[part], w.z[part]);
    });
    for (int p : split.top) {
      for (int j = L.super[p]; j < L.super[p + 1]; ++j) {
        const int k = split.top_slot[j];
        for (int c = 0; c < 3; ++c)
          y[kRhsStride * j + c] += w.top[0][kRhsStride * k + c] + w.top[1][kRhsStride * k + c];
      }
    }
    forward_sweep(L, split, Part::Top, y, nullptr, w.z[0]);
    backward_sweep(L, split, Part::Top, y, w.z[0]);
    run2([&](int part) { backward_sweep(L, split, part == 0 ? Part::A : Part::B, y, w.z[part]); });
  }
  if (X.rows() != n) X.resize(n, 3);
  for (int k = 0; k < n; ++k) {
    const int i = L.perm[k];
    const double* yk = y + kRhsStride * k;
    X(i, 0) = yk[0], X(i, 1) = yk[1], X(i, 2) = yk[2];
  }
}

}  // namespace

const char* cholesky_backend_name(CholeskyBackend b) {
  switch (b) {
    case CholeskyBackend::Auto: return "auto";
    case CholeskyBackend::Supernodal: return "supernodal";
    case CholeskyBackend::Cholmod: return "cholmod";
    case CholeskyBackend::Eigen: return "eigen";
  }
  return "unknown";
}

const char* cholesky_ordering_name(CholeskyOrdering o) {
  switch (o) {
    case CholeskyOrdering::Auto: return "auto";
    case CholeskyOrdering::Amd: return "amd";
    case CholeskyOrdering::Metis: return "metis";
    case CholeskyOrdering::Given: return "given";
  }
  return "unknown";
}

Result<CholeskyBackend> parse_cholesky_backend(std::string_view name) {
  for (CholeskyBackend b : {CholeskyBackend::Auto, CholeskyBackend::Supernodal,
                            CholeskyBackend::Cholmod, CholeskyBackend::Eigen})
    if (name == cholesky_backend_name(b)) return b;
  return invalid_argument("unknown solver '" + std::string(name) +
                          "' (valid: auto, supernodal, cholmod, eigen)");
}

Result<CholeskyOrdering> parse_cholesky_ordering(std::string_view name) {
  for (CholeskyOrdering o :
       {CholeskyOrdering::Auto, CholeskyOrdering::Amd, CholeskyOrdering::Metis})
    if (name == cholesky_ordering_name(o)) return o;
  return invalid_argument("unknown ordering '" + std::string(name) + "' (valid: auto, amd, metis)");
}

// ---------------------------------------------------------------------------------------------
// Workspace

struct CholeskyWorkspace::Impl {
  LargeVector<double> y;       // the permuted right-hand side, row-major n x kRhsStride
  std::vector<double> z[2];    // per part: the off-diagonal rows of one supernode
  std::vector<double> top[2];  // per part: forward updates of the top columns, row-major

  SolveScratch scratch(int n, int maxesize, int top_columns) {
    y.resize(kRhsStride * to_size(n));  // no-ops after the first solve
    for (int k = 0; k < 2; ++k) {
      z[k].resize(kRhsStride * (to_size(maxesize) + 1));
      top[k].resize(kRhsStride * (to_size(top_columns) + 1));
    }
    return {y.data(), {z[0].data(), z[1].data()}, {top[0].data(), top[1].data()}};
  }
};

CholeskyWorkspace::CholeskyWorkspace() : impl_(std::make_unique<Impl>()) {}
CholeskyWorkspace::CholeskyWorkspace(CholeskyWorkspace&&) noexcept = default;
CholeskyWorkspace& CholeskyWorkspace::operator=(CholeskyWorkspace&&) noexcept = default;
CholeskyWorkspace::~CholeskyWorkspace() = default;

std::size_t CholeskyWorkspace::memory_bytes() const {
  if (!impl_) return 0;
  std::size_t doubles = impl_->y.capacity();
  for (int k = 0; k < 2; ++k) doubles += impl_->z[k].capacity() + impl_->top[k].capacity();
  return sizeof(Impl) + doubles * sizeof(double);
}

// ---------------------------------------------------------------------------------------------
// Backends

struct SparseCholesky::Impl {
  virtual ~Impl() = default;
  // Sizes (and so touches) the workspace's buffers, so that no solve faults pages in.
  virtual void prepare(CholeskyWorkspace::Impl& ws) const = 0;
  virtual Status solve(const Eigen::MatrixX3d& B, Eigen::MatrixX3d& X, CholeskyWorkspace::Impl& ws,
                       WorkerPool* pool) const = 0;
  CholeskyStats stats;
};

namespace {

// Symbolic supernodal analysis by CHOLMOD (ordering, elimination tree, column counts, relaxed
// supernodes, row structure). With `order` the ordering is given (then postordered).
Result<cholmod_factor*> analyze(const CscView& A, CholeskyOrdering ordering,
                                const std::vector<int>* order, cholmod_common& c,
                                bool relaxed_like_cholmod) {
  c.supernodal = CHOLMOD_SUPERNODAL;
  c.final_ll = 1;
  c.quick_return_if_not_posdef = 1;
  c.nmethods = 1;
  c.postorder = 1;
  c.method[0].ordering = order                                 ? CHOLMOD_GIVEN
                         : ordering == CholeskyOrdering::Metis ? CHOLMOD_METIS
                                                               : CHOLMOD_AMD;
  if (!relaxed_like_cholmod) {
    for (int k = 0; k < 3; ++k) c.nrelax[k] = kNrelax[k], c.zrelax[k] = kZrelax[k];
  }
  cholmod_sparse a = cholmod_view(A);
  cholmod_factor* L =
      cholmod_analyze_p(&a, order ? const_cast<int*>(order->data()) : nullptr, nullptr, 0, &c);
  if (!L || c.status < CHOLMOD_OK) {
    if (L) cholmod_free_factor(&L, &c);
    return cholmod_failure(c, "analysis");
  }
  if (!L->is_super) {
    cholmod_free_factor(&L, &c);
    return internal_error("CHOLMOD returned a simplicial analysis");
  }
  return L;
}

CholeskyOrdering ordering_of(const cholmod_factor& L) {
  switch (L.ordering) {
    case CHOLMOD_METIS: return CholeskyOrdering::Metis;
    case CHOLMOD_GIVEN: return CholeskyOrdering::Given;
    default: return CholeskyOrdering::Amd;
  }
}

// The backends with a supernodal factor (CHOLMOD's numeric factorization and ours) share the
// solve: our kernels on a view of the factor, its elimination tree split in two (the two-thread
// back-substitution) and its flat copy (small factors).
class SupernodalSolved : public SparseCholesky::Impl {
 public:
  void prepare(CholeskyWorkspace::Impl& ws) const override {
    (void)ws.scratch(view_.n, view_.maxesize, split_.top_columns);
  }
  Status solve(const Eigen::MatrixX3d& B, Eigen::MatrixX3d& X, CholeskyWorkspace::Impl& ws,
               WorkerPool* pool) const override {
    supernodal_solve(view_, split_, flat_, B, X,
                     ws.scratch(view_.n, view_.maxesize, split_.top_columns), pool);
    return Status::ok();
  }

 protected:
  SupernodalView view_;
  TreeSplit split_;
  FlatFactor flat_;
};

// CHOLMOD's own supernodal numeric factorization (cholmod_factorize), solved by our kernel.
class CholmodFactor final : public SupernodalSolved {
 public:
  ~CholmodFactor() override {
    cholmod_free_factor(&L_, &common_);
    cholmod_finish(&common_);
  }

  static Result<std::unique_ptr<SparseCholesky::Impl>> create(const CscView& A,
                                                              CholeskyOrdering ordering,
                                                              const std::vector<int>* order) {
    auto f = std::unique_ptr<CholmodFactor>(new CholmodFactor());
    cholmod_common& c = f->common_;
    auto t0 = Clock::now();
    DEFORM_ASSIGN_OR_RETURN(f->L_, analyze(A, ordering, order, c, true));
    f->stats.analyze_ms = ms_since(t0);
    t0 = Clock::now();
    cholmod_sparse a = cholmod_view(A);
    const int ok = cholmod_factorize(&a, f->L_, &c);
    f->stats.factorize_ms = ms_since(t0);
    if (c.status == CHOLMOD_NOT_POSDEF || (ok && f->L_->minor < f->L_->n)) {
      return numerical_failure("the matrix is not positive definite (CHOLMOD stopped at column " +
                               std::to_string(f->L_->minor) + " of " + std::to_string(f->L_->n) +
                               ")");
    }
    if (!ok || c.status < CHOLMOD_OK) return cholmod_failure(c, "factorization");
    const cholmod_factor& L = *f->L_;
    const double* x = static_cast<const double*>(L.x);
    for (std::size_t k = 0; k < L.xsize; ++k) {
      if (!std::isfinite(x[k])) return numerical_failure("the Cholesky factor is not finite");
    }
    const int* super = static_cast<const int*>(L.super);
    const int* pi = static_cast<const int*>(L.pi);
    const int* px = static_cast<const int*>(L.px);
    f->inv_diag_.resize(L.n);
    for (std::size_t sn = 0; sn < L.nsuper; ++sn) {
      const int nsrow = pi[sn + 1] - pi[sn];
      for (int j = 0; j < super[sn + 1] - super[sn]; ++j)
        f->inv_diag_[super[sn] + j] = 1.0 / x[px[sn] + column_offset(j, nsrow) + j];
    }
    f->view_ = {static_cast<int>(L.n),
                static_cast<int>(L.nsuper),
                static_cast<const int*>(L.Perm),
                super,
                pi,
                px,
                static_cast<const int*>(L.s),
                x,
                f->inv_diag_.data(),
                static_cast<int>(L.maxesize)};
    f->split_ = split_tree(f->view_);
    f->flat_ = flatten(f->view_);
    CholeskyStats& s = f->stats;
    s.backend = CholeskyBackend::Cholmod;
    s.ordering = ordering_of(L);
    s.rows = static_cast<int>(L.n);
    s.factor_nonzeros = L.xsize;
    s.memory_bytes = sizeof(CholmodFactor) + sizeof(cholmod_factor) + L.xsize * sizeof(double) +
                     L.ssize * sizeof(int) + 3 * (L.nsuper + 1) * sizeof(int) +
                     2 * L.n * sizeof(int) + L.n * sizeof(double) +
                     f->split_.memory_bytes() +  // Perm, ColCount, inverse diagonal
                     f->flat_.memory_bytes();
    cholmod_free_work(&c);  // Flag, Head, Iwork, Xwork: only needed to factorize
    return std::unique_ptr<SparseCholesky::Impl>(std::move(f));
  }

 private:
  CholmodFactor() { start_common(common_); }
  cholmod_common common_{};
  cholmod_factor* L_ = nullptr;
  std::vector<double> inv_diag_;
};

// Our left-looking supernodal numeric factorization on CHOLMOD's symbolic analysis (the
// algorithm of CHOLMOD's t_cholmod_super_numeric, Chen, Davis, Hager & Rajamanickam 2008):
// supernodes in order; each one assembles its columns of A, subtracts the updates of its
// descendants (linked lists keyed by the next supernode a descendant updates), factorizes its
// diagonal block and solves its off-diagonal block. Dense kernels: plain loops below
// kBlasMinFlops multiply-adds, BLAS/LAPACK (dgemm, dpotrf, dtrsm) above. Differences from
// cholmod_factorize that matter here: no OpenMP region and no BLAS call per small supernode, no
// rescan of A per supernode, and the factor on huge pages.
class SupernodalFactor final : public SupernodalSolved {
 public:
  static Result<std::unique_ptr<SparseCholesky::Impl>> create(const CscView& A,
                                                              CholeskyOrdering ordering,
                                                              const std::vector<int>* order,
                                                              WorkerPool* pool,
                                                              bool cholmod_amalgamation) {
    auto f = std::make_unique<SupernodalFactor>();
    cholmod_common c;
    start_common(c);
    auto t0 = Clock::now();
    auto symbolic = analyze(A, ordering, order, c, cholmod_amalgamation);
    if (!symbolic.is_ok()) {
      cholmod_finish(&c);
      return symbolic.status();
    }
    cholmod_factor* L = *symbolic;
    const int n = static_cast<int>(L->n);
    const int nsuper = static_cast<int>(L->nsuper);
    f->n_ = n;
    f->nsuper_ = nsuper;
    auto copy = [](const void* p, std::size_t count, LargeVector<int>& out) {
      out.assign(static_cast<const int*>(p), static_cast<const int*>(p) + count);
    };
    copy(L->Perm, to_size(n), f->perm_);
    copy(L->super, to_size(nsuper) + 1, f->super_);
    copy(L->pi, to_size(nsuper) + 1, f->pi_);
    copy(L->px, to_size(nsuper) + 1, f->px_);
    copy(L->s, L->ssize, f->rows_);
    f->xsize_ = L->xsize;
    f->maxcsize_ = L->maxcsize;
    f->maxesize_ = static_cast<int>(L->maxesize);
    f->stats.ordering = ordering_of(*L);
    cholmod_free_factor(&L, &c);
    cholmod_finish(&c);
    f->stats.analyze_ms = ms_since(t0);

    t0 = Clock::now();
    DEFORM_RETURN_IF_ERROR(f->numeric(A, pool));
    f->stats.factorize_ms = ms_since(t0);
    f->view_ = {n,
                nsuper,
                f->perm_.data(),
                f->super_.data(),
                f->pi_.data(),
                f->px_.data(),
                f->rows_.data(),
                f->x_.data(),
                f->inv_diag_.data(),
                f->maxesize_};
    f->split_ = split_tree(f->view_);
    f->flat_ = flatten(f->view_);
    CholeskyStats& s = f->stats;
    s.backend = CholeskyBackend::Supernodal;
    s.rows = n;
    s.factor_nonzeros = f->xsize_;
    s.memory_bytes = sizeof(SupernodalFactor) + f->x_.capacity() * sizeof(double) +
                     (f->rows_.capacity() + f->super_.capacity() + f->pi_.capacity() +
                      f->px_.capacity() + f->perm_.capacity()) *
                         sizeof(int) +
                     f->inv_diag_.capacity() * sizeof(double) + f->split_.memory_bytes() +
                     f->flat_.memory_bytes();
    return std::unique_ptr<SparseCholesky::Impl>(std::move(f));
  }

 private:
  // Per-thread scratch of the numeric factorization.
  struct Part {
    std::vector<int> map;       // global row -> local row of the current supernode
    std::vector<double> C;      // one descendant's update block
    std::vector<int> relative;  // the descendant's rows mapped into the current supernode
    Status status;
  };

  // Shared state of the numeric factorization (per-supernode arrays are written by the one
  // thread that owns the supernode; head lists are per part).
  struct Numeric {
    LargeVector<int> cp, ci;  // C = P A P^T, lower triangle by columns
    LargeVector<double> cx;
    std::vector<int> super_of, next, lpos, owner;  // owner: the head list a supernode links into
    std::vector<int> head[2];                      // per part: descendants keyed by next target
  };

  Status numeric(const CscView& A, WorkerPool* pool) {
    const int n = n_;
    Numeric nu;
    {
      LargeVector<int> rank(to_size(n));
      for (int k = 0; k < n; ++k) rank[perm_[k]] = k;
      nu.cp.assign(to_size(n) + 1, 0);
      for (int j = 0; j < n; ++j)
        for (int q = A.col_start[j]; q < A.col_start[j + 1]; ++q)
          if (A.row[q] >= j) ++nu.cp[std::min(rank[A.row[q]], rank[j]) + 1];
      for (int j = 0; j < n; ++j) nu.cp[j + 1] += nu.cp[j];
      nu.ci.resize(to_size(nu.cp[n]));
      nu.cx.resize(nu.ci.size());
      LargeVector<int> fill(nu.cp.begin(), nu.cp.end() - 1);
      for (int j = 0; j < n; ++j)
        for (int e = A.col_start[j]; e < A.col_start[j + 1]; ++e) {
          if (A.row[e] < j) continue;
          const int a = rank[A.row[e]], b = rank[j];
          const int q = fill[std::min(a, b)]++;
          nu.ci[q] = std::max(a, b);
          nu.cx[q] = A.value[e];
        }
    }
    x_.resize(xsize_);  // huge pages: zero-filled
    inv_diag_.resize(to_size(n));
    nu.super_of.resize(to_size(n));
    for (int s = 0; s < nsuper_; ++s)
      for (int j = super_[s]; j < super_[s + 1]; ++j) nu.super_of[j] = s;
    nu.next.assign(to_size(nsuper_), -1);
    nu.lpos.assign(to_size(nsuper_), 0);
    nu.owner.assign(to_size(nsuper_), 0);
    nu.head[0].assign(to_size(nsuper_), -1);

    // Two parts when the elimination tree splits well (by flops): A and B concurrently, then the
    // top path. Without a pool the parts run one after the other (same arithmetic).
    const SupernodalView shape{n,          nsuper_,      nullptr, super_.data(), pi_.data(),
                               px_.data(), rows_.data(), nullptr, nullptr,       0};
    const TreeSplit split = split_tree(shape, true);
    Part parts[2];
    for (Part& p : parts) {
      p.map.assign(to_size(n), -1);
      p.C.resize(std::max<std::size_t>(maxcsize_, 1));
    }
    if (!split.valid) {
      for (int s = 0; s < nsuper_; ++s) {
        DEFORM_RETURN_IF_ERROR(supernode(s, nu, parts[0], 1));
      }
    } else {
      nu.head[1].assign(to_size(nsuper_), -1);
      for (int s = 0; s < nsuper_; ++s) nu.owner[s] = split.part[s] == 0 ? 1 : 0;
      auto task = [&](int part) {
        Part& p = parts[part];
        for (int s = part == 0 ? split.a_begin : 0;
             s <= (part == 0 ? split.a_end : nsuper_ - 1) && p.status.is_ok(); ++s) {
          if (part == 1 && split.part[s] != 0) continue;
          p.status = supernode(s, nu, p, 1);
        }
      };
      if (pool && pool->threads() >= 2) {
        pool->run(2, task);
      } else {
        task(0);
        task(1);
      }
      for (const Part& p : parts) DEFORM_RETURN_IF_ERROR(p.status);
      for (int t : split.top) {
        DEFORM_RETURN_IF_ERROR(supernode(t, nu, parts[0], 2));
      }
    }
    for (double v : x_) {
      if (!std::isfinite(v)) return numerical_failure("the Cholesky factor is not finite");
    }
    return Status::ok();
  }

  // Factorizes supernode s: assembles A's columns, subtracts its descendants' updates (from
  // `lists` head lists: 1 = its own part's, 2 = both), factorizes the diagonal block and solves
  // the off-diagonal one, then links s into the list of the next supernode it updates.
  Status supernode(int s, Numeric& nu, Part& part, int lists) {
    double* X = x_.data();
    const int* Ls = rows_.data();
    const int k1 = super_[s], k2 = super_[s + 1], nscol = k2 - k1;
    const int psi = pi_[s], nsrow = pi_[s + 1] - psi;
    double* Xs = X + px_[s];
    std::vector<int>& map = part.map;
    for (int i = 0; i < nsrow; ++i) map[Ls[psi + i]] = i;
    // Assemble A's columns k1..k2-1.
    for (int j = k1; j < k2; ++j) {
      double* col = Xs + column_offset(j - k1, nsrow);
      for (int q = nu.cp[j]; q < nu.cp[j + 1]; ++q) col[map[nu.ci[q]]] += nu.cx[q];
    }
    // Updates from the descendants whose next rows fall into k1..k2-1.
    const int own = nu.owner[s];
    for (int l = 0; l < 2; ++l) {
      const int list = lists == 2 ? l : own;
      if (lists != 2 && l > 0) break;
      if (nu.head[list].empty()) continue;
      for (int d = nu.head[list][s]; d >= 0;) {
        const int dnext = nu.next[d];
        const int pdi = pi_[d], pdend = pi_[d + 1];
        const int ndcol = super_[d + 1] - super_[d], ndrow = pdend - pdi;
        const int p1 = nu.lpos[d];
        int p2 = p1;
        while (p2 < pdend && Ls[p2] < k2) ++p2;
        const int ndrow1 = p2 - p1, ndrow2 = pdend - p1;
        const double* D = X + px_[d] + (p1 - pdi);  // row p1, column 0; ld ndrow
        double* C = part.C.data();
        // C (ndrow2 x ndrow1) = D[0:ndrow2, :] * D[0:ndrow1, :]^T
        const long flops = static_cast<long>(ndrow2) * ndrow1 * ndcol;
        if (flops >= kBlasMinFlops) {
          const double one = 1.0, zero = 0.0;
          dgemm_("N", "T", &ndrow2, &ndrow1, &ndcol, &one, D, &ndrow, D, &ndrow, &zero, C, &ndrow2);
        } else {
          std::fill(C, C + static_cast<std::ptrdiff_t>(ndrow2) * ndrow1, 0.0);
          for (int k = 0; k < ndcol; ++k) {
            const double* dk = D + column_offset(k, ndrow);
            for (int jj = 0; jj < ndrow1; ++jj) {
              const double a = dk[jj];
              double* cj = C + column_offset(jj, ndrow2);
              for (int ii = jj; ii < ndrow2; ++ii) cj[ii] += dk[ii] * a;
            }
          }
        }
        // Scatter-subtract into s through the relative map of d's rows.
        part.relative.resize(to_size(ndrow2));
        int* relative = part.relative.data();
        for (int ii = 0; ii < ndrow2; ++ii) relative[ii] = map[Ls[p1 + ii]];
        for (int jj = 0; jj < ndrow1; ++jj) {
          double* target = Xs + column_offset(Ls[p1 + jj] - k1, nsrow);
          const double* cj = C + column_offset(jj, ndrow2);
          for (int ii = jj; ii < ndrow2; ++ii) target[relative[ii]] -= cj[ii];
        }
        nu.lpos[d] = p2;
        if (p2 < pdend) link(d, nu.super_of[Ls[p2]], nu);
        d = dnext;
      }
    }
    // Factorize the diagonal block, then L21 = A21 L11^{-T}.
    const int m = nsrow - nscol;
    if (static_cast<long>(nscol) * nscol * nscol >= 3 * kBlasMinFlops) {
      int info = 0;
      dpotrf_("L", &nscol, Xs, &nsrow, &info);
      if (info != 0) return not_positive_definite(k1 + info - 1);
      if (m > 0) {
        const double one = 1.0;
        dtrsm_("R", "L", "T", "N", &m, &nscol, &one, Xs, &nsrow, Xs + nscol, &nsrow);
      }
    } else {
      for (int j = 0; j < nscol; ++j) {
        double* cj = Xs + column_offset(j, nsrow);
        // Column j -= sum_{k<j} L[:,k] * L[j,k]  (rows j..nsrow-1)
        for (int k = 0; k < j; ++k) {
          const double* ck = Xs + column_offset(k, nsrow);
          const double ljk = ck[j];
          for (int i = j; i < nsrow; ++i) cj[i] -= ck[i] * ljk;
        }
        const double d = cj[j];
        if (!(d > 0) || !std::isfinite(d)) return not_positive_definite(k1 + j);
        const double ljj = std::sqrt(d), inv = 1.0 / ljj;
        cj[j] = ljj;
        for (int i = j + 1; i < nsrow; ++i) cj[i] *= inv;
      }
    }
    for (int j = 0; j < nscol; ++j) {
      const double ljj = Xs[column_offset(j, nsrow) + j];
      if (!(ljj > 0) || !std::isfinite(ljj)) return not_positive_definite(k1 + j);
      inv_diag_[k1 + j] = 1.0 / ljj;
    }
    // s updates the supernode of its first off-diagonal row next.
    nu.lpos[s] = psi + nscol;
    if (nscol < nsrow) link(s, nu.super_of[Ls[psi + nscol]], nu);
    return Status::ok();
  }

  // Puts descendant d on the list of target supernode t (in d's part's lists).
  static void link(int d, int t, Numeric& nu) {
    std::vector<int>& head = nu.head[nu.owner[d]];
    nu.next[d] = head[t];
    head[t] = d;
  }

  Status not_positive_definite(int k) const {
    return numerical_failure("the matrix is not positive definite (pivot " + std::to_string(k) +
                             " of " + std::to_string(n_) + " in elimination order, row " +
                             std::to_string(perm_[k]) + ")");
  }

  int n_ = 0, nsuper_ = 0;
  std::size_t xsize_ = 0, maxcsize_ = 0;
  int maxesize_ = 0;
  LargeVector<int> perm_, super_, pi_, px_, rows_;
  LargeVector<double> x_, inv_diag_;
};

class EigenFactor final : public SparseCholesky::Impl {
 public:
  using Ldlt =
      Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>, Eigen::Lower, Eigen::AMDOrdering<int>>;

  static Result<std::unique_ptr<SparseCholesky::Impl>> create(const CscView& view) {
    const int nnz = view.col_start[view.rows];
    const Eigen::SparseMatrix<double> A = Eigen::Map<const Eigen::SparseMatrix<double>>(
        view.rows, view.rows, nnz, view.col_start, view.row, view.value);
    auto f = std::make_unique<EigenFactor>();
    auto t0 = Clock::now();
    f->ldlt_.analyzePattern(A);
    f->stats.analyze_ms = ms_since(t0);
    if (f->ldlt_.info() != Eigen::Success) return numerical_failure("Eigen LDLT analysis failed");
    t0 = Clock::now();
    f->ldlt_.factorize(A);
    f->stats.factorize_ms = ms_since(t0);
    if (f->ldlt_.info() != Eigen::Success) {
      return numerical_failure(
          "the matrix is not positive definite (Eigen LDLT found a zero pivot)");
    }
    const Eigen::VectorXd& D = f->ldlt_.vectorD();
    for (Eigen::Index k = 0; k < D.size(); ++k) {
      if (!(D[k] > 0) || !std::isfinite(D[k])) {
        return numerical_failure("the matrix is not positive definite (LDLT pivot " +
                                 std::to_string(k) + " of " + std::to_string(D.size()) + " is " +
                                 std::to_string(D[k]) + ")");
      }
    }
    const auto& L = f->ldlt_.matrixL().nestedExpression();
    for (Eigen::Index k = 0; k < L.nonZeros(); ++k) {
      if (!std::isfinite(L.valuePtr()[k]))
        return numerical_failure("the LDLT factor is not finite");
    }
    f->perm_ = f->ldlt_.permutationP().indices();
    CholeskyStats& s = f->stats;
    s.backend = CholeskyBackend::Eigen;
    s.ordering = CholeskyOrdering::Amd;
    s.rows = static_cast<int>(A.rows());
    s.factor_nonzeros = to_size(L.nonZeros()) + to_size(A.rows());
    // Factor (values + row ids + column starts), D, P, P^-1, the elimination tree and column
    // counts Eigen keeps, and our copy of P.
    s.memory_bytes = sizeof(EigenFactor) + to_size(L.nonZeros()) * (sizeof(double) + sizeof(int)) +
                     to_size(A.rows()) * (sizeof(double) + 6 * sizeof(int));
    return std::unique_ptr<SparseCholesky::Impl>(std::move(f));
  }

  void prepare(CholeskyWorkspace::Impl& ws) const override {
    ws.y.resize(3 * to_size(ldlt_.matrixL().rows()));
  }
  Status solve(const Eigen::MatrixX3d& B, Eigen::MatrixX3d& X, CholeskyWorkspace::Impl& ws,
               WorkerPool*) const override {
    const auto& L = ldlt_.matrixL().nestedExpression();
    const Eigen::VectorXd& D = ldlt_.vectorD();
    const int n = static_cast<int>(L.rows());
    ws.y.resize(3 * to_size(n));  // no-op after the first solve
    double* y = ws.y.data();
    const int* perm = perm_.data();
    for (int i = 0; i < n; ++i) {
      double* yi = y + 3 * perm[i];
      yi[0] = B(i, 0);
      yi[1] = B(i, 1);
      yi[2] = B(i, 2);
    }
    const int* Lp = L.outerIndexPtr();
    const int* Li = L.innerIndexPtr();
    const double* Lx = L.valuePtr();
    // L y = b (unit lower, column sweep).
    for (int j = 0; j < n; ++j) {
      const double y0 = y[3 * j], y1 = y[3 * j + 1], y2 = y[3 * j + 2];
      for (int p = Lp[j]; p < Lp[j + 1]; ++p) {
        double* yi = y + 3 * Li[p];
        const double l = Lx[p];
        yi[0] -= l * y0;
        yi[1] -= l * y1;
        yi[2] -= l * y2;
      }
    }
    // D y = y; L^T y = y (unit upper as dot products with the columns of L).
    for (int j = n - 1; j >= 0; --j) {
      const double inv = 1.0 / D[j];
      double y0 = y[3 * j] * inv, y1 = y[3 * j + 1] * inv, y2 = y[3 * j + 2] * inv;
      for (int p = Lp[j]; p < Lp[j + 1]; ++p) {
        const double* yi = y + 3 * Li[p];
        const double l = Lx[p];
        y0 -= l * yi[0];
        y1 -= l * yi[1];
        y2 -= l * yi[2];
      }
      y[3 * j] = y0;
      y[3 * j + 1] = y1;
      y[3 * j + 2] = y2;
    }
    if (X.rows() != n) X.resize(n, 3);
    for (int i = 0; i < n; ++i) {
      const double* yi = y + 3 * perm[i];
      X(i, 0) = yi[0];
      X(i, 1) = yi[1];
      X(i, 2) = yi[2];
    }
    return Status::ok();
  }

 private:
  Ldlt ldlt_;
  Eigen::VectorXi perm_;
};

}  // namespace

// ---------------------------------------------------------------------------------------------

SparseCholesky::SparseCholesky(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
SparseCholesky::SparseCholesky(SparseCholesky&&) noexcept = default;
SparseCholesky& SparseCholesky::operator=(SparseCholesky&&) noexcept = default;
SparseCholesky::~SparseCholesky() = default;

int SparseCholesky::rows() const {
  return impl_->stats.rows;
}
const CholeskyStats& SparseCholesky::stats() const {
  return impl_->stats;
}
CholeskyWorkspace SparseCholesky::make_workspace() const {
  CholeskyWorkspace ws;
  impl_->prepare(*ws.impl_);
  return ws;
}

Result<SparseCholesky> SparseCholesky::factorize(const Eigen::SparseMatrix<double>& A,
                                                 const CholeskyOptions& options,
                                                 const std::vector<int>* order) {
  if (A.rows() != A.cols() || A.rows() == 0) {
    return invalid_argument("the system matrix is " + std::to_string(A.rows()) + " x " +
                            std::to_string(A.cols()) + "; a non-empty square matrix is required");
  }
  if (!A.isCompressed()) {
    Eigen::SparseMatrix<double> compressed = A;
    compressed.makeCompressed();
    return factorize(CscView{static_cast<int>(compressed.rows()), compressed.outerIndexPtr(),
                             compressed.innerIndexPtr(), compressed.valuePtr()},
                     options, order);
  }
  return factorize(
      CscView{static_cast<int>(A.rows()), A.outerIndexPtr(), A.innerIndexPtr(), A.valuePtr()},
      options, order);
}

Result<SparseCholesky> SparseCholesky::factorize(const CscView& A, const CholeskyOptions& options,
                                                 const std::vector<int>* order) {
  const int n = A.rows;
  if (n <= 0) return invalid_argument("the system matrix is empty");
  if (order && static_cast<int>(order->size()) != n) {
    return invalid_argument("the given ordering has " + std::to_string(order->size()) +
                            " entries for " + std::to_string(n) + " rows");
  }
  for (int k = 0; k < A.col_start[n]; ++k) {
    if (!std::isfinite(A.value[k]))
      return invalid_argument("the system matrix has a non-finite entry");
  }
  CholeskyBackend backend = options.backend;
  if (backend == CholeskyBackend::Auto) backend = CholeskyBackend::Supernodal;
  if (backend == CholeskyBackend::Eigen && options.ordering == CholeskyOrdering::Metis) {
    return invalid_argument(
        "ordering 'metis' needs solver 'supernodal' or 'cholmod' (Eigen orders with AMD)");
  }
  const CholeskyOrdering ordering =
      options.ordering == CholeskyOrdering::Metis ? CholeskyOrdering::Metis : CholeskyOrdering::Amd;
  try {
    Result<std::unique_ptr<Impl>> impl = [&]() -> Result<std::unique_ptr<Impl>> {
      switch (backend) {
        case CholeskyBackend::Eigen: return EigenFactor::create(A);
        case CholeskyBackend::Cholmod: return CholmodFactor::create(A, ordering, order);
        default: {
          limit_blas_threads();  // also for one thread: the same dgemm results either way
          std::unique_ptr<WorkerPool> pool;
          if (WorkerPool::resolve(options.threads) >= 2) pool = std::make_unique<WorkerPool>(2);
          return SupernodalFactor::create(A, ordering, order, pool.get(),
                                          options.cholmod_amalgamation);
        }
      }
    }();
    if (!impl.is_ok()) return impl.status();
    SparseCholesky factor(std::move(impl).value());
    DEFORM_RETURN_IF_ERROR(factor.check_residual(A));
    return factor;
  } catch (const std::bad_alloc&) {
    return resource_exhausted("out of memory while factorizing a " + std::to_string(n) + " x " +
                              std::to_string(n) + " system");
  }
}

// One solve against a known right-hand side: b = A x0 for a fixed, varied x0 (3 columns), then
// the normwise backward error ||A x - b||_inf / (||A||_inf ||x||_inf + ||b||_inf). A stable
// Cholesky solve gives ~1e-16 times a small factor of n; a factor that is wrong (a breakdown
// the pivots did not show, a bad ordering, memory corruption) gives O(1). Costs one solve and
// two products with A, a few percent of the factorization. Two n x 3 arrays only (x0 is
// recomputed where needed, the solve runs in place and A x - b = A (x - x0)): on a 692k-row
// system each array is 17 MB of fresh memory, ~80 ms of page faults on the deployment VM.
Status SparseCholesky::check_residual(const CscView& A) const {
  const int n = A.rows;
  auto x0 = [](int k, int c) {
    return c == 0   ? 1.0 + 0.125 * (k % 7)
           : c == 1 ? ((k % 2 == 0) ? 1.0 : -1.0)
                    : 1.0 / (1.0 + (k % 13));
  };
  // y = A x for the symmetric A from its lower triangle (entries above the diagonal, if present,
  // are ignored, as factorize() does); x given entry-wise.
  auto multiply = [&](auto&& x, Eigen::MatrixX3d& y) {
    y.setZero();
    for (int j = 0; j < n; ++j) {
      for (int p = A.col_start[j]; p < A.col_start[j + 1]; ++p) {
        const int i = A.row[p];
        if (i < j) continue;
        const double a = A.value[p];
        for (int c = 0; c < 3; ++c) {
          y(i, c) += a * x(j, c);
          if (i != j) y(j, c) += a * x(i, c);
        }
      }
    }
  };
  Eigen::MatrixX3d b(n, 3), r(n, 3);
  multiply(x0, b);
  const double b_norm = b.cwiseAbs().maxCoeff();
  double a_norm = 0;  // ||A||_inf = the largest absolute row sum
  {
    Eigen::VectorXd row_sum = Eigen::VectorXd::Zero(n);
    for (int j = 0; j < n; ++j) {
      for (int p = A.col_start[j]; p < A.col_start[j + 1]; ++p) {
        const int i = A.row[p];
        if (i < j) continue;
        row_sum[i] += std::abs(A.value[p]);
        if (i != j) row_sum[j] += std::abs(A.value[p]);
      }
    }
    a_norm = row_sum.maxCoeff();
  }
  CholeskyWorkspace ws = make_workspace();
  DEFORM_RETURN_IF_ERROR(solve(b, b, ws, nullptr));  // b is x now
  const double x_norm = b.cwiseAbs().maxCoeff();
  for (int k = 0; k < n; ++k)
    for (int c = 0; c < 3; ++c) b(k, c) -= x0(k, c);
  multiply(b, r);  // A (x - x0) = A x - b
  const double scale = a_norm * x_norm + b_norm;
  const double error = r.cwiseAbs().maxCoeff() / (scale > 0 ? scale : 1.0);
  if (!std::isfinite(error) || error > 1e-9) {
    return numerical_failure("the factorization fails its residual check (backward error " +
                             std::to_string(error) + " on a test solve; expected ~1e-15)");
  }
  return Status::ok();
}

Status SparseCholesky::solve(const Eigen::MatrixX3d& B, Eigen::MatrixX3d& X, CholeskyWorkspace& ws,
                             WorkerPool* pool) const {
  if (B.rows() != rows()) {
    return invalid_argument("right-hand side has " + std::to_string(B.rows()) +
                            " rows, the system " + std::to_string(rows()));
  }
  if (!ws.impl_) ws.impl_ = std::make_unique<CholeskyWorkspace::Impl>();
  return impl_->solve(B, X, *ws.impl_, pool);
}

}  // namespace deform
