#pragma once
// The sweep engine every map, chart and batch tuner runs on: evaluate f(i) for i in [0, n) on all
// cores, each result written to its own slot, so the table is the same whatever the number of
// threads. Work is split into a share per process (`rank` of `ranks`), so that the same sweep can
// be spread over machines (an MPI executor would run its share and gather the tables at rank 0);
// in one process rank = 0, ranks = 1 and the share is everything.
#include <cstddef>
#include <functional>
#include <string>
#include <vector>

namespace mskstab::sweep {

struct SweepOptions {
  static constexpr unsigned kMaxThreads = 1024;
  unsigned threads = 0;             // 0 = all hardware threads, at most kMaxThreads
  std::size_t rank = 0, ranks = 1;  // this process's share of the index range
  std::string label;                // shown with the progress
  bool progress = false;            // report progress on stderr (about every second)
  void validate() const;
};

// The half-open index range [begin, end) of `rank` among `ranks` (contiguous, balanced).
struct Share {
  std::size_t begin, end;
};
Share share(std::size_t n, std::size_t rank, std::size_t ranks);

// Calls f(i, worker) for every i of this process's share; `worker` in [0, threads) identifies the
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

// Evaluates f at every index into a vector of results, in index order.
template <class R, class F>
std::vector<R> map(std::size_t n, F&& f, const SweepOptions& options = {}) {
  std::vector<R> out(n);
  for_each(
      n, [&](std::size_t i, unsigned w) { out[i] = f(i, w); }, options);
  return out;
}

}  // namespace mskstab::sweep
