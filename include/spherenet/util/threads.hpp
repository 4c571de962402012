// SPDX-License-Identifier: BSD-3-Clause
#pragma once
// The one "how many threads" rule, shared by the OpenMP loops and libtorch.

namespace spherenet {

/// `requested` if positive; otherwise the OpenMP default (OMP_NUM_THREADS if set, else all cores), so
/// the network and the OpenMP stages follow the same environment.
int resolve_threads(int requested);

}  // namespace spherenet
