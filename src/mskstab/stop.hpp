#pragma once
// Cooperative cancellation, passed and never global. Whoever may ask a computation to stop (the
// command line's SIGINT/SIGTERM handler, a Python call's Ctrl-C) owns a StopSource; the computation
// receives its StopToken, in the run context of its options (sweep::SweepOptions::context), and
// polls it at safe points: between sweep chunks, tuner evaluations, root-search attempts and delay
// intervals, and every few thousand simulation steps. A poll that sees the request throws
// Cancelled, so that the work unwinds and no half-done result is kept (outputs are committed whole).
//
// Two computations with two sources stop independently: a Ctrl-C in one Python thread stops the
// call it interrupts and no other.
#include <atomic>
#include <memory>
#include <stdexcept>

namespace mskstab {

class Cancelled : public std::runtime_error {
 public:
  Cancelled() : std::runtime_error("cancelled") {}
};

class StopToken {
 public:
  StopToken() = default;  // never asked to stop
  bool stop_requested() const noexcept { return flag_ && flag_->load(std::memory_order_relaxed); }
  // Throws Cancelled when a stop was requested.
  void throw_if_stopped() const {
    if (stop_requested()) throw Cancelled();
  }

 private:
  friend class StopSource;
  explicit StopToken(std::shared_ptr<const std::atomic<bool>> flag) : flag_(std::move(flag)) {}
  std::shared_ptr<const std::atomic<bool>> flag_;
};

class StopSource {
 public:
  StopSource() : flag_(std::make_shared<std::atomic<bool>>(false)) {}
  // Async-signal-safe (a lock-free store), so a signal handler may call it.
  void request_stop() const noexcept { flag_->store(true, std::memory_order_relaxed); }
  bool stop_requested() const noexcept { return flag_->load(std::memory_order_relaxed); }
  StopToken token() const { return StopToken(flag_); }

 private:
  static_assert(std::atomic<bool>::is_always_lock_free);
  std::shared_ptr<std::atomic<bool>> flag_;
};

}  // namespace mskstab
