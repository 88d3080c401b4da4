#pragma once
// Cooperative cancellation: one process-wide flag that a signal handler (SIGINT, SIGTERM) or a
// binding (Python's Ctrl-C) sets, and that long computations poll at safe points: between sweep
// chunks, tuner evaluations, root-search attempts and delay intervals, and every few thousand
// simulation steps. A poll that sees the flag throws Cancelled, so that the work unwinds and no
// half-done result is kept (the commands' output directories are only committed whole).
#include <stdexcept>

namespace mskstab {

class Cancelled : public std::runtime_error {
 public:
  Cancelled() : std::runtime_error("cancelled") {}
};

void request_cancel() noexcept;  // async-signal-safe
void reset_cancel() noexcept;
bool cancel_requested() noexcept;
// Throws Cancelled when cancellation was requested.
inline void throw_if_cancelled() {
  if (cancel_requested()) throw Cancelled();
}

}  // namespace mskstab
