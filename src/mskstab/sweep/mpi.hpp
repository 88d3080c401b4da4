#pragma once
// MPI for the sweep engine (Open MPI from Debian). A program started by mpirun makes one
// MpiSession in main(), before anything else: it initialises MPI, makes MPI_COMM_WORLD the
// processes of every sweep (sweep::set_group), and finalises MPI when it goes. Started without
// mpirun (no launcher in the environment) it does nothing, and the program runs in one process.
#include <cstddef>

namespace mskstab::sweep {

class MpiSession {
 public:
  MpiSession(int& argc, char**& argv);
  ~MpiSession();
  MpiSession(const MpiSession&) = delete;
  MpiSession& operator=(const MpiSession&) = delete;
  bool active() const { return active_; }  // MPI initialised, and the group set
  std::size_t rank() const;
  std::size_t size() const;

 private:
  bool active_ = false;
};

// True when the environment shows an MPI launcher (mpirun, srun) started this process.
bool launched_by_mpi();

}  // namespace mskstab::sweep
