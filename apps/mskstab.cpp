// mskstab: stability analysis and gain design of a musculoskeletal arm under delayed feedback.
// Thin front end: parse, call the library, write. Bad input -> message on stderr, exit status 2.
#include <atomic>
#include <csignal>
#include <cstdio>
#include <exception>

#include <fmt/format.h>

#include "common.hpp"
#include "mskstab/error.hpp"
#include "mskstab/io/output.hpp"
#include "mskstab/mpi/mpi.hpp"
#include "mskstab/sweep/sweep.hpp"

namespace {

volatile std::sig_atomic_t g_signal = 0;
// The process's stop request, for the signal handler: set while main()'s Process lives. A signal may
// still come after main() returned (during exit, e.g. while a sanitizer checks for leaks), when the
// Process is gone; then the handler finds null and only records the signal.
std::atomic<const mskstab::StopSource*> g_stop{nullptr};
static_assert(std::atomic<const mskstab::StopSource*>::is_always_lock_free);  // async-signal-safe

struct SignalsStop {
  explicit SignalsStop(const mskstab::StopSource& stop) { g_stop.store(&stop); }
  ~SignalsStop() { g_stop.store(nullptr); }
  SignalsStop(const SignalsStop&) = delete;
  SignalsStop& operator=(const SignalsStop&) = delete;
  SignalsStop(SignalsStop&&) = delete;
  SignalsStop& operator=(SignalsStop&&) = delete;
};

// SIGINT, SIGTERM: the computation stops at its next safe point and the staged output is removed.
// A second Ctrl-C ends the process at once; SIGTERM stays graceful however often it comes (timeout(1)
// sends it to the process and to its group, twice within milliseconds).
extern "C" void on_signal(int sig) {
  g_signal = sig;
  if (const mskstab::StopSource* stop = g_stop.load()) stop->request_stop();
  if (sig == SIGINT) std::signal(sig, SIG_DFL);
}

}  // namespace

int main(int argc, char** argv) {
  // Under mpirun every process runs the command; the sweeps are shared and process 0 alone writes
  // the output and the messages (the others' stdout is discarded; their errors, when theirs alone,
  // are printed with their rank).
#if MSKSTAB_WITH_MPI
  const mskstab::mpi::MpiSession mpi(argc, argv);
  mskstab::app::Process process;
  process.group = &mpi.group();
#else
  // Built without MPI (-DMSKSTAB_MPI=OFF): under mpirun every process would run the whole command and
  // write the same output.
  if (mskstab::mpi::launched_by_mpi()) {
    fmt::print(stderr,
               "error: this mskstab was built without MPI (-DMSKSTAB_MPI=OFF); run it without mpirun, or "
               "build it with MPI\n");
    return 2;
  }
  mskstab::app::Process process;
#endif
  const SignalsStop signals_stop(process.stop);  // cleared before `process` is destroyed
  const bool root = process.writes();
  if (!root && !std::freopen("/dev/null", "w", stdout)) return 1;
  std::signal(SIGINT, on_signal);
  std::signal(SIGTERM, on_signal);
  std::signal(SIGXFSZ, SIG_IGN);  // a file-size limit makes the write fail (reported), not the process die
  CLI::App app{"mskstab " + mskstab::io::version() +
               ": stability analysis and gain design of a two-link six-muscle arm under delayed visual feedback "
               "(Matsutani et al.)."};
  app.require_subcommand(1);
  app.set_version_flag("--version", mskstab::io::version());
  mskstab::app::add_inspect(app, process);
  mskstab::app::add_simulate(app, process);
  mskstab::app::add_study(app, process);
  mskstab::app::add_config(app, process);
  mskstab::app::add_mjcf(app, process);
  mskstab::app::add_runs(app, process);
  // Every command, before its work, has the processes of an MPI run agree on what they run
  // (sweep::agree). A process that fails before that point takes part with its message
  // (app::agree_failed, a no-op after the agreement), so that no other waits for it in a sweep.
  const auto agree_failed = [&process](const std::string& message) { mskstab::app::agree_failed(process, message); };
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    if (e.get_exit_code() == 0) {  // --help, --version
      agree_failed("it was given --help or --version, not a run");
      return app.exit(e);
    }
    // One line, like every other refusal: what CLI11 found, and where the usage is.
    const auto used = app.get_subcommands();
    const std::string message =
        fmt::format("{} (see mskstab {}--help)", e.what(), used.empty() ? "" : used.front()->get_name() + " ");
    agree_failed(message);
    if (root) fmt::print(stderr, "error: {}\n", message);
    return 2;
  } catch (const mskstab::Cancelled&) {
    agree_failed(fmt::format("it was interrupted by signal {}", static_cast<int>(g_signal)));
    if (root)
      fmt::print(stderr, "mskstab: interrupted by signal {}; no output was written\n", static_cast<int>(g_signal));
    return 128 + (g_signal ? g_signal : SIGINT);
  } catch (const mskstab::InputError& e) {
    agree_failed(e.what());
    if (root) fmt::print(stderr, "error: {}\n", e.what());  // every process refuses the same input
    return 2;
  } catch (const mskstab::sweep::GroupFailure& e) {
    if (root) fmt::print(stderr, "error: {}; no output was written\n", e.what());
    return 1;
  } catch (const std::exception& e) {
    agree_failed(e.what());
    if (process.group->size() > 1)
      fmt::print(stderr, "error: process {} of {}: {}\n", process.group->rank(), process.group->size(), e.what());
    else
      fmt::print(stderr, "error: {}\n", e.what());
    return 1;
  }
  return 0;
}
