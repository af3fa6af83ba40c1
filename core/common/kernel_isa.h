// Which instruction set the hot numeric kernels use (the ARAP local step and right-hand side,
// the triangular solves). Each such kernel is compiled twice, for the baseline x86-64 of Debian
// packages (SSE2) and for AVX2 + FMA (x86-64-v3, most x86 CPUs since 2013-2015), and picked at
// run time, so one binary runs everywhere and uses the wider units where they exist. The two
// give the same results up to rounding (FMA contracts a*b+c); within one process the choice is
// fixed, so results stay reproducible and independent of the thread count.
#pragma once

namespace deform {

enum class KernelIsa { Generic, Avx2Fma };

/// The instruction set in use: Avx2Fma when the CPU has AVX2 and FMA (and the build is for
/// x86-64 with GCC or Clang) unless the environment variable DEFORM_KERNELS=generic says
/// otherwise; read once per process.
KernelIsa kernel_isa();

/// "generic" / "avx2+fma".
const char* kernel_isa_name(KernelIsa isa);

/// Overrides the choice (tests and benchmarks compare the two). Not thread-safe against
/// concurrent solves; set it before starting them. Avx2Fma on a CPU without it is ignored.
void set_kernel_isa(KernelIsa isa);

}  // namespace deform

// Marks a function as compiled for AVX2 + FMA (a no-op where that target does not exist).
#if (defined(__x86_64__) || defined(__i386__)) && (defined(__GNUC__) || defined(__clang__))
#define DEFORM_HAVE_AVX2_KERNELS 1
#define DEFORM_TARGET_AVX2 __attribute__((target("avx2,fma")))
#else
#define DEFORM_HAVE_AVX2_KERNELS 0
#define DEFORM_TARGET_AVX2
#endif

// For the bodies shared by a kernel's variants: inlined into each, compiled for its target.
#define DEFORM_ALWAYS_INLINE [[gnu::always_inline]] inline
