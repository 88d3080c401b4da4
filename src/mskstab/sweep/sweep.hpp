#pragma once
// The sweep engine every map, chart and batch tuner runs on: evaluate f(i) for i in [0, n) on all
// cores, each result written to its own slot, so the table is the same whatever the number of
// threads.
//
// Across processes (MPI ranks, sweep/mpi.hpp): every process runs the same program. `map` deals
// the indices out in chunks, chunk c to process c mod P (neighbouring cells cost alike, so a
// cyclic deal spreads an expensive region over every process), runs this process's chunks on its
// threads, and then every process receives every result (all-gather). The program therefore goes
// on identically everywhere, a refinement or bisection included, and its result does not depend
// on the number of processes or threads; only process 0 writes files. A failure or cancellation on
// any process ends the sweep on every process, with the failing process named.
#include <algorithm>
#include <cstddef>
#include <functional>
#include <span>
#include <stdexcept>
#include <string>
#include <type_traits>
#include <utility>
#include <vector>

namespace mskstab::sweep {

struct SweepOptions {
  static constexpr unsigned kMaxThreads = 1024;
  unsigned threads = 0;   // 0 = all hardware threads, at most kMaxThreads
  std::string label;      // shown with the progress
  bool progress = false;  // report progress on stderr (about every second; process 0 only)
  void validate() const;
};

// The processes that share the sweeps. The default is this process alone.
class Group {
 public:
  virtual ~Group() = default;
  virtual std::size_t rank() const = 0;
  virtual std::size_t size() const = 0;
  // Every process passes its bytes; each receives all of them, concatenated in rank order.
  virtual std::vector<std::byte> all_gather(std::span<const std::byte> mine) const = 0;
};
// A sweep failed in another process (or in this one): thrown on every process of the group, so
// that all of them stop; `origin` is the rank that failed.
class GroupFailure : public std::runtime_error {
 public:
  GroupFailure(std::size_t origin, const std::string& message) : std::runtime_error(message), origin(origin) {}
  std::size_t origin;
};
// The process-wide group (set once, by the program's entry point, before any sweep).
const Group& group();
void set_group(const Group* g);  // null: this process alone
inline bool is_root() { return group().rank() == 0; }

// Before the first shared sweep the processes agree that they run the same thing. Each process
// passes its `identity` (the command, its resolved configuration and the options that change what
// it computes or where it writes); every process returns only when all passed the same text. When
// any process failed before it got here (agree_failed) or the texts differ, every process that
// called agree() throws InputError, with the failing process's message and rank, or with the first
// line where its text and process 0's differ. Only the first call of a process takes part; alone
// (a group of one) it does nothing.
void agree(const std::string& identity);
// For a process that failed before it could agree (bad input, a command-line error): it takes part
// with its message, so that the others stop too instead of waiting for it in a sweep. Returns (the
// caller reports its own error).
void agree_failed(const std::string& message);

// Calls f(i, worker) for every i in [0, n) in this process; `worker` in [0, threads) identifies the
// calling thread, for per-thread workspaces. Exceptions in f are rethrown (the first one);
// cancellation (mskstab/cancel.hpp) is polled between chunks and throws Cancelled.
void for_each(std::size_t n, const std::function<void(std::size_t i, unsigned worker)>& f,
              const SweepOptions& options = {});

unsigned thread_count(const SweepOptions& options);

// The same options with another progress label.
inline SweepOptions labelled(SweepOptions options, std::string label) {
  options.label = std::move(label);
  return options;
}

namespace detail {
// The first line where two identities (a command and its TOML) differ, with the TOML table it is
// in: "in [controller], <a_has> 'delay = 0.3', <b_has> 'delay = 0.2'"; "none" when they are equal.
std::string first_difference(const std::string& a, const std::string& b, const std::string& a_has,
                             const std::string& b_has);
// The chunks of [0, n) that process `rank` of `ranks` evaluates: chunk c = [c k, min(n, (c+1) k))
// for c = rank, rank + ranks, ...
struct Deal {
  std::size_t n = 0, chunk = 1, rank = 0, ranks = 1;
  std::size_t chunks() const { return (n + chunk - 1) / chunk; }
  std::size_t chunks_of(std::size_t r) const { return chunks() > r ? (chunks() - r + ranks - 1) / ranks : 0; }
  // The k-th chunk of process r, as the index range [first, second).
  std::pair<std::size_t, std::size_t> chunk_of(std::size_t r, std::size_t k) const {
    const std::size_t b = (r + k * ranks) * chunk;
    return {b, std::min(n, b + chunk)};
  }
};
Deal deal(std::size_t n, const Group& g);
// Runs f on this process's chunks (on its threads); then, across the group, agrees on success
// (rethrowing a failure of any process on every process) and gathers every process's slots of
// `slots` (n slots of `size` bytes) into every process.
void run_dealt(const Deal& d, const std::function<void(std::size_t i, unsigned worker)>& f, void* slots,
               std::size_t size, const SweepOptions& options);
}  // namespace detail

// Evaluates f at every index into a vector of results, in index order, shared between the
// processes of group(). R is sent between processes as bytes: a plain value (numbers, enums,
// std::optional of them, fixed-size Eigen types), no pointers or containers.
template <class R, class F>
std::vector<R> map(std::size_t n, F&& f, const SweepOptions& options = {}) {
  static_assert(std::is_trivially_destructible_v<R> && std::is_standard_layout_v<R> && !std::is_pointer_v<R>,
                "sweep::map results are sent between processes as bytes");
  std::vector<R> out(n);
  detail::run_dealt(
      detail::deal(n, group()), [&](std::size_t i, unsigned w) { out[i] = f(i, w); }, out.data(), sizeof(R),
      options);
  return out;
}

}  // namespace mskstab::sweep
