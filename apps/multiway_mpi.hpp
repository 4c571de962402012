// SPDX-License-Identifier: BSD-3-Clause
#pragma once
// The little of MPI spherenet_multiway needs: who am I, and everyone's bytes to everyone. Without MPI in
// the build, or when not started by mpirun, the run is one process of one.
#include <string>
#include <vector>

namespace spherenet::mpi {

struct World {
  int rank = 0;
  int size = 1;
};

/// Joins the MPI job when mpirun (or srun) started this process; otherwise stays a process of one, so a
/// plain run never pays for, or depends on, MPI's start-up.
World join(int& argc, char**& argv);
/// Leaves the job (once, at the end of main); nothing when join() did not join. A rank that failed
/// (exit_code != 0) aborts the whole job, so that the others do not wait for it in an exchange.
void leave(int exit_code);
/// Every rank's `mine`, indexed by rank, on every rank.
std::vector<std::string> all_gather(const std::string& mine);

}  // namespace spherenet::mpi
