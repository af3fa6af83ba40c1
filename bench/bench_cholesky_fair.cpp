// BM_CholeskyFair: our supernodal factorization and three-column solve (SparseCholesky,
// backend Supernodal) against CHOLMOD's own (cholmod_factorize, cholmod_solve2) under the same
// conditions, which BM_Cholesky does not give (its "cholmod" backend keeps CHOLMOD's default
// supernode amalgamation and solves with our kernel):
//   - the same permutation: one AMD order of the system, computed once per scenario and given
//     to both analyses (CHOLMOD_GIVEN, postordered the same way);
//   - the same supernode amalgamation: relax:none sets CHOLMOD's nrelax[] / zrelax[] to ours
//     (0, 0, 0: fundamental supernodes only; the symbolic factors are then identical, see the
//     factor_nnz counter); relax:cholmod is CHOLMOD with its default amalgamation (4, 16, 48 /
//     0.8, 0.1, 0.05), for reference;
//   - the same threads: blas:<b> OpenBLAS threads (and OpenMP threads, which CHOLMOD uses) for
//     both; threads:<t> our own threads (tree split of the factorization; a 2-thread pool for
//     the solve). blas:1/threads:2 is ours as deformd runs it;
//   - the same memory: mem:huge puts CHOLMOD's blocks on the huge-page allocator ours uses
//     (first-touch page faults are expensive on the VM, see huge_pages.h); mem:malloc is CHOLMOD
//     with the default allocator, for reference.
// Counters: factorize_ms (numeric factorization only; the symbolic analysis is not timed),
// solve3_ms (one n x 3 solve, forward + backward substitution with the permutations, mean of
// 10 after a warm-up solve), factor_nnz, supernodes, residual (max |A X - B| / max |B|).
// The system is BM_Cholesky's: the cotangent Laplacian without the scenario's constrained rows.
#include <SuiteSparse_config.h>
#include <benchmark/benchmark.h>
#include <cholmod.h>
#include <dlfcn.h>
#include <time.h>

#include <algorithm>
#include <chrono>
#include <cstring>
#include <string>
#include <vector>

#include "bench/bench_support.h"
#include "common/timing.h"
#include "laplacian/cotan_laplacian.h"
#include "linalg/huge_pages.h"
#include "linalg/sparse_cholesky.h"
#include "linalg/worker_pool.h"

namespace deform::bench {
namespace {

// Process CPU time, ms (all threads): on a shared, oversubscribed machine the wall time of a
// one-thread run stretches with the other load, its CPU time much less.
double cpu_ms() {
  timespec t{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t);
  return 1e3 * static_cast<double>(t.tv_sec) + 1e-6 * static_cast<double>(t.tv_nsec);
}

// OpenBLAS and OpenMP thread counts, looked up at run time (both are loaded with CHOLMOD).
void set_library_threads(int threads) {
  using SetThreads = void (*)(int);
  for (const char* name : {"openblas_set_num_threads", "omp_set_num_threads"})
    if (auto* set = reinterpret_cast<SetThreads>(dlsym(RTLD_DEFAULT, name))) set(threads);
}

// mem:huge gives CHOLMOD the allocator our factor uses (core/linalg/huge_pages.h: blocks of 2 MB
// or more on their own transparent-huge-page mapping, populated in one call), through
// SuiteSparse_config's hooks; a 64-byte header keeps each block's size. mem:malloc is CHOLMOD
// as it comes (glibc malloc: a fresh mmap, faulted in 4 KiB pages, for every large block).
constexpr std::size_t kHeader = 64;
void* huge_malloc(std::size_t bytes) {
  try {
    auto* p = static_cast<char*>(allocate_large(bytes + kHeader));
    std::memcpy(p, &bytes, sizeof bytes);
    return p + kHeader;
  } catch (const std::bad_alloc&) {
    return nullptr;
  }
}
void huge_free(void* q) {
  if (!q) return;
  char* p = static_cast<char*>(q) - kHeader;
  std::size_t bytes;
  std::memcpy(&bytes, p, sizeof bytes);
  free_large(p, bytes + kHeader);
}
void* huge_calloc(std::size_t count, std::size_t size) {
  return huge_malloc(count * size);
}
void* huge_realloc(void* q, std::size_t bytes) {
  void* r = huge_malloc(bytes);
  if (r && q) {
    std::size_t old;
    std::memcpy(&old, static_cast<char*>(q) - kHeader, sizeof old);
    std::memcpy(r, q, std::min(old, bytes));
    huge_free(q);
  }
  return r;
}

// CHOLMOD's workspace and allocator for one benchmark run: the allocator hooks are set before
// cholmod_start and restored after cholmod_finish, so that nothing allocated by one is freed
// by the other.
struct CholmodRun {
  explicit CholmodRun(bool huge) : saved(SuiteSparse_config) {
    if (huge) {
      SuiteSparse_config.malloc_func = huge_malloc;
      SuiteSparse_config.calloc_func = huge_calloc;
      SuiteSparse_config.realloc_func = huge_realloc;
      SuiteSparse_config.free_func = huge_free;
    }
    cholmod_start(&c);
    c.print = 0;
  }
  ~CholmodRun() {
    cholmod_finish(&c);
    SuiteSparse_config = saved;
  }
  SuiteSparse_config_struct saved;
  cholmod_common c;
};

struct FairSystem {
  Eigen::SparseMatrix<double> A;  // lower triangle
  std::vector<int> order;         // AMD, postordered: the permutation both analyses are given
  Eigen::MatrixX3d B;
};

const FairSystem* fair_system(const char* name) {
  static std::map<std::string, std::unique_ptr<FairSystem>> cache;
  auto it = cache.find(name);
  if (it != cache.end()) return it->second.get();
  std::unique_ptr<FairSystem> f;
  if (const LoadedScenario* s = scenario(name)) {
    auto L = cotan_laplacian(s->mesh);
    if (L.is_ok()) {
      std::vector<int> slot(static_cast<std::size_t>(s->mesh.vertex_count()), 0);
      for (int v : s->groups->constrained()) slot[static_cast<std::size_t>(v)] = -1;
      int nu = 0;
      for (int& k : slot)
        if (k == 0) k = nu++;
      std::vector<Eigen::Triplet<double>> t;
      for (int j = 0; j < L->outerSize(); ++j)
        for (Eigen::SparseMatrix<double>::InnerIterator e(*L, j); e; ++e) {
          const int r = slot[static_cast<std::size_t>(e.row())],
                    c = slot[static_cast<std::size_t>(j)];
          if (c >= 0 && r >= c) t.emplace_back(r, c, e.value());
        }
      f = std::make_unique<FairSystem>();
      f->A.resize(nu, nu);
      f->A.setFromTriplets(t.begin(), t.end());
      f->A.makeCompressed();
      f->B = Eigen::MatrixX3d::Random(nu, 3);
      // The order: CHOLMOD's AMD analysis of A, its (postordered) permutation.
      cholmod_common c;
      cholmod_start(&c);
      c.print = 0;
      c.nmethods = 1;
      c.method[0].ordering = CHOLMOD_AMD;
      c.postorder = 1;
      cholmod_sparse a{};
      a.nrow = a.ncol = static_cast<std::size_t>(nu);
      a.nzmax = static_cast<std::size_t>(f->A.nonZeros());
      a.p = f->A.outerIndexPtr();
      a.i = f->A.innerIndexPtr();
      a.x = f->A.valuePtr();
      a.stype = -1;
      a.itype = CHOLMOD_INT;
      a.xtype = CHOLMOD_REAL;
      a.dtype = CHOLMOD_DOUBLE;
      a.sorted = a.packed = 1;
      cholmod_factor* Lf = cholmod_analyze(&a, &c);
      if (Lf) {
        const int* p = static_cast<const int*>(Lf->Perm);
        f->order.assign(p, p + nu);
        cholmod_free_factor(&Lf, &c);
      } else {
        f.reset();
      }
      cholmod_finish(&c);
    }
  }
  return (cache[name] = std::move(f)).get();
}

double relative_residual(const FairSystem& f, const Eigen::MatrixX3d& X) {
  const Eigen::MatrixX3d R = f.A.selfadjointView<Eigen::Lower>() * X - f.B;
  return R.cwiseAbs().maxCoeff() / f.B.cwiseAbs().maxCoeff();
}

constexpr int kSolves = 10;

void BM_CholeskyFairOurs(benchmark::State& state, const char* name, bool relax_like_cholmod,
                         int blas, int threads) {
  const FairSystem* f = fair_system(name);
  if (!f) return state.SkipWithError("shared scenario not available");
  // SparseCholesky sets OpenBLAS to one thread at its first Supernodal factorization (once per
  // process); factorize something small first, then set the threads of this run.
  static const bool blas_once = [] {
    Eigen::SparseMatrix<double> I(2, 2);
    I.setIdentity();
    return SparseCholesky::factorize(I, {CholeskyBackend::Supernodal}).is_ok();
  }();
  (void)blas_once;
  set_library_threads(blas);
  WorkerPool pool(threads);
  double factorize = 0, solve = 0, solve_cpu = 0, residual = 0, nnz = 0;
  int runs = 0;
  Eigen::MatrixX3d X;
  CholeskyOptions options{CholeskyBackend::Supernodal, CholeskyOrdering::Auto, threads};
  options.cholmod_amalgamation = relax_like_cholmod;
  for (auto _ : state) {
    auto L = SparseCholesky::factorize(f->A, options, &f->order);
    if (!L.is_ok()) return state.SkipWithError(L.status().to_string().c_str());
    CholeskyWorkspace ws = L->make_workspace();
    (void)L->solve(f->B, X, ws, threads >= 2 ? &pool : nullptr);
    const auto t0 = Clock::now();
    const double c0 = cpu_ms();
    for (int r = 0; r < kSolves; ++r) (void)L->solve(f->B, X, ws, threads >= 2 ? &pool : nullptr);
    solve_cpu += (cpu_ms() - c0) / kSolves;
    solve += ms_since(t0) / kSolves;
    factorize += L->stats().factorize_ms;
    nnz = static_cast<double>(L->stats().factor_nonzeros);
    residual = relative_residual(*f, X);
    ++runs;
  }
  state.counters["factorize_ms"] = factorize / runs;
  state.counters["solve3_ms"] = solve / runs;
  state.counters["solve3_cpu_ms"] = solve_cpu / runs;
  state.counters["factor_nnz"] = nnz;
  state.counters["residual"] = residual;
  state.counters["rows"] = static_cast<double>(f->A.rows());
}

void BM_CholeskyFairCholmod(benchmark::State& state, const char* name, bool relax_like_ours,
                            bool huge, int blas) {
  const FairSystem* f = fair_system(name);
  if (!f) return state.SkipWithError("shared scenario not available");
  set_library_threads(blas);
  const int n = static_cast<int>(f->A.rows());
  CholmodRun run(huge);
  cholmod_common& c = run.c;
  c.supernodal = CHOLMOD_SUPERNODAL;
  c.final_ll = 1;
  c.nmethods = 1;
  c.method[0].ordering = CHOLMOD_GIVEN;
  c.postorder = 1;
  if (relax_like_ours)
    for (int k = 0; k < 3; ++k) c.nrelax[k] = 0, c.zrelax[k] = 0;
  cholmod_sparse a{};
  a.nrow = a.ncol = static_cast<std::size_t>(n);
  a.nzmax = static_cast<std::size_t>(f->A.nonZeros());
  a.p = const_cast<int*>(f->A.outerIndexPtr());
  a.i = const_cast<int*>(f->A.innerIndexPtr());
  a.x = const_cast<double*>(f->A.valuePtr());
  a.stype = -1;
  a.itype = CHOLMOD_INT;
  a.xtype = CHOLMOD_REAL;
  a.dtype = CHOLMOD_DOUBLE;
  a.sorted = a.packed = 1;
  cholmod_dense b{};
  b.nrow = static_cast<std::size_t>(n);
  b.ncol = 3;
  b.nzmax = static_cast<std::size_t>(n) * 3;
  b.d = static_cast<std::size_t>(n);
  b.x = const_cast<double*>(f->B.data());
  b.xtype = CHOLMOD_REAL;
  b.dtype = CHOLMOD_DOUBLE;
  double factorize = 0, factorize_cpu = 0, solve = 0, solve_cpu = 0, residual = 0, nnz = 0,
         supernodes = 0;
  int runs = 0;
  std::vector<int> order = f->order;
  for (auto _ : state) {
    cholmod_factor* L = cholmod_analyze_p(&a, order.data(), nullptr, 0, &c);
    if (!L || !L->is_super) {
      if (L) cholmod_free_factor(&L, &c);
      return state.SkipWithError("CHOLMOD analysis failed");
    }
    auto t0 = Clock::now();
    double c0 = cpu_ms();
    const int ok = cholmod_factorize(&a, L, &c);
    factorize_cpu += cpu_ms() - c0;
    factorize += ms_since(t0);
    if (!ok || c.status != CHOLMOD_OK) {
      cholmod_free_factor(&L, &c);
      return state.SkipWithError("CHOLMOD factorization failed");
    }
    cholmod_dense *X = nullptr, *Y = nullptr, *E = nullptr;
    (void)cholmod_solve2(CHOLMOD_A, L, &b, nullptr, &X, nullptr, &Y, &E, &c);  // warm-up
    t0 = Clock::now();
    c0 = cpu_ms();
    for (int r = 0; r < kSolves; ++r)
      (void)cholmod_solve2(CHOLMOD_A, L, &b, nullptr, &X, nullptr, &Y, &E, &c);
    solve_cpu += (cpu_ms() - c0) / kSolves;
    solve += ms_since(t0) / kSolves;
    residual = relative_residual(
        *f, Eigen::Map<const Eigen::MatrixX3d>(static_cast<const double*>(X->x), n, 3));
    nnz = static_cast<double>(L->xsize);
    supernodes = static_cast<double>(L->nsuper);
    cholmod_free_dense(&X, &c);
    cholmod_free_dense(&Y, &c);
    cholmod_free_dense(&E, &c);
    cholmod_free_factor(&L, &c);
    ++runs;
  }
  state.counters["factorize_ms"] = factorize / runs;
  state.counters["factorize_cpu_ms"] = factorize_cpu / runs;
  state.counters["solve3_ms"] = solve / runs;
  state.counters["solve3_cpu_ms"] = solve_cpu / runs;
  state.counters["factor_nnz"] = nnz;
  state.counters["supernodes"] = supernodes;
  state.counters["residual"] = residual;
  state.counters["rows"] = static_cast<double>(n);
}

double min_of(const std::vector<double>& v) {
  return *std::min_element(v.begin(), v.end());
}

void register_fair() {
  for (const char* name : {"armadillo-wave", "armadillo-692k-wave"}) {
    const std::string s(name);
    const bool large = s.find("692k") != std::string::npos;
    auto add = [&](const std::string& label, auto* fn, auto... args) {
      benchmark::RegisterBenchmark(("BM_CholeskyFair/" + s + "/" + label).c_str(), fn, name,
                                   args...)
          ->Unit(benchmark::kMillisecond)
          ->Iterations(large ? 1 : 3)
          ->Repetitions(large ? 3 : 5)
          ->ComputeStatistics("min", min_of);
    };
    for (int t : {1, 2}) {
      const std::string bt = "/blas:" + std::to_string(t) + "/threads:" + std::to_string(t);
      for (bool cholmod_relax : {false, true}) {
        const std::string r = cholmod_relax ? "relax:cholmod" : "relax:none";
        add("ours/" + r + "/mem:huge" + bt, BM_CholeskyFairOurs, cholmod_relax, t, t);
        add("cholmod/" + r + "/mem:huge" + bt, BM_CholeskyFairCholmod, !cholmod_relax, true, t);
      }
      add("cholmod/relax:cholmod/mem:malloc" + bt, BM_CholeskyFairCholmod, false, false, t);
    }
    add("ours/relax:none/mem:huge/blas:1/threads:2", BM_CholeskyFairOurs, false, 1, 2);
  }
}

const int registered = (register_fair(), 0);

}  // namespace
}  // namespace deform::bench
