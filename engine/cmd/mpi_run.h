// The MPI scale-out of `imrobust run` (built with -DIMROBUST_MPI=ON only).
#pragma once

#include <atomic>

#include "engine/cmd/commands.h"

namespace imr::engine {

// MPI_Init_thread (funneled) and the world's rank and size; 0 on success.
int mpi_init(int* argc, char*** argv, int* rank, int* size);
void mpi_finalize();

// Every rank calls it; rank 0 checks, records and writes; all return its status.
int mpi_run_command(const RunArgs& a, const std::atomic<bool>* stop, int rank, int size);

}  // namespace imr::engine
