#include "mskstab/sweep/sweep.hpp"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <exception>
#include <mutex>
#include <stdexcept>
#include <system_error>
#include <thread>

#include <fmt/format.h>

#include "mskstab/cancel.hpp"
#include "mskstab/error.hpp"

namespace mskstab::sweep {

void SweepOptions::validate() const {
  require(ranks >= 1 && rank < ranks, "Invalid sweep: rank = {} of ranks = {}; it must satisfy 0 <= rank < ranks.",
          rank, ranks);
  require(threads <= SweepOptions::kMaxThreads, "Invalid option: --threads = {}; it must lie in [0, {}] (0 = all cores).", threads,
          SweepOptions::kMaxThreads);
}

Share share(std::size_t n, std::size_t rank, std::size_t ranks) { return {n * rank / ranks, n * (rank + 1) / ranks}; }

unsigned thread_count(const SweepOptions& o) {
  const unsigned hw = std::max(1u, std::thread::hardware_concurrency());
  return o.threads == 0 ? hw : o.threads;
}

void for_each(std::size_t n, const std::function<void(std::size_t, unsigned)>& f, const SweepOptions& o) {
  o.validate();
  const Share s = share(n, o.rank, o.ranks);
  const std::size_t count = s.end - s.begin;
  if (count == 0) return;
  const unsigned threads = static_cast<unsigned>(std::min<std::size_t>(thread_count(o), count));
  const std::size_t chunk = std::max<std::size_t>(1, count / (threads * 16));
  std::atomic<std::size_t> next{s.begin}, done{0};
  std::exception_ptr error;
  std::mutex error_mutex;
  std::atomic<bool> failed{false};
  const auto start = std::chrono::steady_clock::now();
  auto last_report = start;
  std::mutex report_mutex;

  auto work = [&](unsigned worker) {
    for (;;) {
      if (failed.load(std::memory_order_relaxed)) return;
      const std::size_t b = next.fetch_add(chunk);
      if (b >= s.end) return;
      const std::size_t e = std::min(s.end, b + chunk);
      try {
        throw_if_cancelled();
        for (std::size_t i = b; i < e; ++i) f(i, worker);
      } catch (...) {
        std::lock_guard<std::mutex> lock(error_mutex);
        if (!error) error = std::current_exception();
        failed = true;
        return;
      }
      const std::size_t d = done.fetch_add(e - b) + (e - b);
      if (o.progress) {
        const auto now = std::chrono::steady_clock::now();
        std::unique_lock<std::mutex> lock(report_mutex, std::try_to_lock);
        if (lock.owns_lock() && now - last_report > std::chrono::seconds(1) && d < count) {
          last_report = now;
          const double el = std::chrono::duration<double>(now - start).count();
          fmt::print(stderr, "\r{}: {}/{} ({:.0f} %), {:.1f} s elapsed, ~{:.1f} s left   ", o.label, d, count,
                     100.0 * static_cast<double>(d) / static_cast<double>(count), el,
                     el * static_cast<double>(count - d) / static_cast<double>(std::max<std::size_t>(d, 1)));
        }
      }
    }
  };
  if (threads == 1) {
    work(0);
  } else {
    std::vector<std::thread> pool;
    try {
      for (unsigned w = 0; w < threads; ++w) pool.emplace_back(work, w);
    } catch (const std::system_error& e) {  // the system refused a thread: stop the others, report it
      failed = true;
      for (auto& t : pool) t.join();
      throw std::runtime_error(fmt::format("cannot start {} worker threads ({}); use fewer (--threads)", threads, e.what()));
    }
    for (auto& t : pool) t.join();
  }
  if (error) std::rethrow_exception(error);
  if (o.progress)
    fmt::print(stderr, "\r{}: {}/{} done in {:.2f} s{:20}\n", o.label, count, count,
               std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count(), "");
}

}  // namespace mskstab::sweep
