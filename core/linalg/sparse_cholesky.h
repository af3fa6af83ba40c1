// A sparse symmetric positive-definite solver: factorize once, then solve n x 3 right-hand
// sides (the three coordinates) together, as often as needed, from several threads at once.
//
// Backends (implementation behind a pimpl; nothing of CHOLMOD leaks into this header):
//   Supernodal  CHOLMOD's symbolic analysis (ordering, elimination tree, supernodes; no
//               relaxed amalgamation) and our own left-looking supernodal numeric LL^T: plain
//               loops for small blocks, BLAS/LAPACK (OpenBLAS) for large ones, the factor on
//               huge pages.
//   Cholmod     CHOLMOD's supernodal numeric factorization (cholmod_factorize) as it is.
//   Eigen       Eigen's SimplicialLDLT (AMD ordering).
// All three solve with an own three-column kernel that sweeps the factor once per direction
// (and, for the supernodal layouts, can split the elimination tree over two threads); the
// supernodal one keeps each right-hand-side row in one 4-double vector, compiled for the
// baseline and for AVX2 + FMA (common/kernel_isa.h). Small supernodal factors (< 32k stored
// entries, ~3000 mesh vertices) also keep their entries flat by rows and by columns and solve
// by dot products: per-supernode bookkeeping dominates there.
// Auto = Supernodal, ordering Auto = AMD (METIS: less fill, much longer to compute).
//
// Why our own numeric factorization and solve rather than CHOLMOD's (the decision and its data):
// BM_CholeskyFair (bench/bench_cholesky_fair.cpp; table and run context in bench/README.md,
// data in bench/results/cholesky-fair.json and cholesky-fair-692k.json) runs both on the ARAP
// system of armadillo 43k (34.3k free rows) and 692k (548.5k free rows) with the same AMD
// permutation, the same supernode amalgamation (ours, or CHOLMOD's default via
// CholeskyOptions::cholmod_amalgamation), the same OpenBLAS/OpenMP threads and the same
// huge-page allocator. Commands (through bench/run.sh NAME -- ...):
//   build-bench/bin/deform_bench_core --benchmark_filter=BM_CholeskyFair
//     --benchmark_enable_random_interleaving=true
//   build-bench/bin/deform_bench_core
//     '--benchmark_filter=BM_CholeskyFair/armadillo-692k-wave/(ours|cholmod/relax:cholmod)'
//     --benchmark_enable_random_interleaving=true
// (5 repetitions at 43k, 3 + 3 at 692k, on the 2-core VM shared with three other engineers'
// builds: load average 6-8, so wall times stretch, up to ~2x the solve's CPU time; ratios are
// CHOLMOD / ours, min / median over the repetitions, wall time unless said otherwise):
//   numeric factorization, CHOLMOD's amalgamation for both (CHOLMOD at its best; with ours,
//   no amalgamation, CHOLMOD is 6-27x slower: it makes BLAS calls per tiny supernode):
//     43k   1 BLAS thread 6.7x / 6.0x, 2 BLAS + 2 own threads 2.4x / 2.9x
//     692k  1 thread 2.4x / 3.1x,       2 + 2 threads 3.5x / 2.1x
//   and ours as shipped (no amalgamation) against CHOLMOD's default, 1 thread: 43k 3.2x-4.1x /
//   5.4x-5.5x (28 / 30 ms against 91-116 / 163-168; malloc or huge pages), 692k 3.3x / 3.1x
//   (0.93 / 1.68 s against 3.07 / 5.24 s).
//   3-column solve (cholmod_solve2 against our kernel), the same factor layout, equal threads:
//     43k   1 thread 2.4x / 2.9x (CPU time 2.2x / 1.95x), 2 threads 3.3x / 2.6x
//     692k  1 thread 0.94x / 1.11x (CPU time 1.54x / 1.42x), 2 threads 1.37x / 2.8x
//   and ours as deformd runs it (our layout, 1 BLAS thread, its 2-thread tree split) against
//   CHOLMOD's fastest configuration (1 thread; its 2-BLAS-thread solve is slower here):
//   43k 2.4x / 1.9x (3.2 / 6.5 ms against 7.6 / 12.6), 692k 1.19x / 1.24x (145 / 189 ms against
//   172 / 235).
// Re-run of the 692k rows on the quiet machine (bench/results/cholesky-fair-692k.json, load
// average 1.7, 3 repetitions, min / median): the 3-column solve on the same layout, 1 thread,
// CHOLMOD 134 / 137 ms against ours 92 / 93 ms (1.46x / 1.47x); 2 threads 132 / 133 against
// 54 / 57 (2.4x / 2.3x); ours as deformd runs it 52 / 54 ms against CHOLMOD's best 132 / 133
// (2.5x). Numeric factorization: ours as shipped 393 / 406 ms against CHOLMOD's best 1803 /
// 1951 ms (4.6x / 4.8x). The loaded run's 692k solve ratios (0.94x-1.24x) were the other
// builds' noise.
// Decision: keep both, at every size. The numeric factorization is >= 2x faster in every
// configuration (4.6x at 692k on the quiet machine; it is most of the precompute a user waits
// for when a session starts), and the per-frame solve >= 1.46x at 692k on one thread and >= 2x
// as deformd runs it at 43k and 692k, above the 1.3x that matters to a user's frame time.
// CHOLMOD stays the analysis (ordering, supernodes) and the `cholmod` backend.
#pragma once

#include <Eigen/Core>
#include <Eigen/SparseCore>
#include <cstddef>
#include <memory>
#include <string_view>
#include <vector>

#include "common/status.h"

namespace deform {

class WorkerPool;

enum class CholeskyBackend { Auto, Supernodal, Cholmod, Eigen };
enum class CholeskyOrdering {
  Auto,   ///< AMD (METIS gives less fill but takes several times longer to compute)
  Amd,    ///< approximate minimum degree
  Metis,  ///< METIS nested dissection (not with Eigen)
  Given,  ///< (reported only) the caller's order
};
/// "auto", "supernodal", "cholmod", "eigen" / "auto", "amd", "metis", "given".
const char* cholesky_backend_name(CholeskyBackend b);
const char* cholesky_ordering_name(CholeskyOrdering o);
/// Parses the names above. Errors: InvalidArgument listing the valid names.
Result<CholeskyBackend> parse_cholesky_backend(std::string_view name);
Result<CholeskyOrdering> parse_cholesky_ordering(std::string_view name);

struct CholeskyOptions {
  CholeskyBackend backend = CholeskyBackend::Auto;
  CholeskyOrdering ordering = CholeskyOrdering::Auto;
  /// Threads of the Supernodal numeric factorization (two independent halves of the elimination
  /// tree at most); 0 = all hardware threads, 1 = the calling thread only. The factor does not
  /// depend on it (bit for bit). The first Supernodal factorization sets OpenBLAS to one thread
  /// (process-wide), so that BLAS does not oversubscribe the cores.
  int threads = 0;
  /// Benchmarks only (bench/bench_cholesky_fair.cpp): the Supernodal backend on CHOLMOD's default
  /// supernode amalgamation instead of ours (none), to compare both on the same layout.
  bool cholmod_amalgamation = false;
};

/// What a factorization did (for reports and benchmarks).
struct CholeskyStats {
  CholeskyBackend backend = CholeskyBackend::Auto;     ///< the one used (never Auto)
  CholeskyOrdering ordering = CholeskyOrdering::Auto;  ///< the one used (never Auto)
  int rows = 0;
  std::size_t factor_nonzeros = 0;  ///< entries stored in the factor (supernodal: incl. padding)
  std::size_t memory_bytes = 0;     ///< bytes held by the factor
  double analyze_ms = 0;            ///< ordering + symbolic analysis
  double factorize_ms = 0;          ///< numeric factorization
};

/// A square sparse matrix in compressed columns (0-based, rows sorted within a column):
/// the entries of column j are row[col_start[j] .. col_start[j+1]) with value[...]; col_start has
/// rows + 1 entries. For SparseCholesky only the lower triangle (row >= column) is read.
struct CscView {
  int rows = 0;
  const int* col_start = nullptr;
  const int* row = nullptr;
  const double* value = nullptr;
};

/// Per-caller scratch of solves: reused across solves, so a solve allocates nothing after the
/// first one. Not shareable between concurrent solves. Made by SparseCholesky::make_workspace().
class CholeskyWorkspace {
 public:
  CholeskyWorkspace();
  CholeskyWorkspace(CholeskyWorkspace&&) noexcept;
  CholeskyWorkspace& operator=(CholeskyWorkspace&&) noexcept;
  ~CholeskyWorkspace();
  std::size_t memory_bytes() const;

  struct Impl;

 private:
  friend class SparseCholesky;
  std::unique_ptr<Impl> impl_;
};

/// A factorized SPD matrix. Immutable after factorize(); solve() is const and thread-safe
/// (each concurrent caller with its own workspace). Move-only.
class SparseCholesky {
 public:
  /// Factorizes A.
  /// @param[in] A  n x n symmetric positive definite; only its lower triangle (row >= column)
  ///               is read, so the upper triangle may be left out (saves memory).
  /// Errors: InvalidArgument for a non-square or empty matrix, non-finite entries or an order of
  /// the wrong size;
  /// NumericalFailure when A is not positive definite (the message names the pivot) or the
  /// factor is not finite or fails its residual check (check_residual); ResourceExhausted when
  /// the factorization runs out of memory.
  /// @param[in] order  optional fill-reducing order (order[k] = row eliminated k-th, a
  ///                   permutation of 0..n-1), e.g. computed once per mesh; it replaces
  ///                   options.ordering (Supernodal and Cholmod; Eigen ignores it).
  static Result<SparseCholesky> factorize(const CscView& A, const CholeskyOptions& options = {},
                                          const std::vector<int>* order = nullptr);
  /// The same for an Eigen matrix (compressed on the fly when it is not).
  static Result<SparseCholesky> factorize(const Eigen::SparseMatrix<double>& A,
                                          const CholeskyOptions& options = {},
                                          const std::vector<int>* order = nullptr);

  SparseCholesky(SparseCholesky&&) noexcept;
  SparseCholesky& operator=(SparseCholesky&&) noexcept;
  SparseCholesky(const SparseCholesky&) = delete;
  SparseCholesky& operator=(const SparseCholesky&) = delete;
  ~SparseCholesky();

  int rows() const;
  const CholeskyStats& stats() const;
  /// The test factorize() runs on every factor: one solve against b = A x0, refused with
  /// NumericalFailure when its normwise backward error exceeds 1e-9.
  Status check_residual(const CscView& A) const;
  std::size_t memory_bytes() const { return stats().memory_bytes; }

  CholeskyWorkspace make_workspace() const;

  /// Solves A X = B.
  /// @param[in]     B     n x 3
  /// @param[out]    X     n x 3 (resized when its shape differs; may be B itself)
  /// @param[in,out] ws    from make_workspace() of this solver
  /// @param[in]     pool  optional: with >= 2 threads the supernodal backends split the
  ///                      elimination tree in two independent halves and solve them
  ///                      concurrently (same result as without a pool, bit for bit)
  /// Errors: InvalidArgument for a wrong shape; NumericalFailure when the backend fails.
  /// The result is not checked for finiteness (callers check what they return).
  Status solve(const Eigen::MatrixX3d& B, Eigen::MatrixX3d& X, CholeskyWorkspace& ws,
               WorkerPool* pool = nullptr) const;

  struct Impl;

 private:
  explicit SparseCholesky(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace deform
