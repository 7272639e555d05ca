// The MPI process group of the commands that spread study points over
// ranks (`demcal sensitivity`, `demcal spout --protocol holds`).
// MPI_Init / MPI_Finalize live here, in the apps: the libraries see only
// rank, size and a barrier (calib::StudyComm). Without an MPI launcher the
// study runs serially and MPI is not touched.
#pragma once

#include <cstdlib>

#include "demcal/calib/sensitivity.hpp"

#ifdef DEMCAL_HAVE_MPI
#include <mpi.h>
#endif

namespace demcal::app {

// True when this process was started by an MPI launcher (Open MPI, MPICH /
// PMI, PMIx).
inline bool LaunchedByMpirun() {
  for (const char* v : {"OMPI_COMM_WORLD_SIZE", "PMI_SIZE", "PMIX_RANK", "PMI_RANK"})
    if (std::getenv(v)) return true;
  return false;
}

class ProcessGroup {
 public:
  ProcessGroup() {
#ifdef DEMCAL_HAVE_MPI
    if (LaunchedByMpirun()) {
      int initialised = 0;
      MPI_Initialized(&initialised);
      if (!initialised) {
        MPI_Init(nullptr, nullptr);
        owns_ = true;
      }
      MPI_Comm_rank(MPI_COMM_WORLD, &comm_.rank);
      MPI_Comm_size(MPI_COMM_WORLD, &comm_.size);
      comm_.barrier = [] { MPI_Barrier(MPI_COMM_WORLD); };
      mpi_ = true;
    }
#endif
  }
  ~ProcessGroup() {
#ifdef DEMCAL_HAVE_MPI
    if (owns_) MPI_Finalize();
#endif
  }
  ProcessGroup(const ProcessGroup&) = delete;
  ProcessGroup& operator=(const ProcessGroup&) = delete;
  const calib::StudyComm& comm() const { return comm_; }
  bool mpi() const { return mpi_; }
  // A failure on one rank of several: the others would wait at a barrier.
  [[noreturn]] void Abort(int code) {
#ifdef DEMCAL_HAVE_MPI
    if (mpi_) MPI_Abort(MPI_COMM_WORLD, code);
#endif
    std::exit(code);
  }
  void Barrier() const {
    if (comm_.size > 1 && comm_.barrier) comm_.barrier();
  }

 private:
  calib::StudyComm comm_;
  bool owns_ = false;
  bool mpi_ = false;
};

}  // namespace demcal::app
