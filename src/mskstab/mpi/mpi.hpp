#pragma once
// MPI for the sweep engine (Open MPI from Debian): the optional target mskstab::mpi, which the
// command line links (configure with -DMSKSTAB_MPI=OFF to build everything else without it). A
// program started by mpirun makes one MpiSession in main(), before anything else: it initialises
// MPI, offers MPI_COMM_WORLD as the group of the run's sweeps (pass group() in the run context,
// sweep::RunContext), and finalises MPI when it goes. Started without mpirun (no launcher in the
// environment) it initialises nothing, and group() is this process alone.
#include <cstddef>
#include <cstdlib>
#include <memory>

#include "mskstab/sweep/group.hpp"

namespace mskstab::mpi {

class MpiSession {
 public:
  MpiSession(int& argc, char**& argv);
  ~MpiSession();
  MpiSession(const MpiSession&) = delete;
  MpiSession& operator=(const MpiSession&) = delete;
  bool active() const { return world_ != nullptr; }  // MPI initialised
  // MPI_COMM_WORLD when active, else this process alone; valid while the session lives.
  const sweep::Group& group() const { return world_ ? *world_ : sweep::alone(); }
  std::size_t rank() const { return group().rank(); }
  std::size_t size() const { return group().size(); }

 private:
  std::unique_ptr<sweep::Group> world_;
};

// True when the environment shows an MPI launcher (mpirun, srun) started this process. Inline: a
// program built without MPI uses it to refuse mpirun.
inline bool launched_by_mpi() {
  for (const char* v : {"OMPI_COMM_WORLD_SIZE", "PMIX_RANK", "PMI_SIZE"})
    if (std::getenv(v)) return true;
  return false;
}

}  // namespace mskstab::mpi
