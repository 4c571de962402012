// SPDX-License-Identifier: BSD-3-Clause
#pragma once
// The instruction sets the SIMD kernels are chosen by, in one place: what the CPU has, capped by the
// environment variable SPHERENET_MAX_CPU_ISA (portable | avx2 | avx512), so that a benchmark can time the
// narrower paths, and their tests run, on a wider CPU. Every path gives the same outputs.
namespace spherenet {

enum class CpuIsa { Portable = 0, Avx2 = 1, Avx512 = 2 };

/// Avx2: AVX2 + FMA; Avx512: those and AVX-512F. Read once per process.
CpuIsa kernel_isa();

/// The cap SPHERENET_MAX_CPU_ISA names (null or unknown: none, Avx512).
CpuIsa parse_isa_cap(const char* name);

}  // namespace spherenet
