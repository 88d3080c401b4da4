// mskstab: stability analysis and gain design of a musculoskeletal arm under delayed feedback.
// Thin front end: parse, call the library, write. Bad input -> message on stderr, exit status 2.
#include <csignal>
#include <cstdio>
#include <exception>

#include <fmt/format.h>

#include "common.hpp"
#include "mskstab/cancel.hpp"
#include "mskstab/error.hpp"
#include "mskstab/io/output.hpp"
#include "mskstab/sweep/mpi.hpp"
#include "mskstab/sweep/sweep.hpp"

namespace {

volatile std::sig_atomic_t g_signal = 0;

// SIGINT, SIGTERM: the computation stops at its next safe point and the staged output is removed.
// A second Ctrl-C ends the process at once; SIGTERM stays graceful however often it comes (timeout(1)
// sends it to the process and to its group, twice within milliseconds).
extern "C" void on_signal(int sig) {
  g_signal = sig;
  mskstab::request_cancel();
  if (sig == SIGINT) std::signal(sig, SIG_DFL);
}

}  // namespace

int main(int argc, char** argv) {
  // Under mpirun every process runs the command; the sweeps are shared and process 0 alone writes
  // the output and the messages (the others' stdout is discarded; their errors, when theirs alone,
  // are printed with their rank).
  const mskstab::sweep::MpiSession mpi(argc, argv);
  const bool root = mskstab::sweep::is_root();
  if (!root && !std::freopen("/dev/null", "w", stdout)) return 1;
  std::signal(SIGINT, on_signal);
  std::signal(SIGTERM, on_signal);
  std::signal(SIGXFSZ, SIG_IGN);  // a file-size limit makes the write fail (reported), not the process die
  CLI::App app{"mskstab " + mskstab::io::version() +
               ": stability analysis and gain design of a two-link six-muscle arm under delayed visual feedback "
               "(Matsutani et al.)."};
  app.require_subcommand(1);
  app.set_version_flag("--version", mskstab::io::version());
  mskstab::app::add_inspect(app);
  mskstab::app::add_simulate(app);
  mskstab::app::add_study(app);
  mskstab::app::add_config(app);
  mskstab::app::add_runs(app);
  // Every command, before its work, has the processes of an MPI run agree on what they run
  // (sweep::agree). A process that fails before that point takes part with its message
  // (sweep::agree_failed, a no-op after the agreement), so that no other waits for it in a sweep.
  using mskstab::sweep::agree_failed;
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
    if (root) fmt::print(stderr, "mskstab: interrupted by signal {}; no output was written\n", static_cast<int>(g_signal));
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
    if (mpi.active())
      fmt::print(stderr, "error: process {} of {}: {}\n", mpi.rank(), mpi.size(), e.what());
    else
      fmt::print(stderr, "error: {}\n", e.what());
    return 1;
  }
  return 0;
}
