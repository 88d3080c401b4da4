#pragma once
// Writing results: whole files or nothing (write to a temporary, then rename), JSON without NaN
// (non-finite numbers become null), tidy CSV with units in the header, and figures drawn by the
// plotting scripts with Debian's matplotlib.
#include <filesystem>
#include <functional>
#include <initializer_list>
#include <string>
#include <string_view>
#include <variant>
#include <vector>

#include <nlohmann/json.hpp>

#include "mskstab/stop.hpp"
#include "mskstab/sweep/sweep.hpp"
#include "mskstab/types.hpp"

namespace mskstab::io {

// Creates `dir` (and parents); throws InputError naming --out when that fails.
void ensure_directory(const std::filesystem::path& dir);
// Writes the file atomically: a reader sees the old file or the whole new one, never a part (a
// temporary file with a name of this process's own beside it, renamed over it; removed on failure).
void write_text(const std::filesystem::path& file, const std::string& text);

// A command's output directory, replaced as a whole. Every file is written into a staging directory
// beside it (<dir>.staging-<host>-<pid>-<n>), which commit() moves into place atomically: rename(2) when
// <dir> does not exist, else renameat2(RENAME_EXCHANGE), so that a reader, or a concurrent run into
// the same directory, sees the old set of files or the new one, never a mix (of two concurrent
// runs the last to commit wins, whole). The previous contents are then deleted. A staging directory
// that is never committed (an error, a cancellation on SIGINT or SIGTERM) is removed by the
// destructor; one left by a killed process (SIGKILL) is removed by the next run into <dir> on that
// host. The target must be absent, empty, or an earlier mskstab output (it holds the marker
// file .mskstab-output): any other directory, or a file, is refused, so that nobody's own files
// are replaced. In an MPI run only process 0 writes <dir>: the others stage into a private
// temporary directory that commit() removes.
class OutputDirectory {
 public:
  // `context`: a process that does not write (context.writes(): not process 0 of an MPI run) stages
  // into a temporary directory that commit() removes; a stop requested before commit() leaves
  // nothing behind (commit throws Cancelled).
  explicit OutputDirectory(std::filesystem::path target, const sweep::RunContext& context = {});
  OutputDirectory(const OutputDirectory&) = delete;
  OutputDirectory& operator=(const OutputDirectory&) = delete;
  ~OutputDirectory();
  const std::filesystem::path& path() const { return staging_; }  // where to write
  void commit();

  static constexpr const char* kMarker = ".mskstab-output";

 private:
  std::filesystem::path target_, staging_;
  std::vector<std::filesystem::path> created_parents_;  // deepest first
  bool committed_ = false;
  bool discard_ = false;  // not process 0 of an MPI run: commit() removes the staging directory
  StopToken stop_;
};
// A path for messages: under an OutputDirectory's staging directory, the same path under its target.
std::string shown_path(const std::filesystem::path& p);
// The directory that --out names: lexically normal, without a trailing slash ("out/" is "out").
std::filesystem::path output_path(const std::filesystem::path& out);
// Throws InputError naming --out unless it may be replaced by an output directory: absent (with the
// nearest existing parent a directory), empty or an earlier output (the marker), not a file, not a
// symbolic link, its name not longer than a directory entry. Every command checks this before its
// work; OutputDirectory checks it again.
void check_output_target(const std::filesystem::path& out);
// The longest name of a directory entry (NAME_MAX of Linux file systems) [bytes].
inline constexpr std::size_t kMaxName = 255;
// <p><suffix> beside p when that name, with `reserve` bytes after the name (at least the suffix's
// length), fits in kMaxName; else p's name cut and ended by "~" and a 16-digit hash of the whole
// name, then the suffix: a staging directory, a temporary file and a checkpoint fit beside any
// name that fits, and the same name gives the same result.
std::filesystem::path sibling_path(const std::filesystem::path& p, std::string_view suffix, std::size_t reserve = 0);
void write_json(const std::filesystem::path& file, const nlohmann::json& j);

// A number for JSON: null when not finite.
nlohmann::json number(double v);
// Matrices as arrays of rows, vectors as arrays.
template <class Derived>
nlohmann::json matrix(const Eigen::MatrixBase<Derived>& m) {
  nlohmann::json rows = nlohmann::json::array();
  if (m.cols() == 1) {
    for (Eigen::Index i = 0; i < m.rows(); ++i) rows.push_back(number(m(i, 0)));
    return rows;
  }
  for (Eigen::Index i = 0; i < m.rows(); ++i) {
    nlohmann::json r = nlohmann::json::array();
    for (Eigen::Index j = 0; j < m.cols(); ++j) r.push_back(number(m(i, j)));
    rows.push_back(r);
  }
  return rows;
}

// Builds a CSV in memory; `write` stores it atomically. Non-finite values are written as empty
// fields, never as "nan"; numbers with 12 significant digits; text cells must not hold a comma,
// a quote or a line break (they are names: run, controller, status).
using CsvCell = std::variant<double, std::string>;
class Csv {
 public:
  explicit Csv(std::vector<std::string> header);  // e.g. "t [s]"
  Csv& row(std::initializer_list<double> values);
  Csv& row(const std::vector<double>& values);
  Csv& row(const std::vector<CsvCell>& cells);
  void write(const std::filesystem::path& file) const;
  std::size_t rows() const { return rows_; }

 private:
  std::size_t columns_;
  std::size_t rows_ = 0;
  std::string text_;
};

// Whether a writer draws its figures, with what, and the run's stop: a stop requested while a figure
// is drawn (a Ctrl-C reaches the plotting process too) ends the write as Cancelled, not as a failed
// figure. The library knows no path of its own: the program that embeds it says where plots.py is
// (the command line and the Python module give their build's scripts/); the environment's
// MSKSTAB_PLOT_DIR and MSKSTAB_PYTHON, when set, replace plot_dir and python.
struct Figures {
  Figures(bool draw = true, StopToken stop = {}) : draw(draw), stop(std::move(stop)) {}  // NOLINT: from bool
  bool draw;
  StopToken stop;
  std::filesystem::path plot_dir;           // the directory of plots.py; none: the figures are skipped
  std::string python = "/usr/bin/python3";  // Debian's, which python3-matplotlib installs into
  std::vector<std::string> formats{"png"};  // each figure in each: "png", "pdf", "svg"
  int dpi = 130;                            // resolution of raster output [dots per inch]
  static constexpr int kMinDpi = 50, kMaxDpi = 1200;
  // Throws InputError naming `key` (--format, formats) or `dpi_key` for a format or resolution
  // outside the choices.
  void validate(std::string_view key = "--format", std::string_view dpi_key = "--dpi") const;
};
// "png,pdf" -> {"png", "pdf"} (empty entries dropped).
std::vector<std::string> split_formats(const std::string& list);

// Runs <plot_dir>/plots.py <command> <args...> with figures.python. Returns false (after a warning
// on stderr) when there is no plot_dir, or Python or matplotlib is missing: the figures are then
// skipped, none is written. Any other failure throws InputError, naming the file that could not be
// written (a full disk, a file-size limit) or the script's last line, so that no output is
// committed with a figure cut short or missing.
bool plot(const std::string& command, const std::vector<std::string>& args, const Figures& figures);

// Version string, for the record written next to results.
std::string version();

}  // namespace mskstab::io
