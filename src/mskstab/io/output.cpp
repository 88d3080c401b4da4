#include "mskstab/io/output.hpp"

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <mutex>
#include <sstream>

#include <fcntl.h>
#include <signal.h>
#include <stdio.h>
#include <sys/wait.h>
#include <unistd.h>

#include <fmt/format.h>
#include <fmt/ranges.h>

#include "mskstab/error.hpp"
#include "mskstab/sweep/sweep.hpp"

#ifndef MSKSTAB_VERSION
#define MSKSTAB_VERSION "0.0.0"
#endif

namespace mskstab::io {

namespace fs = std::filesystem;

namespace {

// The staging directory of each OutputDirectory of this process with the target it stands for:
// messages name a path under the target, where the user looks, not under the staging name.
std::mutex g_staging_mutex;
std::vector<std::pair<fs::path, fs::path>> g_staging;

void stage(const fs::path& staging, const fs::path& target) {
  const std::lock_guard<std::mutex> lock(g_staging_mutex);
  g_staging.emplace_back(staging, target);
}
void unstage(const fs::path& staging) {
  const std::lock_guard<std::mutex> lock(g_staging_mutex);
  std::erase_if(g_staging, [&](const auto& e) { return e.first == staging; });
}

}  // namespace

std::string shown_path(const fs::path& p) {
  const std::lock_guard<std::mutex> lock(g_staging_mutex);
  for (const auto& [staging, target] : g_staging) {
    const fs::path rel = p.lexically_relative(staging);
    if (rel.empty() || *rel.begin() == "..") continue;
    return (rel == "." ? target : target / rel).string();
  }
  return p.string();
}

void ensure_directory(const fs::path& dir) {
  std::error_code ec;
  fs::create_directories(dir, ec);
  require(!ec && fs::is_directory(dir), "Invalid output: --out {}; the directory cannot be created ({}).",
          shown_path(dir), ec.message());
}

namespace {

// Room a unique suffix's -<pid>-<n> may take: two 20-digit numbers and their dashes.
constexpr std::size_t kUniqueDigits = 42;

// A name no other process and no other call of this one uses: <base>.<tag>-<pid>-<n> (with the
// base's name shortened as sibling_path does when the whole would not fit a directory entry).
fs::path unique_sibling(const fs::path& base, const std::string& tag) {
  static std::atomic<unsigned long> counter{0};
  const fs::path stem = sibling_path(base, "", tag.size() + 1 + kUniqueDigits);
  return fs::path(fmt::format("{}.{}-{}-{}", stem.string(), tag, static_cast<long>(::getpid()), counter++));
}

std::string host_name_uncut() {
  char h[256] = {};
  if (::gethostname(h, sizeof h - 1) != 0 || h[0] == 0) return "host";
  std::string s(h);
  for (char& c : s)
    if (c == '/' || c == '-') c = '_';
  return s;
}

// At most 64 bytes (a host name may be longer than a name leaves room for).
std::string host_name() { return host_name_uncut().substr(0, 64); }

// Process `pid` runs on this host: it exists and is not a zombie (a killed process whose parent,
// e.g. an mpirun that has already returned, has not reaped it yet).
bool running(long pid) {
  if (::kill(static_cast<pid_t>(pid), 0) != 0 && errno == ESRCH) return false;
  std::ifstream stat(fmt::format("/proc/{}/stat", pid));
  std::string line;
  if (!std::getline(stat, line)) return true;  // no /proc: kill's answer stands
  const auto paren = line.rfind(')');          // "pid (comm) S ...": the state follows the name
  return paren == std::string::npos || paren + 2 >= line.size() || (line[paren + 2] != 'Z' && line[paren + 2] != 'X');
}

// Staging directories <dir>.staging-<this host>-<pid>-<n> of processes that no longer run (killed
// by SIGKILL, which leaves no chance to clean up) are removed; another host's are left alone.
void remove_stale_staging(const fs::path& target) {
  std::error_code ec;
  const fs::path parent = target.has_parent_path() ? target.parent_path() : fs::path(".");
  const std::string tag = "staging-" + host_name();
  const std::string prefix =
      sibling_path(target, "", tag.size() + 1 + kUniqueDigits).filename().string() + "." + tag + "-";
  for (const auto& entry : fs::directory_iterator(parent, ec)) {
    const std::string name = entry.path().filename().string();
    if (name.rfind(prefix, 0) != 0) continue;
    const long pid = std::strtol(name.c_str() + prefix.size(), nullptr, 10);
    if (pid > 0 && !running(pid)) fs::remove_all(entry.path(), ec);
  }
}

}  // namespace

void write_text(const fs::path& file, const std::string& text) {
  std::error_code ec;
  require(!fs::is_directory(file, ec), "Invalid output: {} is a directory; a file is written there.", shown_path(file));
  const fs::path tmp = unique_sibling(file, "tmp");  // fits whenever the file's name does
  bool ok;
  {
    std::ofstream out(tmp, std::ios::binary);
    ok = out.good();
    if (ok) {
      out << text;
      out.close();
      ok = out.good();
    }
  }
  const int err = errno;
  if (ok) fs::rename(tmp, file, ec);
  if (!ok || ec) {
    fs::remove(tmp, ec);
    throw InputError(fmt::format("Invalid output: {} cannot be written ({}).", shown_path(file), std::strerror(err)));
  }
}

fs::path sibling_path(const fs::path& p, std::string_view suffix, std::size_t reserve) {
  const std::string name = p.filename().string();
  reserve = std::max(reserve, suffix.size());
  if (name.size() + reserve <= kMaxName) return p.parent_path() / (name + std::string(suffix));
  std::uint64_t h = 1469598103934665603ull;  // FNV-1a of the whole name
  for (const char c : name) h = (h ^ static_cast<unsigned char>(c)) * 1099511628211ull;
  const std::string tag = fmt::format("~{:016x}", h);
  MSKSTAB_DEMAND(reserve + tag.size() < kMaxName);
  return p.parent_path() / (name.substr(0, kMaxName - reserve - tag.size()) + tag + std::string(suffix));
}

void check_output_target(const fs::path& out) {
  std::error_code ec;
  const fs::path target = output_path(out);
  require(!target.empty() && target != "." && target != "..",
          "Invalid output: --out \"{}\" names no directory; give a new directory.", out.string());
  require(target.filename().string().size() <= kMaxName,
          "Invalid output: --out {}; its name has {} bytes, more than a directory entry holds ({}).",
          printable(out.string()), target.filename().string().size(), kMaxName);
  // The directory is replaced as a whole by a rename beside it: a link would be replaced, not what it
  // points to, so a link is refused before any work (whether it points to a directory or nowhere).
  const fs::file_status st = fs::symlink_status(target, ec);
  require(!fs::is_symlink(st),
          "Invalid output: --out {} is a symbolic link (to {}); give the directory itself, since the output directory "
          "is replaced as a whole.",
          target.string(), fs::read_symlink(target, ec).string());
  if (!fs::exists(st)) {
    // Its parents are made when the output is written: the nearest that exists must be a directory.
    fs::path p = target.parent_path();
    while (!p.empty() && !fs::exists(p, ec)) p = p.parent_path();
    require(p.empty() || fs::is_directory(p, ec), "Invalid output: --out {}; {} is a file, not a directory.",
            target.string(), p.string());
    return;
  }
  require(fs::is_directory(target, ec),
          "Invalid output: --out {} is a file; it must be a directory (new, empty or an earlier "
          "mskstab output).",
          target.string());
  const bool empty = fs::is_empty(target, ec);
  require(
      empty || fs::exists(target / OutputDirectory::kMarker, ec),
      "Invalid output: --out {} holds files that mskstab did not write (no {}); choose a new or empty directory, since "
      "the output directory is replaced as a whole.",
      target.string(), OutputDirectory::kMarker);
}

fs::path output_path(const fs::path& out) {
  const fs::path p = out.lexically_normal();
  return p.filename().empty() ? p.parent_path() : p;
}

OutputDirectory::OutputDirectory(fs::path target, const sweep::RunContext& context)
    : target_(output_path(target)), stop_(context.stop) {
  check_output_target(target_);
  std::error_code ec;
  if (!context.writes()) {
    // Another process of an MPI run: it computes what process 0 writes, and writes nowhere that lasts.
    discard_ = true;
    const fs::path base = fs::temp_directory_path() / "mskstab-output";
    remove_stale_staging(base);
    staging_ = unique_sibling(base, "staging-" + host_name());
    ensure_directory(staging_);
    return;
  }
  if (target_.has_parent_path()) {
    // The parents this run creates go again with its staging directory unless it commits.
    for (fs::path p = target_.parent_path(); !p.empty() && !fs::exists(p, ec); p = p.parent_path())
      created_parents_.push_back(p);
    fs::create_directories(target_.parent_path(), ec);
  }
  remove_stale_staging(target_);
  staging_ = unique_sibling(target_, "staging-" + host_name());
  stage(staging_, target_);
  try {
    ensure_directory(staging_);
    write_text(staging_ / kMarker, fmt::format("mskstab {}: this directory is one run's output; the next run into "
                                               "it replaces it as a whole.\n",
                                               version()));
  } catch (...) {  // no destructor runs: undo here
    unstage(staging_);
    fs::remove_all(staging_, ec);
    for (const fs::path& p : created_parents_) fs::remove(p, ec);
    throw;
  }
}

OutputDirectory::~OutputDirectory() {
  unstage(staging_);
  if (committed_) return;
  std::error_code ec;
  fs::remove_all(staging_, ec);
  for (const fs::path& p : created_parents_) fs::remove(p, ec);  // deepest first; only while empty
}

void OutputDirectory::commit() {
  MSKSTAB_DEMAND(!committed_);
  stop_.throw_if_stopped();  // a signal before this point leaves nothing behind
  if (discard_) {
    committed_ = true;
    std::error_code ec;
    fs::remove_all(staging_, ec);
    return;
  }
  for (int attempt = 0; attempt < 8; ++attempt) {
    if (::rename(staging_.c_str(), target_.c_str()) == 0) {  // no target yet (or an empty one)
      committed_ = true;
      return;
    }
    if (errno != EEXIST && errno != ENOTEMPTY) break;
    if (::renameat2(AT_FDCWD, staging_.c_str(), AT_FDCWD, target_.c_str(), RENAME_EXCHANGE) == 0) {
      committed_ = true;
      std::error_code ec;
      fs::remove_all(staging_, ec);  // the previous contents, now under the staging name
      return;
    }
    if (errno != ENOENT) break;  // the target vanished between the two calls (a concurrent commit): retry
  }
  throw InputError(
      fmt::format("Invalid output: --out {} cannot be replaced ({}).", target_.string(), std::strerror(errno)));
}

void write_json(const fs::path& file, const nlohmann::json& j) { write_text(file, j.dump(2) + "\n"); }

nlohmann::json number(double v) { return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(nullptr); }

Csv::Csv(std::vector<std::string> header) : columns_(header.size()) {
  for (std::size_t i = 0; i < header.size(); ++i) text_ += (i ? "," : "") + header[i];
  text_ += '\n';
}

Csv& Csv::row(const std::vector<double>& values) {
  MSKSTAB_DEMAND(values.size() == columns_);
  for (std::size_t i = 0; i < values.size(); ++i) {
    if (i) text_ += ',';
    if (std::isfinite(values[i])) text_ += fmt::format("{:.12g}", values[i]);
  }
  text_ += '\n';
  ++rows_;
  return *this;
}

Csv& Csv::row(std::initializer_list<double> values) { return row(std::vector<double>(values)); }

Csv& Csv::row(const std::vector<CsvCell>& cells) {
  MSKSTAB_DEMAND(cells.size() == columns_);
  for (std::size_t i = 0; i < cells.size(); ++i) {
    if (i) text_ += ',';
    if (const double* v = std::get_if<double>(&cells[i])) {
      if (std::isfinite(*v)) text_ += fmt::format("{:.12g}", *v);
    } else {
      const std::string& s = std::get<std::string>(cells[i]);
      MSKSTAB_DEMAND(s.find_first_of(",\"\n\r") == std::string::npos);
      text_ += s;
    }
  }
  text_ += '\n';
  ++rows_;
  return *this;
}

void Csv::write(const fs::path& file) const { write_text(file, text_); }

namespace {

std::string quote(const std::string& s) {
  std::string out(1, '\'');
  for (char c : s) {
    if (c == '\'')
      out.append("'\\''");
    else
      out.push_back(c);
  }
  out.push_back('\'');
  return out;
}

}  // namespace

void Figures::validate(std::string_view key, std::string_view dpi_key) const {
  require(!formats.empty(), "Invalid option: {} is empty; give one or more of png, pdf, svg.", key);
  for (const std::string& f : formats)
    require(f == "png" || f == "pdf" || f == "svg", "Invalid option: {} = \"{}\"; each format must be png, pdf or svg.",
            key, printable(f, 40));
  require(dpi >= kMinDpi && dpi <= kMaxDpi, "Invalid option: {} = {}; it must be a whole number in [{}, {}].", dpi_key,
          dpi, kMinDpi, kMaxDpi);
}

std::vector<std::string> split_formats(const std::string& list) {
  std::vector<std::string> out;
  std::size_t start = 0;
  while (start <= list.size()) {
    const std::size_t comma = std::min(list.find(',', start), list.size());
    if (comma > start) out.push_back(list.substr(start, comma - start));
    start = comma + 1;
  }
  return out;
}

bool plot(const std::string& command, const std::vector<std::string>& args, const Figures& figures) {
  const char* py = std::getenv("MSKSTAB_PYTHON");
  const char* dir = std::getenv("MSKSTAB_PLOT_DIR");
  const fs::path plot_dir = dir ? fs::path(dir) : figures.plot_dir;
  if (plot_dir.empty()) {
    fmt::print(stderr, "warning: figures skipped: no directory of plots.py (set MSKSTAB_PLOT_DIR)\n");
    return false;
  }
  figures.validate();
  std::vector<std::string> words{py ? py : figures.python,
                                 (plot_dir / "plots.py").string(),
                                 "--formats",
                                 fmt::format("{}", fmt::join(figures.formats, ",")),
                                 "--dpi",
                                 std::to_string(figures.dpi),
                                 command};
  words.insert(words.end(), args.begin(), args.end());
  std::string cmd;
  for (const auto& w : words) cmd.append(quote(w)).append(" ");
  cmd.append("2>&1");
  FILE* pipe = popen(cmd.c_str(), "r");
  if (!pipe) {
    fmt::print(stderr, "warning: figures skipped: cannot start {}\n", cmd);
    return false;
  }
  std::string output;
  char buf[512];
  while (fgets(buf, sizeof buf, pipe)) output += buf;
  const int rc = pclose(pipe);
  figures.stop.throw_if_stopped();  // SIGINT or SIGTERM while the figure was drawn
  if (rc == 0) return true;
  const int status = WIFEXITED(rc) ? WEXITSTATUS(rc) : -1;
  // No Python (the shell's 127) or no matplotlib (plots.py's 4): the figures are skipped, whole.
  if (status == 127 || status == 4) {
    fmt::print(stderr, "warning: figures skipped ({}):\n{}\n", status == 127 ? "no Python" : "no matplotlib", output);
    return false;
  }
  // Anything else would leave a figure cut short or missing: the output is not committed.
  static constexpr std::string_view kUnwritable = "plots.py: cannot write\t";
  if (const auto at = output.find(kUnwritable); at != std::string::npos) {
    const std::string line = output.substr(at + kUnwritable.size(), output.find('\n', at) - at - kUnwritable.size());
    const auto tab = line.find('\t');
    throw InputError(fmt::format("Invalid output: {} cannot be written ({}).", shown_path(line.substr(0, tab)),
                                 tab == std::string::npos ? "unknown error" : line.substr(tab + 1)));
  }
  std::string last;  // the last line of a traceback says what failed
  std::istringstream lines(output);
  for (std::string l; std::getline(lines, l);)
    if (!l.empty()) last = l;
  throw InputError(fmt::format("Invalid output: the figures of {} could not be drawn ({} {}, exit status {}: {}).",
                               shown_path(args.empty() ? fs::path() : fs::path(args.front())), "plots.py", command,
                               status, printable(last, 200)));
}

std::string version() { return MSKSTAB_VERSION; }

}  // namespace mskstab::io
