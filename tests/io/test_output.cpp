#include "mskstab/io/output.hpp"

#include <cstdlib>
#include <fstream>
#include <limits>
#include <set>
#include <sstream>
#include <thread>

#include <fmt/format.h>
#include <unistd.h>

#include "helpers.hpp"

namespace mskstab::io {
namespace {

using test::read_file;

namespace fs = std::filesystem;

std::set<std::string> names(const fs::path& dir) {
  std::set<std::string> out;
  for (const auto& e : fs::directory_iterator(dir)) out.insert(e.path().filename().string());
  return out;
}

// A fresh scratch directory per test.
fs::path scratch(const std::string& name) {
  const fs::path dir = fs::temp_directory_path() / ("mskstab_test_output_" + name + "_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir;
}

TEST(Output, CsvNeverWritesNaN) {
  const auto dir = scratch("csv");
  Csv csv({"t [s]", "x [m]"});
  csv.row({0.0, std::numeric_limits<double>::quiet_NaN()}).row({1.0, 2.5});
  csv.write(dir / "a.csv");
  EXPECT_EQ(read_file(dir / "a.csv"), "t [s],x [m]\n0,\n1,2.5\n");
  EXPECT_EQ(names(dir), (std::set<std::string>{"a.csv"}));  // no temporary left beside it
}

TEST(Output, JsonNonFiniteIsNull) {
  EXPECT_TRUE(number(std::numeric_limits<double>::infinity()).is_null());
  EXPECT_TRUE(number(std::nan("")).is_null());
  EXPECT_EQ(number(2.0), nlohmann::json(2.0));
  EXPECT_EQ(matrix(Mat2::Identity()).dump(), "[[1.0,0.0],[0.0,1.0]]");
}

TEST(Output, WriteTextLeavesNoTemporaryWhenItFails) {
  const auto dir = scratch("fail");
  EXPECT_THROW(write_text(dir / "missing" / "a.txt", "x"), InputError);
  fs::create_directory(dir / "sub");
  EXPECT_THROW(write_text(dir / "sub", "x"), InputError);  // a directory is not overwritten
  EXPECT_EQ(names(dir), (std::set<std::string>{"sub"}));
  EXPECT_TRUE(fs::is_empty(dir / "sub"));
}

TEST(OutputDirectory, NothingAppearsUntilCommitAndEverythingAtOnce) {
  const auto root = scratch("commit");
  const fs::path target = root / "run";
  {
    OutputDirectory out(target);
    write_text(out.path() / "a.csv", "1\n");
    EXPECT_FALSE(fs::exists(target));
    out.commit();
  }
  EXPECT_EQ(names(target), (std::set<std::string>{OutputDirectory::kMarker, "a.csv"}));
  EXPECT_EQ(names(root), (std::set<std::string>{"run"}));  // the staging directory is gone
}

TEST(OutputDirectory, ARerunReplacesTheEarlierFilesWhole) {
  const auto root = scratch("rerun");
  const fs::path target = root / "run";
  for (const char* file : {"first.csv", "second.csv"}) {
    OutputDirectory out(target);
    write_text(out.path() / file, "x\n");
    out.commit();
  }
  EXPECT_EQ(names(target), (std::set<std::string>{OutputDirectory::kMarker, "second.csv"}));
  EXPECT_EQ(names(root), (std::set<std::string>{"run"}));
}

TEST(OutputDirectory, AFailedRunLeavesTheEarlierOutputAndNoTrace) {
  const auto root = scratch("failed");
  const fs::path target = root / "run";
  {
    OutputDirectory out(target);
    write_text(out.path() / "old.csv", "x\n");
    out.commit();
  }
  try {
    OutputDirectory out(target);
    write_text(out.path() / "new.csv", "x\n");
    throw InputError("the run fails after writing a file");
  } catch (const InputError&) {}
  EXPECT_EQ(names(target), (std::set<std::string>{OutputDirectory::kMarker, "old.csv"}));
  EXPECT_EQ(names(root), (std::set<std::string>{"run"}));
}

// A file that cannot be written inside the staging directory is named under --out, where the user
// looks, not under the staging name.
TEST(OutputDirectory, AWriteErrorNamesThePathUnderTheTarget) {
  const auto root = scratch("shown");
  const fs::path target = root / "run";
  OutputDirectory out(target);
  try {
    write_text(out.path() / "missing" / "a.csv", "x\n");
    FAIL() << "no error";
  } catch (const InputError& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find((target / "missing" / "a.csv").string()), std::string::npos) << m;
    EXPECT_EQ(m.find("staging"), std::string::npos) << m;
  }
  EXPECT_EQ(shown_path(out.path()), target.string());
  EXPECT_EQ(shown_path(root / "elsewhere.csv"), (root / "elsewhere.csv").string());
}

// Parents that a failed run created for its output go with it; existing ones stay.
TEST(OutputDirectory, AFailedRunRemovesTheParentsItCreated) {
  const auto root = scratch("parents");
  {
    OutputDirectory out(root / "a" / "b" / "run");
    write_text(out.path() / "new.csv", "x\n");
  }
  EXPECT_TRUE(names(root).empty());
  {
    OutputDirectory out(root / "a" / "run");
    out.commit();
  }
  EXPECT_EQ(names(root / "a"), (std::set<std::string>{"run"}));
}

TEST(OutputDirectory, RefusesAnEmptyTarget) {
  for (const char* t : {"", ".", "./"}) EXPECT_THROW(OutputDirectory{t}, InputError) << t;
}

TEST(OutputDirectory, RefusesFilesItDidNotWrite) {
  const auto root = scratch("foreign");
  fs::create_directory(root / "theirs");
  write_text(root / "theirs" / "notes.txt", "mine\n");
  EXPECT_THROW(OutputDirectory{root / "theirs"}, InputError);
  EXPECT_THROW(OutputDirectory{root / "theirs" / "notes.txt"}, InputError);
  EXPECT_EQ(names(root / "theirs"), (std::set<std::string>{"notes.txt"}));
  fs::create_directory(root / "empty");  // an empty directory is fine, also written as "empty/"
  OutputDirectory out((root / "empty").string() + "/");
  out.commit();
  EXPECT_TRUE(fs::exists(root / "empty" / OutputDirectory::kMarker));
  EXPECT_EQ(names(root), (std::set<std::string>{"empty", "theirs"}));
}

// Issue 25: a symbolic link as --out (to a directory, an empty one, an earlier output, or nowhere)
// passed the checks and failed only at the commit, after all the work. It is refused up front.
TEST(OutputDirectory, RefusesASymbolicLinkBeforeAnyWork) {
  const auto root = scratch("symlink");
  fs::create_directory(root / "empty");
  {
    OutputDirectory earlier(root / "earlier");
    earlier.commit();
  }
  for (const char* to : {"empty", "earlier", "nowhere"}) {
    fs::create_directory_symlink(root / to, root / "link");
    test::ExpectInputError([&] { check_output_target(root / "link"); }, {"symbolic link", to});
    test::ExpectInputError([&] { OutputDirectory out(root / "link"); }, {"symbolic link"});
    fs::remove(root / "link");
  }
  std::ofstream(root / "file") << "x";
  test::ExpectInputError([&] { check_output_target(root / "file" / "sub" / "run"); }, {"is a file, not a directory"});
  for (const char* t : {"", ".", "./", ".."})
    test::ExpectInputError([&] { check_output_target(t); }, {"names no directory"});
  EXPECT_EQ(names(root), (std::set<std::string>{"empty", "earlier", "file"}));
}

// Issue 25: a legal 255-byte --out name was refused ("File name too long"): the staging name was
// longer. The staging directory, the temporaries and the checkpoint shorten it to fit.
TEST(OutputDirectory, ALongestLegalNameWorks) {
  const auto root = scratch("longname");
  const std::string name(kMaxName, 'n');
  for (int run = 0; run < 2; ++run) {  // the second replaces the first
    OutputDirectory out(root / name);
    EXPECT_LE(out.path().filename().string().size(), kMaxName);
    write_text(out.path() / "a.csv", fmt::format("{}\n", run));
    out.commit();
  }
  EXPECT_EQ(read_file(root / name / "a.csv"), "1\n");
  write_text(root / name / name, "file\n");  // a temporary beside a 255-byte file name
  EXPECT_EQ(read_file(root / name / name), "file\n");
  const fs::path checkpoint = sibling_path(root / name, ".checkpoint");
  EXPECT_LE(checkpoint.filename().string().size(), kMaxName);
  EXPECT_EQ(checkpoint, sibling_path(root / name, ".checkpoint"));  // the same name each time
  EXPECT_NE(checkpoint, sibling_path(root / (name.substr(1) + "m"), ".checkpoint"));
  EXPECT_EQ(sibling_path(root / "out", ".checkpoint"), root / "out.checkpoint");
  test::ExpectInputError([&] { check_output_target(root / (name + "n")); }, {"256 bytes"});
}

// Issue 25: a figure that could not be written (matplotlib's "File too large") left a committed
// output with a truncated PNG and exit 0. The failure names the file, under --out; only a missing
// matplotlib skips the figures (with a warning).
TEST(Output, AFigureThatCannotBeWrittenIsAnError) {
  const auto root = scratch("figure");
  const fs::path scripts = root / "scripts";
  fs::create_directories(scripts);
  const char* old = std::getenv("MSKSTAB_PLOT_DIR");
  const std::string saved = old ? old : "";
  ::setenv("MSKSTAB_PLOT_DIR", scripts.c_str(), 1);
  const auto script = [&](const std::string& body) { std::ofstream(scripts / "plots.py") << "import sys\n" << body; };
  OutputDirectory out(root / "run");
  script(
      "print('plots.py: cannot write\\t' + sys.argv[-1] + '/position.png\\tFile too large', file=sys.stderr)\n"
      "sys.exit(3)\n");
  test::ExpectInputError([&] { plot("simulation", {out.path().string()}, Figures()); },
                         {(root / "run" / "position.png").string(), "File too large"});
  script("raise RuntimeError('a bug in a figure')\n");
  test::ExpectInputError([&] { plot("simulation", {out.path().string()}, Figures()); },
                         {"could not be drawn", "a bug in a figure"});
  script("sys.exit(4)\n");
  EXPECT_FALSE(plot("simulation", {out.path().string()}, Figures()));
  script("sys.exit(0)\n");
  EXPECT_TRUE(plot("simulation", {out.path().string()}, Figures()));
  // The library knows no directory of its own: without one (and no MSKSTAB_PLOT_DIR) the figures are
  // skipped; the embedding program's plot_dir is used where the environment names none.
  ::unsetenv("MSKSTAB_PLOT_DIR");
  EXPECT_FALSE(plot("simulation", {out.path().string()}, Figures()));
  Figures figures;
  figures.plot_dir = scripts;
  EXPECT_TRUE(plot("simulation", {out.path().string()}, figures));
  // The formats and the resolution reach plots.py before the command; bad ones never start it.
  script("assert sys.argv[1:6] == ['--formats', 'png,pdf,svg', '--dpi', '300', 'simulation'], sys.argv\n");
  figures.formats = split_formats("png,pdf,,svg");
  figures.dpi = 300;
  EXPECT_TRUE(plot("simulation", {out.path().string()}, figures));
  figures.formats = {"jpg"};
  test::ExpectInputError([&] { plot("simulation", {out.path().string()}, figures); },
                         {"--format = \"jpg\"", "png, pdf or svg"});
  figures.formats = {"png"};
  figures.dpi = 20;
  test::ExpectInputError([&] { plot("simulation", {out.path().string()}, figures); }, {"--dpi = 20", "[50, 1200]"});
  if (old) ::setenv("MSKSTAB_PLOT_DIR", saved.c_str(), 1);
}

TEST(OutputDirectory, ConcurrentRunsIntoOneDirectoryNeverMix) {
  const auto root = scratch("concurrent");
  const fs::path target = root / "run";
  constexpr int kRuns = 8;
  std::vector<std::thread> runs;
  for (int i = 0; i < kRuns; ++i) {
    runs.emplace_back([&, i] {
      OutputDirectory out(target);
      for (int f = 0; f < 5; ++f) write_text(out.path() / fmt::format("part{}.csv", f), fmt::format("{}\n", i));
      out.commit();
    });
  }
  for (auto& t : runs) t.join();
  ASSERT_EQ(names(target).size(), 6u);
  const std::string winner = read_file(target / "part0.csv");
  for (int f = 1; f < 5; ++f) EXPECT_EQ(read_file(target / fmt::format("part{}.csv", f)), winner);
  EXPECT_EQ(names(root), (std::set<std::string>{"run"}));
}

}  // namespace
}  // namespace mskstab::io
