// SPDX-License-Identifier: BSD-3-Clause
#include <spherenet/util/threads.hpp>

#include <omp.h>

namespace spherenet {

int resolve_threads(int requested) {
  if (requested > 0) return requested;
  const int omp = omp_get_max_threads();
  return omp > 0 ? omp : 1;
}

}  // namespace spherenet
