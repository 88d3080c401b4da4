#include "mskstab/sweep/checkpoint.hpp"

#include <sys/resource.h>
#include <unistd.h>

#include <atomic>
#include <cmath>
#include <csignal>
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <stdexcept>

#include "helpers.hpp"
#include "mskstab/sweep/sweep.hpp"

namespace mskstab::sweep {
namespace {

namespace fs = std::filesystem;

struct Result {
  double value;
  int index;
};
Result f(std::size_t i) { return {std::sin(0.01 * double(i)), int(i)}; }

// A run of two sweeps (n1 and n2 results); `fail_at` makes the second sweep fail there, as a
// killed run stops. Counts the evaluations.
struct TwoSweeps {
  Checkpoint* checkpoint = nullptr;  // of the run context
  std::size_t n1 = 5000, n2 = 3001;
  std::atomic<std::size_t> calls{0};
  std::vector<Result> a, b;
  void operator()(std::size_t fail_at = SIZE_MAX) {
    const SweepOptions o{.threads = 2, .context = {.checkpoint = checkpoint}};
    a = map<Result>(
        n1,
        [&](std::size_t i, unsigned) {
          ++calls;
          return f(i);
        },
        o);
    b = map<Result>(
        n2,
        [&](std::size_t i, unsigned) {
          if (i == fail_at) throw std::runtime_error("stopped");
          ++calls;
          return f(i + n1);
        },
        o);
  }
};

class CheckpointTest : public ::testing::Test {
 protected:
  fs::path dir = fs::temp_directory_path() / fmt::format("mskstab-test-checkpoint-{}", ::getpid());
  void TearDown() override { fs::remove_all(dir); }
  CheckpointOptions options(bool resume, std::string identity = "run A\n[x]\nk = 1\n") const {
    return {.dir = dir, .identity = identity, .interval = 0, .resume = resume};
  }
  // A run that stops in its second sweep at `fail_at`, leaving its checkpoint.
  void interrupted_run(std::size_t fail_at) const {
    Checkpoint cp(options(false));
    TwoSweeps r;
    r.checkpoint = &cp;
    EXPECT_THROW(r(fail_at), std::runtime_error);
  }
  // The same run resumed to the end: its results checked, the number restored returned.
  std::size_t resumed_run() const;
};

void expect_results(const TwoSweeps& r) {
  for (std::size_t i = 0; i < r.n1; ++i) ASSERT_EQ(r.a[i].value, f(i).value);
  for (std::size_t i = 0; i < r.n2; ++i) ASSERT_EQ(r.b[i].value, f(i + r.n1).value);
}

std::size_t CheckpointTest::resumed_run() const {
  Checkpoint cp(options(true));
  TwoSweeps r;
  r.checkpoint = &cp;
  r();
  expect_results(r);
  return cp.restored();
}

TEST_F(CheckpointTest, AResumedRunComputesOnlyWhatWasNotFinishedAndGivesTheSameResults) {
  interrupted_run(2000);  // the first sweep finished, the second in part
  ASSERT_TRUE(fs::exists(dir / "manifest.txt"));
  Checkpoint cp(options(true));
  TwoSweeps r;
  r.checkpoint = &cp;
  r();
  expect_results(r);
  // The first sweep and the second's chunks finished before the failure are not computed again.
  EXPECT_GT(cp.restored(), r.n1);
  EXPECT_EQ(r.calls.load() + cp.restored(), r.n1 + r.n2);
  cp.finished();
  EXPECT_FALSE(fs::exists(dir));  // the run is done: the checkpoint goes
}

TEST_F(CheckpointTest, ATornLastRecordIsIgnored) {
  interrupted_run(2000);
  for (const auto& e : fs::directory_iterator(dir))
    if (e.path().extension() == ".bin") fs::resize_file(e.path(), fs::file_size(e.path()) - 7);  // cut by a kill
  EXPECT_GT(resumed_run(), 0u);
}

TEST_F(CheckpointTest, AnotherRunsCheckpointIsRefused) {
  interrupted_run(10);
  // Without --resume an existing checkpoint is not overwritten.
  test::ExpectInputError([&] { Checkpoint cp(options(false)); }, {"--resume", dir.string()});
  // Another identity: the first differing line is named, with its table.
  test::ExpectInputError([&] { Checkpoint cp(options(true, "run A\n[x]\nk = 2\n")); },
                         {"different run", "in [x]", "'k = 1'", "'k = 2'"});
  // The same identity but a sweep of another size (another program): refused at that sweep.
  Checkpoint cp(options(true));
  test::ExpectInputError(
      [&] { map<Result>(17, [](std::size_t i, unsigned) { return f(i); }, {.context = {.checkpoint = &cp}}); },
      {"sweep 0", "17"});
  EXPECT_TRUE(fs::exists(dir));
}

TEST_F(CheckpointTest, ResumeWithoutACheckpointStartsFromTheBeginning) {
  Checkpoint cp(options(true));
  TwoSweeps r;
  r.checkpoint = &cp;
  r();
  expect_results(r);
  EXPECT_EQ(cp.restored(), 0u);
  EXPECT_EQ(r.calls.load(), r.n1 + r.n2);
  test::ExpectInputError([&] { Checkpoint c(CheckpointOptions{.dir = dir, .identity = "", .interval = -1}); },
                         {"--checkpoint-every", "-1"});
}

// A record whose header is damaged (here its sweep number) fails its checksum and is computed again,
// and records of another run (another identity) in the same directory are not used.
TEST_F(CheckpointTest, DamagedHeadersAndOtherRunsRecordsAreNotUsed) {
  interrupted_run(2000);
  {  // another run writes into the same directory (as a concurrent run with another configuration)
    CheckpointOptions other = options(true, "run B\n");
    other.resume = false;
    fs::rename(dir, dir.string() + ".keep");
    Checkpoint cp(other);
    EXPECT_THROW(map<Result>(5000,
                             [](std::size_t i, unsigned) {
                               if (i == 4000) throw std::runtime_error("stopped");
                               return Result{-1.0, -1};  // wrong for run A
                             },
                             {.threads = 1, .context = {.checkpoint = &cp}}),
                 std::runtime_error);
  }
  for (const auto& e : fs::directory_iterator(dir))
    if (e.path().extension() == ".bin") fs::rename(e.path(), dir.string() + ".keep/" + e.path().filename().string());
  fs::remove_all(dir);
  fs::rename(dir.string() + ".keep", dir);
  // Flip the sweep number of the first record: 0 -> 1.
  fs::path first;
  for (const auto& e : fs::directory_iterator(dir))
    if (e.path().extension() == ".bin" && e.path().filename().string().rfind("p", 0) == 0 &&
        (first.empty() || e.path() < first))
      first = e.path();
  {
    std::fstream f(first, std::ios::in | std::ios::out | std::ios::binary);
    f.seekp(offsetof(Checkpoint::Header, sweep));
    const std::uint64_t one = 1;
    f.write(reinterpret_cast<const char*>(&one), sizeof one);
  }
  EXPECT_GT(resumed_run(), 0u);
}

// A checkpoint that cannot be written stops checkpointing, not the run.
TEST_F(CheckpointTest, AnUnwritableCheckpointDoesNotStopTheRun) {
  fs::create_directories(dir.parent_path());
  std::ofstream(dir.string() + ".blocker") << "x";
  Checkpoint cp(
      {.dir = fs::path(dir.string() + ".blocker") / "inside", .identity = "x", .interval = 0, .resume = false});
  TwoSweeps r;
  r.checkpoint = &cp;
  r();
  expect_results(r);
  fs::remove(dir.string() + ".blocker");
}

// Issue 25: a run that could not write its manifest (a full disk) left an empty .manifest-<rank>-<pid>
// that every later run refused, with or without --resume. It leaves nothing now, and a directory
// with nothing but such leftovers is removed with a warning.
TEST_F(CheckpointTest, ACheckpointWhoseManifestCouldNotBeWrittenLeavesNothingAndBlocksNothing) {
  {  // the manifest exceeds the file-size limit (as a full disk refuses it)
    const auto old_handler = std::signal(SIGXFSZ, SIG_IGN);
    rlimit old{};
    ::getrlimit(RLIMIT_FSIZE, &old);
    rlimit small = old;
    small.rlim_cur = 1000;
    ASSERT_EQ(::setrlimit(RLIMIT_FSIZE, &small), 0);
    Checkpoint cp(options(false, std::string(4000, 'x')));
    TwoSweeps r;
    r.checkpoint = &cp;
    EXPECT_THROW(r(10), std::runtime_error);
    ::setrlimit(RLIMIT_FSIZE, &old);
    std::signal(SIGXFSZ, old_handler);
    EXPECT_FALSE(cp.kept());
  }
  EXPECT_FALSE(fs::exists(dir));
  // What such a run left before (or one killed as it began): removed, with or without resume.
  for (const bool resume : {false, true}) {
    fs::create_directories(dir);
    std::ofstream(dir / fmt::format(".manifest-0-{}", ::getpid()));
    std::ofstream(dir / "p00001-1-2.bin");  // empty: no record
    Checkpoint cp(options(resume));
    EXPECT_FALSE(fs::exists(dir));
    TwoSweeps r;
    r.checkpoint = &cp;
    EXPECT_THROW(r(10), std::runtime_error);
    EXPECT_TRUE(cp.kept());
    EXPECT_TRUE(fs::exists(dir / "manifest.txt"));
    cp.finished();
  }
  // Other files: not removed, refused.
  fs::create_directories(dir);
  std::ofstream(dir / "notes.txt") << "mine";
  for (const bool resume : {false, true})
    test::ExpectInputError([&] { Checkpoint cp(options(resume)); }, {"not a mskstab checkpoint", "no manifest.txt"});
  EXPECT_TRUE(fs::exists(dir / "notes.txt"));
}

// Issue 25: manifest.txt as a directory read as an empty manifest ("the checkpoint has '(nothing)'").
TEST_F(CheckpointTest, AManifestThatIsNotAFileIsNamed) {
  fs::create_directories(dir / "manifest.txt");
  for (const bool resume : {false, true})
    test::ExpectInputError([&] { Checkpoint cp(options(resume)); }, {"damaged", "manifest.txt is not a file"});
}

// Nothing is written before the interval has passed, unless the run stops.
TEST_F(CheckpointTest, WritesWaitForTheInterval) {
  Checkpoint cp({.dir = dir, .identity = "x", .interval = 3600, .resume = false});
  TwoSweeps r;
  r.checkpoint = &cp;
  r();
  EXPECT_FALSE(fs::exists(dir));
  EXPECT_THROW(r(100), std::runtime_error);
  EXPECT_TRUE(fs::exists(dir));  // the stop wrote the finished chunks
}

}  // namespace
}  // namespace mskstab::sweep
