#pragma once
// The sweep engine every map, chart and batch tuner runs on: evaluate f(i) for i in [0, n) on all
// cores, each result written to its own slot, so the table is the same whatever the number of
// threads.
//
// Across processes (MPI ranks, mpi/mpi.hpp): every process runs the same program. `map` deals
// the indices out in chunks, chunk c to process c mod P (neighbouring cells cost alike, so a
// cyclic deal spreads an expensive region over every process), runs this process's chunks on its
// threads, and then every process receives every result (all-gather). The program therefore goes
// on identically everywhere, a refinement or bisection included, and its result does not depend
// on the number of processes or threads; only process 0 writes files. A failure or cancellation on
// any process ends the sweep on every process, with the failing process named.
//
// What a sweep shares with the rest of its run (the processes, the checkpoint, the request to
// stop) is its RunContext, passed in its options: the library keeps no process-wide state, so two
// threads may run two analyses with two contexts at once.
#include <algorithm>
#include <cstddef>
#include <functional>
#include <span>
#include <stdexcept>
#include <string>
#include <type_traits>
#include <utility>
#include <vector>

#include "mskstab/stop.hpp"
#include "mskstab/sweep/group.hpp"

namespace mskstab::sweep {

class Checkpoint;  // sweep/checkpoint.hpp

// What the sweeps of one run share, passed to every analysis in its SweepOptions: never global.
struct RunContext {
  StopToken stop;                    // polled between chunks (and by the analyses at their safe points)
  const Group* group = nullptr;      // the processes sharing the sweeps; null: this process alone
  Checkpoint* checkpoint = nullptr;  // records finished chunks and restores them on resume; null: none
  const Group& processes() const { return group ? *group : alone(); }
  // Whether this process writes the run's outputs (process 0 of the group; the others compute the
  // same and write nothing that lasts).
  bool writes() const { return processes().rank() == 0; }
};

struct SweepOptions {
  static constexpr unsigned kMaxThreads = 1024;
  unsigned threads = 0;   // 0 = the cores this process may use (thread_count), at most kMaxThreads
  std::string label;      // shown with the progress
  bool progress = false;  // report progress on stderr (about every second; process 0 only)
  // Where the progress text goes instead of stderr, when set: pieces of lines, "\r"-started updates
  // and "\n"-ended lines (the Python package sends them to sys.stderr, which notebooks show). Called
  // from the sweep's threads.
  std::function<void(const std::string&)> progress_sink;
  RunContext context;
  void validate() const;
};

// Calls f(i, worker) for every i in [0, n) in this process; `worker` in [0, threads) identifies the
// calling thread, for per-thread workspaces. Exceptions in f are rethrown (the first one);
// options.context.stop is polled between chunks and throws Cancelled. The checkpoint and the group
// of the context are not used: for_each runs in this process alone.
void for_each(std::size_t n, const std::function<void(std::size_t i, unsigned worker)>& f,
              const SweepOptions& options = {});

// The threads of a sweep: options.threads, or for 0 the fewer of the cores its affinity mask allows
// (a launcher's binding) and its even share of the node's cores among the group's processes there
// (Group::local_size).
unsigned thread_count(const SweepOptions& options);

// The same options with another progress label.
inline SweepOptions labelled(SweepOptions options, std::string label) {
  options.label = std::move(label);
  return options;
}

// The byte-level form of map: f(i, worker) for every index of this process's share of [0, n) (on its
// threads), then, across the group of options.context, the agreement on success (a failure of any
// process is rethrown on every process) and the gathering of the n slots of `size` bytes at
// `slots` into every process; a checkpoint in the context restores and records finished chunks.
void map_bytes(std::size_t n, const std::function<void(std::size_t i, unsigned worker)>& f, void* slots,
               std::size_t size, const SweepOptions& options);

// Evaluates f at every index into a vector of results, in index order, shared between the
// processes of options.context. R is sent between processes as bytes: a plain value (numbers, enums,
// std::optional of them, fixed-size Eigen types), no pointers or containers.
template <class R, class F>
std::vector<R> map(std::size_t n, F&& f, const SweepOptions& options = {}) {
  static_assert(std::is_trivially_destructible_v<R> && std::is_standard_layout_v<R> && !std::is_pointer_v<R>,
                "sweep::map results are sent between processes as bytes");
  std::vector<R> out(n);
  map_bytes(
      n, [&](std::size_t i, unsigned w) { out[i] = f(i, w); }, out.data(), sizeof(R), options);
  return out;
}

}  // namespace mskstab::sweep
