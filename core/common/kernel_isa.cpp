#include "common/kernel_isa.h"

#include <atomic>
#include <cstdlib>
#include <cstring>

namespace deform {
namespace {

bool cpu_has_avx2_fma() {
#if DEFORM_HAVE_AVX2_KERNELS
  __builtin_cpu_init();
  return __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma");
#else
  return false;
#endif
}

KernelIsa detect() {
  const char* env = std::getenv("DEFORM_KERNELS");
  if (env && std::strcmp(env, "generic") == 0) return KernelIsa::Generic;
  return cpu_has_avx2_fma() ? KernelIsa::Avx2Fma : KernelIsa::Generic;
}

std::atomic<int>& current() {
  static std::atomic<int> isa{static_cast<int>(detect())};
  return isa;
}

}  // namespace

KernelIsa kernel_isa() {
  return static_cast<KernelIsa>(current().load(std::memory_order_relaxed));
}

const char* kernel_isa_name(KernelIsa isa) {
  return isa == KernelIsa::Avx2Fma ? "avx2+fma" : "generic";
}

void set_kernel_isa(KernelIsa isa) {
  if (isa == KernelIsa::Avx2Fma && !cpu_has_avx2_fma()) return;
  current().store(static_cast<int>(isa), std::memory_order_relaxed);
}

}  // namespace deform
