// SPDX-License-Identifier: BSD-3-Clause
#include "multiway_mpi.hpp"

#include <cstdlib>
#include <stdexcept>

#ifdef SPHERENET_WITH_MPI
// The C API only: the deprecated C++ bindings would need libmpi_cxx.
#define OMPI_SKIP_MPICXX 1
#define MPICH_SKIP_MPICXX 1
#include <mpi.h>
#endif

namespace spherenet::mpi {
namespace {
bool joined = false;

// The variables the launchers set for their processes (Open MPI's mpirun, PMIx, Slurm's srun with PMI).
bool started_by_launcher() {
  for (const char* name : {"OMPI_COMM_WORLD_SIZE", "PMIX_RANK", "PMI_SIZE"})
    if (std::getenv(name)) return true;
  return false;
}
}  // namespace

#ifdef SPHERENET_WITH_MPI
World join(int& argc, char**& argv) {
  World w;
  if (!started_by_launcher()) return w;
  MPI_Init(&argc, &argv);
  joined = true;
  MPI_Comm_rank(MPI_COMM_WORLD, &w.rank);
  MPI_Comm_size(MPI_COMM_WORLD, &w.size);
  return w;
}

void leave(int exit_code) {
  if (!joined) return;
  joined = false;
  if (exit_code != 0) MPI_Abort(MPI_COMM_WORLD, exit_code);
  MPI_Finalize();
}

std::vector<std::string> all_gather(const std::string& mine) {
  if (!joined) return {mine};
  int size = 1;
  MPI_Comm_size(MPI_COMM_WORLD, &size);
  if (mine.size() > static_cast<std::size_t>(1) << 30) throw std::runtime_error("MPI exchange over 1 GiB per rank");
  const int count = static_cast<int>(mine.size());
  std::vector<int> counts(size), starts(size);
  MPI_Allgather(&count, 1, MPI_INT, counts.data(), 1, MPI_INT, MPI_COMM_WORLD);
  long long total = 0;
  for (int r = 0; r < size; ++r) {
    starts[r] = static_cast<int>(total);
    total += counts[r];
  }
  if (total > 0x7fffffffLL) throw std::runtime_error("MPI exchange over 2 GiB in all");
  std::string all(static_cast<std::size_t>(total), '\0');
  MPI_Allgatherv(mine.data(), count, MPI_CHAR, all.data(), counts.data(), starts.data(), MPI_CHAR, MPI_COMM_WORLD);
  std::vector<std::string> out(size);
  for (int r = 0; r < size; ++r) out[r] = all.substr(starts[r], counts[r]);
  return out;
}
#else
World join(int&, char**&) {
  if (started_by_launcher())
    throw std::runtime_error("started by an MPI launcher, but this build has no MPI (SPHERENET_WITH_MPI=OFF)");
  return {};
}
void leave(int) {}
std::vector<std::string> all_gather(const std::string& mine) { return {mine}; }
#endif

}  // namespace spherenet::mpi
