// SPDX-License-Identifier: BSD-3-Clause
#include "util/cpu_features.hpp"

#include <cstdio>
#include <cstdlib>
#include <cstring>

namespace spherenet {

namespace {

CpuIsa detected() {
#if defined(__x86_64__) && (defined(__GNUC__) || defined(__clang__))
  if (!(__builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma"))) return CpuIsa::Portable;
  return __builtin_cpu_supports("avx512f") ? CpuIsa::Avx512 : CpuIsa::Avx2;
#else
  return CpuIsa::Portable;
#endif
}

}  // namespace

CpuIsa parse_isa_cap(const char* name) {
  if (name == nullptr || *name == '\0') return CpuIsa::Avx512;
  if (std::strcmp(name, "portable") == 0) return CpuIsa::Portable;
  if (std::strcmp(name, "avx2") == 0) return CpuIsa::Avx2;
  if (std::strcmp(name, "avx512") != 0)
    std::fprintf(stderr, "spherenet: SPHERENET_MAX_CPU_ISA=%s is none of portable, avx2, avx512: ignored\n", name);
  return CpuIsa::Avx512;
}

CpuIsa kernel_isa() {
  static const CpuIsa isa = [] {
    const CpuIsa has = detected(), cap = parse_isa_cap(std::getenv("SPHERENET_MAX_CPU_ISA"));
    return static_cast<int>(cap) < static_cast<int>(has) ? cap : has;
  }();
  return isa;
}

}  // namespace spherenet
