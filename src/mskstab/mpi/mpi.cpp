#include "mskstab/mpi/mpi.hpp"

#include <algorithm>
#include <climits>
#include <cstdint>
#include <cstdlib>
#include <memory>
#include <stdexcept>
#include <string>
#include <utility>

#include <fmt/format.h>
#include <mpi.h>

namespace mskstab::mpi {

using sweep::Group;

namespace {

// Two counters {done, finished} in an MPI window on process 0, which every process adds to with
// MPI_Accumulate and reads with MPI_Get_accumulate (MPI_NO_OP), in a passive-target epoch that lasts
// as long as the count: no process waits for another to add or read. Accumulates of one datatype
// are atomic, so a reading sees each addition whole.
class WindowCount final : public sweep::SharedCount {
 public:
  explicit WindowCount(int rank) {
    const MPI_Aint bytes = rank == 0 ? static_cast<MPI_Aint>(2 * sizeof(std::uint64_t)) : 0;
    MPI_Win_allocate(bytes, sizeof(std::uint64_t), MPI_INFO_NULL, MPI_COMM_WORLD, &base_, &window_);
    if (rank == 0) base_[0] = base_[1] = 0;
    MPI_Barrier(MPI_COMM_WORLD);  // zeroed before anyone adds
    MPI_Win_lock_all(0, window_);
  }
  WindowCount(const WindowCount&) = delete;
  WindowCount& operator=(const WindowCount&) = delete;
  ~WindowCount() override {
    MPI_Win_unlock_all(window_);
    MPI_Win_free(&window_);  // collective: every process has ended its share
  }
  void add(std::uint64_t done, bool finished) override {
    std::uint64_t v[2] = {done, finished ? 1u : 0u};
    MPI_Accumulate(v, 2, MPI_UINT64_T, 0, 0, 2, MPI_UINT64_T, MPI_SUM, window_);
    MPI_Win_flush(0, window_);
  }
  Total total() override {
    std::uint64_t v[2] = {0, 0};
    MPI_Get_accumulate(nullptr, 0, MPI_UINT64_T, v, 2, MPI_UINT64_T, 0, 0, 2, MPI_UINT64_T, MPI_NO_OP, window_);
    MPI_Win_flush(0, window_);
    return {v[0], v[1]};
  }

 private:
  std::uint64_t* base_ = nullptr;
  MPI_Win window_ = MPI_WIN_NULL;
};

// MPI_COMM_WORLD as a sweep group. Collectives run on the thread that initialised MPI (the main
// thread: sweeps started from worker threads run locally, see sweep.cpp).
class WorldGroup final : public Group {
 public:
  WorldGroup() {
    int r = 0, s = 1;
    MPI_Comm_rank(MPI_COMM_WORLD, &r);
    MPI_Comm_size(MPI_COMM_WORLD, &s);
    rank_ = static_cast<std::size_t>(r);
    size_ = static_cast<std::size_t>(s);
    MPI_Comm node = MPI_COMM_NULL;  // the processes that share this node's memory, and so its cores
    MPI_Comm_split_type(MPI_COMM_WORLD, MPI_COMM_TYPE_SHARED, r, MPI_INFO_NULL, &node);
    int local = 1;
    MPI_Comm_size(node, &local);
    MPI_Comm_free(&node);
    local_size_ = static_cast<std::size_t>(std::max(local, 1));
  }
  std::size_t rank() const override { return rank_; }
  std::size_t size() const override { return size_; }
  std::size_t local_size() const override { return local_size_; }
  std::unique_ptr<sweep::SharedCount> shared_count() const override {
    return std::make_unique<WindowCount>(static_cast<int>(rank_));
  }
  std::vector<std::byte> all_gather(std::span<const std::byte> mine) const override {
    if (mine.size() > static_cast<std::size_t>(INT_MAX))
      throw std::runtime_error(
          fmt::format("a sweep's share of {} bytes exceeds MPI's 2 GiB message; use more processes", mine.size()));
    const int n = static_cast<int>(mine.size());
    std::vector<int> sizes(size_), offsets(size_);
    MPI_Allgather(&n, 1, MPI_INT, sizes.data(), 1, MPI_INT, MPI_COMM_WORLD);
    long long total = 0;
    for (int n_r : sizes) total += n_r;
    if (total > INT_MAX) throw std::runtime_error("a sweep's results exceed MPI's 2 GiB message");
    for (std::size_t r = 1; r < size_; ++r) offsets[r] = offsets[r - 1] + sizes[r - 1];  // all <= total
    std::vector<std::byte> all(static_cast<std::size_t>(total));
    MPI_Allgatherv(mine.data(), n, MPI_BYTE, all.data(), sizes.data(), offsets.data(), MPI_BYTE, MPI_COMM_WORLD);
    return all;
  }

 private:
  std::size_t rank_ = 0, size_ = 1, local_size_ = 1;
};

}  // namespace

MpiSession::MpiSession(int& argc, char**& argv) {
  if (!launched_by_mpi()) return;
  int provided = 0;
  MPI_Init_thread(&argc, &argv, MPI_THREAD_FUNNELED, &provided);
  // MPI's default error handler is kept: an MPI error ends the whole job.
  auto world = std::make_unique<WorldGroup>();
  // The launcher's rank and size must be MPI's: a stub MPI linked ahead of the real one (as
  // sequential MUMPS carries) would make every process rank 0 and compute the whole sweep alone.
  for (const auto& [rank_var, size_var] :
       {std::pair{"OMPI_COMM_WORLD_RANK", "OMPI_COMM_WORLD_SIZE"}, std::pair{"PMI_RANK", "PMI_SIZE"}}) {
    const char* r = std::getenv(rank_var);
    const char* n = std::getenv(size_var);
    if (r && n && (std::to_string(world->rank()) != r || std::to_string(world->size()) != n)) {
      fmt::print(stderr,
                 "error: MPI reports rank {} of {}, the launcher {} of {}: the program is linked to a stub "
                 "MPI ahead of Open MPI\n",
                 world->rank(), world->size(), r, n);
      MPI_Abort(MPI_COMM_WORLD, 1);
    }
  }
  world_ = std::move(world);
}

MpiSession::~MpiSession() {
  if (!world_) return;
  world_.reset();
  MPI_Finalize();
}

}  // namespace mskstab::mpi
