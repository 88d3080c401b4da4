#include "mskstab/mpi/mpi.hpp"

#include <algorithm>
#include <array>
#include <climits>
#include <cstdint>
#include <cstdlib>
#include <deque>
#include <memory>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include <fmt/format.h>
#include <mpi.h>

namespace mskstab::mpi {

using sweep::Group;

namespace {

// The progress of a shared sweep, sent point to point to process 0 on a communicator of its own:
// each process sends its running count {done, finished} (MPI_Isend, about once a second while its
// threads work, and once when its share ends, the last message), and process 0 takes the newest of
// each process's messages as they come (MPI_Iprobe). Messages of one sender arrive in order, so
// once process 0 has each one's last, it has all of them; a process cannot start the next sweep
// before process 0 has (the sweep's all-gathers come after). Point-to-point messages and no
// one-sided window: Open MPI 4.1's osc/ucx, the default on UCX clusters, loses accumulates.
class MessageCount final : public sweep::SharedCount {
 public:
  MessageCount(MPI_Comm comm, int rank, int size) : comm_(comm), rank_(rank), latest_(rank == 0 ? size : 0) {}
  MessageCount(const MessageCount&) = delete;
  MessageCount& operator=(const MessageCount&) = delete;
  ~MessageCount() override {  // every send completes: process 0 received them before the sweep ended
    for (Sent& m : sent_) MPI_Wait(&m.request, MPI_STATUS_IGNORE);
  }
  void add(std::uint64_t done, bool finished) override {
    done_ += done;
    finished_ = finished_ || finished;
    if (rank_ == 0) {
      latest_[0] = {done_, finished_ ? 1u : 0u};
      return;
    }
    while (!sent_.empty()) {  // the sends that completed are dropped
      int complete = 0;
      MPI_Test(&sent_.front().request, &complete, MPI_STATUS_IGNORE);
      if (complete == 0) break;
      sent_.pop_front();
    }
    Sent& m = sent_.emplace_back();
    m.value = {done_, finished_ ? 1u : 0u};
    MPI_Isend(m.value.data(), 2, MPI_UINT64_T, 0, kTag, comm_, &m.request);
  }
  Total total() override {
    if (rank_ != 0) return {done_, finished_ ? 1u : 0u};
    for (;;) {
      int waiting = 0;
      MPI_Status status;
      MPI_Iprobe(MPI_ANY_SOURCE, kTag, comm_, &waiting, &status);
      if (waiting == 0) break;
      std::array<std::uint64_t, 2> v{};
      MPI_Recv(v.data(), 2, MPI_UINT64_T, status.MPI_SOURCE, kTag, comm_, MPI_STATUS_IGNORE);
      latest_[static_cast<std::size_t>(status.MPI_SOURCE)] = v;
    }
    Total t;
    for (const auto& [done, finished] : latest_) t.done += done, t.finished += finished;
    return t;
  }

 private:
  static constexpr int kTag = 1;
  struct Sent {
    std::array<std::uint64_t, 2> value{};  // the send's buffer, alive until it completes
    MPI_Request request = MPI_REQUEST_NULL;
  };
  MPI_Comm comm_;
  int rank_;
  std::uint64_t done_ = 0;
  bool finished_ = false;
  std::deque<Sent> sent_;                             // stable addresses
  std::vector<std::array<std::uint64_t, 2>> latest_;  // process 0: each process's newest {done, finished}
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
    MPI_Comm_dup(MPI_COMM_WORLD, &progress_);  // the progress messages, apart from everything else
  }
  WorldGroup(const WorldGroup&) = delete;
  WorldGroup& operator=(const WorldGroup&) = delete;
  ~WorldGroup() override { MPI_Comm_free(&progress_); }
  std::size_t rank() const override { return rank_; }
  std::size_t size() const override { return size_; }
  std::size_t local_size() const override { return local_size_; }
  std::unique_ptr<sweep::SharedCount> shared_count() const override {
    return std::make_unique<MessageCount>(progress_, static_cast<int>(rank_), static_cast<int>(size_));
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
  MPI_Comm progress_ = MPI_COMM_NULL;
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
