#pragma once
// How a sweep's indices are dealt to the processes of its group, in chunks (sweep/sweep.cpp).
#include <cstddef>
#include <functional>
#include <utility>

#include "mskstab/sweep/sweep.hpp"

namespace mskstab::sweep::internal {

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

}  // namespace mskstab::sweep::internal
