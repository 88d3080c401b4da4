#include "mskstab/sweep/sweep.hpp"

#include <sched.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <exception>
#include <limits>
#include <memory>
#include <mutex>
#include <optional>
#include <stdexcept>
#include <system_error>
#include <thread>

#include <fmt/format.h>

#include "mskstab/error.hpp"
#include "mskstab/sweep/checkpoint.hpp"
#include "mskstab/sweep/internal/deal.hpp"

namespace mskstab::sweep {

using internal::Deal;

namespace {

// Set in the threads that run a sweep's chunks: a sweep started from inside one runs in this
// process alone (the other processes are not in it, and only the main thread talks to them).
thread_local bool t_in_sweep = false;

struct InSweep {
  bool was = t_in_sweep;
  InSweep() { t_in_sweep = true; }
  ~InSweep() { t_in_sweep = was; }
};

// Called with each chunk [b, e) that this process finished (from the thread that ran it).
using ChunkDone = std::function<void(std::size_t b, std::size_t e)>;

// Progress text to the sweep's sink, or stderr.
void report(const SweepOptions& o, const std::string& text) {
  if (o.progress_sink)
    o.progress_sink(text);
  else
    fmt::print(stderr, "{}", text);
}

// A progress line of a sweep shared between processes: the count over all of them.
void show_total(const SweepOptions& o, const Deal& d, const SharedCount::Total& t,
                std::chrono::steady_clock::time_point start) {
  const double el = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  const double done = static_cast<double>(t.done), n = static_cast<double>(d.n);
  const std::string left = done > 0 ? fmt::format("~{:.1f} s left", el * (n - done) / done) : "time left unknown";
  report(o, fmt::format("\r{}: {}/{} on {} processes ({:.0f} %), {:.1f} s elapsed, {}   ", o.label, t.done, d.n,
                        d.ranks, 100.0 * done / n, el, left));
}

// Runs f on the chunks of d that belong to d.rank, on the threads of o. With `shared` (the count of
// a sweep shared between processes), the calling thread adds this process's count to it about every
// second while the threads work, and process 0 shows the count over all processes (with progress);
// this process's own count is not shown.
void run_chunks(const Deal& d, const std::function<void(std::size_t, unsigned)>& f, const SweepOptions& o,
                const ChunkDone& chunk_done = {}, SharedCount* shared = nullptr) {
  o.validate();
  const std::size_t mine = d.chunks_of(d.rank);
  if (mine == 0) return;
  std::size_t count = 0;  // indices of this process
  for (std::size_t k = 0; k < mine; ++k) {
    const auto [b, e] = d.chunk_of(d.rank, k);
    count += e - b;
  }
  const unsigned threads = static_cast<unsigned>(std::min<std::size_t>(thread_count(o), mine));
  std::atomic<std::size_t> next{0}, done{0};
  std::exception_ptr error;
  std::mutex error_mutex;
  std::atomic<bool> failed{false};
  const auto start = std::chrono::steady_clock::now();
  auto last_report = start;
  std::mutex report_mutex;
  const bool progress = o.progress && o.context.writes() && !shared;
  // Under MPI without a shared count the count is this process's share (process 0 prints); the deal
  // is round robin in chunks, so its fraction is the run's to within a chunk per process.
  const std::string share =
      d.ranks > 1 ? fmt::format(" of process {}'s share of {} on {} processes", d.rank, d.n, d.ranks) : std::string();

  auto work = [&](unsigned worker) {
    const InSweep in_sweep;
    for (;;) {
      if (failed.load(std::memory_order_relaxed)) return;
      const std::size_t k = next.fetch_add(1);
      if (k >= mine) return;
      const auto [b, e] = d.chunk_of(d.rank, k);
      try {
        o.context.stop.throw_if_stopped();
        for (std::size_t i = b; i < e; ++i) f(i, worker);
        if (chunk_done) chunk_done(b, e);
      } catch (...) {
        std::lock_guard<std::mutex> lock(error_mutex);
        if (!error) error = std::current_exception();
        failed = true;
        return;
      }
      const std::size_t dn = done.fetch_add(e - b) + (e - b);
      if (progress) {
        const auto now = std::chrono::steady_clock::now();
        std::unique_lock<std::mutex> lock(report_mutex, std::try_to_lock);
        if (lock.owns_lock() && now - last_report > std::chrono::seconds(1) && dn < count) {
          last_report = now;
          const double el = std::chrono::duration<double>(now - start).count();
          report(o,
                 fmt::format("\r{}: {}/{}{} ({:.0f} %), {:.1f} s elapsed, ~{:.1f} s left   ", o.label, dn, count, share,
                             100.0 * static_cast<double>(dn) / static_cast<double>(count), el,
                             el * static_cast<double>(count - dn) / static_cast<double>(std::max<std::size_t>(dn, 1))));
        }
      }
    }
  };
  if (threads == 1 && !shared) {
    work(0);
  } else {
    std::vector<std::thread> pool;
    unsigned running = threads;  // workers not yet ended, under ended_mutex
    std::mutex ended_mutex;
    std::condition_variable ended;
    try {
      for (unsigned w = 0; w < threads; ++w)
        pool.emplace_back([&, w] {
          work(w);
          const std::lock_guard<std::mutex> lock(ended_mutex);
          if (--running == 0) ended.notify_all();
        });
    } catch (const std::system_error& e) {  // the system refused a thread: stop the others, report it
      failed = true;
      for (auto& t : pool) t.join();
      throw std::runtime_error(
          fmt::format("cannot start {} worker threads ({}); use fewer (--threads)", threads, e.what()));
    }
    if (shared) {  // this (the calling) thread talks to the other processes
      std::size_t sent = 0;
      for (;;) {
        {
          std::unique_lock<std::mutex> lock(ended_mutex);
          if (ended.wait_for(lock, std::chrono::seconds(1), [&] { return running == 0; })) break;
        }
        const std::size_t dn = done.load();
        shared->add(dn - sent, false);
        sent = dn;
        if (o.progress && o.context.writes()) show_total(o, d, shared->total(), start);
      }
      for (auto& t : pool) t.join();
      shared->add(done.load() - sent, false);
    } else {
      for (auto& t : pool) t.join();
    }
  }
  if (error) std::rethrow_exception(error);
  if (progress)
    report(o, fmt::format("\r{}: {}/{}{} done in {:.2f} s{:20}\n", o.label, count, count, share,
                          std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count(), ""));
}

// MSKSTAB_FAIL_RANK = r makes process r fail in every shared sweep (fault injection for tests).
void injected_failure(const Group& g) {
  static const char* v = std::getenv("MSKSTAB_FAIL_RANK");
  if (v && std::to_string(g.rank()) == v)
    throw std::runtime_error(fmt::format("simulated failure (MSKSTAB_FAIL_RANK = {})", v));
}

// How one process's share ended: sent to every process before the results.
enum class Ended : std::int32_t { Ok = 0, Cancelled = 1, InputError = 2, Failed = 3 };
struct Header {
  Ended ended;
  std::uint32_t message_size;
  double busy;  // seconds of work in this process
};

}  // namespace

void SweepOptions::validate() const {
  require(threads <= SweepOptions::kMaxThreads,
          "Invalid option: --threads = {}; it must lie in [0, {}] (0 = all cores).", threads,
          SweepOptions::kMaxThreads);
}

// threads = 0: the cores this process may run on, and at most its share of the node: the cores of
// its affinity mask (a launcher's binding: srun -c, mpirun's core, socket or NUMA binding) and the
// node's cores divided evenly between the group's processes on the node, whichever is fewer, so
// that `mpirun -np 2` on 2 cores runs 2 x 1 threads, not 2 x 2, and processes bound to one socket
// do not each take all of its cores.
unsigned thread_count(const SweepOptions& o) {
  if (o.threads != 0) return o.threads;
  const unsigned hw = std::max(1u, std::thread::hardware_concurrency());
  cpu_set_t set;
  CPU_ZERO(&set);
  const unsigned allowed =
      sched_getaffinity(0, sizeof(set), &set) == 0 ? static_cast<unsigned>(std::max(CPU_COUNT(&set), 1)) : hw;
  const std::size_t local = o.context.group ? std::max<std::size_t>(o.context.group->local_size(), 1) : 1;
  const unsigned share = std::max(1u, static_cast<unsigned>(hw / std::min<std::size_t>(local, hw)));
  return std::min(allowed, share);
}

// The chunks of a sweep in this process alone: about 256 per thread, so that the last chunk, which
// one thread may finish while the others wait, is short (docs/performance.md, "Design choices").
Deal local_deal(std::size_t n, const SweepOptions& o) {
  return {n, std::max<std::size_t>(1, n / (thread_count(o) * 256)), 0, 1};
}

void for_each(std::size_t n, const std::function<void(std::size_t, unsigned)>& f, const SweepOptions& o) {
  run_chunks(local_deal(n, o), f, o);
}

namespace internal {

Deal deal(std::size_t n, const Group& g) {
  if (t_in_sweep || g.size() == 1) return {n, std::max<std::size_t>(1, n), 0, 1};  // for_each chunks it for threads
  return {n, std::max<std::size_t>(1, n / (g.size() * 64)), g.rank(), g.size()};
}

void run_dealt(const Deal& shared, const std::function<void(std::size_t, unsigned)>& f, void* slots, std::size_t size,
               const SweepOptions& o) {
  // A sweep of the run (not one nested in a cell) is checkpointed: its restored results are not
  // computed again, and its finished chunks are recorded.
  Checkpoint* const cp = t_in_sweep ? nullptr : o.context.checkpoint;
  if (shared.ranks == 1 && !cp) {
    for_each(shared.n, f, o);
    return;
  }
  const Deal dealt = shared.ranks == 1 ? local_deal(shared.n, o) : shared;
  auto* bytes = static_cast<std::byte*>(slots);
  std::vector<char> done;  // restored from the checkpoint
  const std::size_t sweep_id = cp ? cp->begin_sweep(dealt.n, size, bytes, done) : 0;
  const auto todo = [&](std::size_t i, unsigned w) {
    if (done.empty() || !done[i]) f(i, w);
  };
  ChunkDone chunk_done;
  if (cp)
    chunk_done = [&](std::size_t b, std::size_t e) {
      if (std::find(done.begin() + std::ptrdiff_t(b), done.begin() + std::ptrdiff_t(e), 0) !=
          done.begin() + std::ptrdiff_t(e))
        cp->completed(sweep_id, dealt.n, size, b, e, bytes);
    };
  // A sweep that fails or is cancelled keeps its finished chunks.
  const auto keep_finished = [&] {
    if (cp) cp->write_pending();
  };
  if (dealt.ranks == 1) {
    try {
      run_chunks(dealt, todo, o, chunk_done);
    } catch (...) {
      keep_finished();
      throw;
    }
    return;
  }
  const Group& g = o.context.processes();
  // This process's share; a failure here is told to the others instead of leaving them waiting.
  Header h{Ended::Ok, 0, 0};
  std::string message;
  const auto start = std::chrono::steady_clock::now();
  // The count over every process: process 0 shows it with progress, and waits for every process's
  // last message in any case (so that no message of this sweep is left for the next).
  const std::unique_ptr<SharedCount> count = g.shared_count();
  try {
    injected_failure(g);
    run_chunks(dealt, todo, o, chunk_done, count.get());
  } catch (const Cancelled&) { h.ended = Ended::Cancelled; } catch (const InputError& e) {
    h.ended = Ended::InputError;
    message = e.what();
  } catch (const std::exception& e) {
    h.ended = Ended::Failed;
    message = e.what();
  }
  h.busy = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  if (count) {
    count->add(0, true);  // this process's share has ended, however it ended
    // Process 0 takes the count until every process has ended its share, and shows it.
    for (auto last = start; o.context.writes();) {
      const SharedCount::Total t = count->total();
      if (t.finished >= g.size()) {
        if (o.progress)
          report(o, fmt::format("\r{}: {}/{} on {} processes in {:.2f} s{:30}\n", o.label, t.done, dealt.n, g.size(),
                                std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count(), ""));
        break;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(2));
      if (o.progress && std::chrono::steady_clock::now() - last >= std::chrono::seconds(1)) {
        last = std::chrono::steady_clock::now();
        show_total(o, dealt, t, start);
      }
    }
  }
  h.message_size = static_cast<std::uint32_t>(message.size());
  std::vector<std::byte> status(sizeof(Header) + message.size());
  std::memcpy(status.data(), &h, sizeof(Header));
  std::memcpy(status.data() + sizeof(Header), message.data(), message.size());
  const std::vector<std::byte> all = g.all_gather(status);

  // Every process reads the same statuses and ends the same way.
  double busy_sum = 0, busy_max = 0, busy_min = std::numeric_limits<double>::infinity();
  std::size_t at = 0;
  std::optional<std::pair<std::size_t, Header>> first_failure;
  std::string failure_message;
  bool cancelled = false;
  for (std::size_t r = 0; r < g.size(); ++r) {
    Header hr;
    std::memcpy(&hr, all.data() + at, sizeof(Header));
    const std::string m(reinterpret_cast<const char*>(all.data() + at + sizeof(Header)), hr.message_size);
    at += sizeof(Header) + hr.message_size;
    busy_sum += hr.busy;
    busy_max = std::max(busy_max, hr.busy);
    busy_min = std::min(busy_min, hr.busy);
    cancelled = cancelled || hr.ended == Ended::Cancelled;
    if (hr.ended != Ended::Ok && hr.ended != Ended::Cancelled && !first_failure) {
      first_failure = {r, hr};
      failure_message = m;
    }
  }
  if (first_failure || cancelled) keep_finished();
  if (first_failure) {
    if (first_failure->second.ended == Ended::InputError) throw InputError(failure_message);
    throw GroupFailure(first_failure->first,
                       fmt::format("process {} of {} failed: {}", first_failure->first, g.size(), failure_message));
  }
  if (cancelled) throw Cancelled();

  // The results: each process's chunks, in its order, from every process to every process.
  std::vector<std::byte> mine;
  for (std::size_t k = 0; k < dealt.chunks_of(dealt.rank); ++k) {
    const auto [b, e] = dealt.chunk_of(dealt.rank, k);
    mine.insert(mine.end(), bytes + b * size, bytes + e * size);
  }
  const std::vector<std::byte> results = g.all_gather(mine);
  at = 0;
  for (std::size_t r = 0; r < g.size(); ++r)
    for (std::size_t k = 0; k < dealt.chunks_of(r); ++k) {
      const auto [b, e] = dealt.chunk_of(r, k);
      if (r != dealt.rank) std::memcpy(bytes + b * size, results.data() + at, (e - b) * size);
      at += (e - b) * size;
    }
  if (o.progress && o.context.writes() && busy_max > 0)
    report(o, fmt::format("{}: {} processes, work {:.2f} s to {:.2f} s each, parallel efficiency {:.0f} %\n", o.label,
                          g.size(), busy_min, busy_max, 100.0 * busy_sum / (double(g.size()) * busy_max)));
}

}  // namespace internal

void map_bytes(std::size_t n, const std::function<void(std::size_t, unsigned)>& f, void* slots, std::size_t size,
               const SweepOptions& options) {
  internal::run_dealt(internal::deal(n, options.context.processes()), f, slots, size, options);
}

}  // namespace mskstab::sweep
