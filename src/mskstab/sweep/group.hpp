#pragma once
// The processes that share a run's sweeps, and their agreement on what they run. The library knows
// a group only through this interface: MPI's (mskstab/mpi/mpi.hpp, the optional mskstab::mpi
// target) is one implementation, this process alone the default.
#include <cstddef>
#include <cstdint>
#include <memory>
#include <span>
#include <stdexcept>
#include <string>
#include <vector>

namespace mskstab::sweep {

// A count that every process of a group adds to and process 0 reads: the progress of a shared
// sweep over all its processes. Every process makes one in each shared sweep (not a collective: no
// process waits for another to make it) and calls it on the thread that made it; each adds
// finished = true once, last, and process 0's total() counts them.
class SharedCount {
 public:
  virtual ~SharedCount() = default;
  // Adds `done` items to the count; `finished`: this process has ended its share (once).
  virtual void add(std::uint64_t done, bool finished) = 0;
  struct Total {
    std::uint64_t done = 0;      // items, over the processes
    std::uint64_t finished = 0;  // processes that have ended their share
  };
  // On process 0, what every process has added so far (on another, its own count).
  virtual Total total() = 0;
};

// The processes that share the sweeps (an MPI communicator, mskstab/mpi/mpi.hpp). The default is
// this process alone.
class Group {
 public:
  virtual ~Group() = default;
  virtual std::size_t rank() const = 0;
  virtual std::size_t size() const = 0;
  // The processes of the group on this process's node, which share its cores (1 alone).
  virtual std::size_t local_size() const { return 1; }
  // Every process passes its bytes; each receives all of them, concatenated in rank order.
  virtual std::vector<std::byte> all_gather(std::span<const std::byte> mine) const = 0;
  // A count over the group's processes, made by every process in each shared sweep; null when the
  // group has none, and each process then shows its own share.
  virtual std::unique_ptr<SharedCount> shared_count() const { return nullptr; }
};
// A sweep failed in another process (or in this one): thrown on every process of the group, so
// that all of them stop; `origin` is the rank that failed.
class GroupFailure : public std::runtime_error {
 public:
  GroupFailure(std::size_t origin, const std::string& message) : std::runtime_error(message), origin(origin) {}
  std::size_t origin;
};
// This process alone.
const Group& alone();

// Before the first shared sweep the processes agree that they run the same thing. Each process
// passes its `identity` (the command, its resolved configuration and the options that change what
// it computes or where it writes); every process returns only when all passed the same text. When
// any process failed before it got here (agree_failed) or the texts differ, every process that
// called agree() throws InputError, with the failing process's message and rank, or with the first
// line where its text and process 0's differ. Every process calls one of the two once, before its
// first shared sweep; alone (a group of one) they do nothing.
void agree(const Group& group, const std::string& identity);
// For a process that failed before it could agree (bad input, a command-line error): it takes part
// with its message, so that the others stop too instead of waiting for it in a sweep. Returns (the
// caller reports its own error).
void agree_failed(const Group& group, const std::string& message);

}  // namespace mskstab::sweep
