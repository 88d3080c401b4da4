#include "mskstab/cancel.hpp"

#include <atomic>

namespace mskstab {

namespace {
std::atomic<bool> g_cancel{false};  // lock-free on every platform we build for
static_assert(std::atomic<bool>::is_always_lock_free);
}  // namespace

void request_cancel() noexcept { g_cancel.store(true, std::memory_order_relaxed); }
void reset_cancel() noexcept { g_cancel.store(false, std::memory_order_relaxed); }
bool cancel_requested() noexcept { return g_cancel.load(std::memory_order_relaxed); }

}  // namespace mskstab
