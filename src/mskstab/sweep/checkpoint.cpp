#include "mskstab/sweep/checkpoint.hpp"

#include <fcntl.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <csignal>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <map>
#include <sstream>
#include <stdexcept>
#include <system_error>

#include <fmt/format.h>

#include "mskstab/error.hpp"
#include "mskstab/sweep/internal/first_difference.hpp"

namespace mskstab::sweep {

namespace fs = std::filesystem;

namespace {

constexpr char kMagic[8] = {'M', 'S', 'K', 'C', 'K', 'P', 'T', '1'};
constexpr const char* kManifest = "manifest.txt";

using DiskHeader = Checkpoint::Header;

// FNV-1a, 64 bits: enough to tell a torn or damaged record from a whole one.
std::uint64_t fnv1a(const std::byte* p, std::size_t n, std::uint64_t h = 1469598103934665603ull) {
  for (std::size_t i = 0; i < n; ++i) h = (h ^ static_cast<std::uint64_t>(p[i])) * 1099511628211ull;
  return h;
}
std::uint64_t fnv1a(const std::string& s) { return fnv1a(reinterpret_cast<const std::byte*>(s.data()), s.size()); }
// The checksum of a record: its header's fields (all but the checksum) and its results.
std::uint64_t record_checksum(const DiskHeader& h, const std::byte* payload, std::size_t bytes) {
  return fnv1a(payload, bytes, fnv1a(reinterpret_cast<const std::byte*>(&h), offsetof(DiskHeader, checksum)));
}

double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}
const auto kStart = std::chrono::steady_clock::now();

std::string read_file(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

// The record file begins with a whole record (a write cut short by a full disk leaves a part).
bool begins_with_a_record(const fs::path& file) {
  std::error_code ec;
  const std::uintmax_t size = fs::file_size(file, ec);
  DiskHeader h;
  std::ifstream in(file, std::ios::binary);
  if (ec || size < sizeof h || !in.read(reinterpret_cast<char*>(&h), sizeof h)) return false;
  if (std::memcmp(h.magic, kMagic, sizeof kMagic) != 0 || h.size == 0 || h.begin >= h.end) return false;
  const std::uint64_t bytes = (h.end - h.begin) * h.size;
  return bytes / h.size == h.end - h.begin && size - sizeof h >= bytes;
}

// What a checkpoint directory holds: only a checkpoint's own files (its manifest, the manifest's
// temporaries .manifest-<rank>-<pid>, record files p<rank>-...bin), and whole records at all.
struct Contents {
  bool only_own = true, records = false;
};
Contents contents(const fs::path& dir) {
  Contents c;
  std::error_code ec;
  for (const auto& entry : fs::directory_iterator(dir, ec)) {
    const std::string name = entry.path().filename().string();
    const bool file = entry.is_regular_file(ec);
    const bool record = file && name.rfind("p", 0) == 0 && entry.path().extension() == ".bin";
    c.only_own = c.only_own && file && (record || name == kManifest || name.rfind(".manifest-", 0) == 0);
    c.records = c.records || (record && begins_with_a_record(entry.path()));
  }
  if (ec) c.only_own = false;
  return c;
}

void write_all(int fd, const std::byte* p, std::size_t n, const fs::path& file) {
  while (n > 0) {
    const ssize_t w = ::write(fd, p, n);
    if (w < 0 && errno == EINTR) continue;
    if (w <= 0)
      throw std::runtime_error(fmt::format("cannot write the checkpoint {}: {}", file.string(), std::strerror(errno)));
    p += w;
    n -= static_cast<std::size_t>(w);
  }
}

// MSKSTAB_CHECKPOINT_KILL = n: the process kills itself (SIGKILL, as a lost node) once it has
// written n records (fault injection for tests).
void injected_kill(std::size_t written) {
  static const char* v = std::getenv("MSKSTAB_CHECKPOINT_KILL");
  if (v && written >= std::strtoull(v, nullptr, 10)) ::kill(::getpid(), SIGKILL);
}

}  // namespace

void CheckpointOptions::validate() const {
  require(interval >= 0 && interval <= kMaxInterval,
          "Invalid option: --checkpoint-every = {}; it must lie in [0, {}] seconds (0 = after every chunk).", interval,
          kMaxInterval);
  MSKSTAB_DEMAND(!dir.empty());
}

Checkpoint::Checkpoint(CheckpointOptions options, const Group& group)
    : options_(std::move(options)), group_(&group), run_(fnv1a(options_.identity)) {
  options_.validate();
  // Every process judges the directory as it is before any of them writes (the all-gather below
  // holds every process until all have judged), so they all take the same decision.
  std::string refusal;
  bool stale = false;
  std::error_code ec;
  try {
    if (fs::exists(options_.dir, ec)) {
      const fs::path manifest = options_.dir / kManifest;
      if (!fs::is_directory(options_.dir, ec))
        refusal = fmt::format("Invalid output: {}, the place of the run's checkpoint, is a file; move or delete it.",
                              options_.dir.string());
      else if (fs::exists(fs::symlink_status(manifest, ec)) && !fs::is_regular_file(fs::symlink_status(manifest, ec)))
        refusal = fmt::format(
            "Invalid resume: the checkpoint {} is damaged ({} is not a file); delete that directory "
            "to start over.",
            options_.dir.string(), kManifest);
      else if (const Contents c = contents(options_.dir); c.only_own && !c.records)
        stale = true;  // a run that could not write its manifest or records: nothing to resume, removed below
      else if (!c.only_own || !fs::exists(manifest, ec))
        refusal = fmt::format("Invalid output: {} is not a mskstab checkpoint ({}); move or delete it.",
                              options_.dir.string(),
                              fs::exists(manifest, ec) ? "it holds other files" : fmt::format("no {}", kManifest));
      else if (!options_.resume)
        refusal = fmt::format(
            "Invalid output: {} holds the finished part of an interrupted run; continue it with "
            "--resume, or delete that directory to start over.",
            options_.dir.string());
      else if (const std::string theirs = read_file(manifest); theirs != options_.identity)
        refusal = fmt::format(
            "Invalid resume: the checkpoint {} was written by a different run ({}); run the same "
            "command and configuration, or delete it to start over.",
            options_.dir.string(),
            internal::first_difference(theirs, options_.identity, "the checkpoint has", "this run"));
      else
        scan();
    }
  } catch (const std::exception& e) {
    refusal = fmt::format("Invalid resume: cannot read the checkpoint {} ({}).", options_.dir.string(), e.what());
  }
  const std::byte mine{refusal.empty() ? std::uint8_t{0} : std::uint8_t{1}};
  const std::vector<std::byte> all = group_->all_gather(std::span<const std::byte>(&mine, 1));
  if (!refusal.empty()) throw InputError(refusal);
  for (std::size_t r = 0; r < all.size(); ++r)
    if (all[r] != std::byte{0})
      throw InputError(fmt::format("Invalid resume: process {} refused the checkpoint {}.", r, options_.dir.string()));
  if (stale && group_->rank() == 0) {  // every process has judged the directory (the all-gather above)
    fmt::print(stderr,
               "warning: {} holds no finished work (a checkpoint whose run could not write it, e.g. on a full "
               "disk, or was killed as it began); it is removed\n",
               options_.dir.string());
    fs::remove_all(options_.dir, ec);
  }
  if (options_.resume && !records_.empty() && group_->rank() == 0)
    fmt::print(stderr, "resuming from {}: {} records of finished work\n", options_.dir.string(), records_.size());
}

Checkpoint::~Checkpoint() {
  try {
    write_pending();
  } catch (const std::exception& e) { fmt::print(stderr, "warning: {}\n", e.what()); }
  if (fd_ >= 0) ::close(fd_);
}

void Checkpoint::scan() {
  std::vector<fs::path> files;
  for (const auto& entry : fs::directory_iterator(options_.dir))
    if (entry.is_regular_file() && entry.path().extension() == ".bin") files.push_back(entry.path());
  std::sort(files.begin(), files.end());
  for (const fs::path& f : files) {
    std::ifstream in(f, std::ios::binary);
    const std::size_t file_size = fs::file_size(f);
    std::size_t at = 0;
    DiskHeader h;
    // A record cut short (the process was killed while writing it) ends the file's records.
    while (at + sizeof h <= file_size && in.read(reinterpret_cast<char*>(&h), sizeof h)) {
      if (std::memcmp(h.magic, kMagic, sizeof kMagic) != 0 || h.size == 0 || h.begin >= h.end || h.end > h.n) break;
      const std::size_t bytes = (h.end - h.begin) * h.size;
      if (bytes / h.size != h.end - h.begin || at + sizeof h + bytes > file_size) break;
      if (h.run == run_) records_.push_back({h, f, at + sizeof h});
      at += sizeof h + bytes;
      in.seekg(static_cast<std::streamoff>(at));
    }
  }
}

std::size_t Checkpoint::begin_sweep(std::size_t n, std::size_t size, std::byte* slots, std::vector<char>& done) {
  const std::size_t k = sweeps_++;
  done.assign(n, 0);
  std::map<fs::path, std::ifstream> open;
  std::vector<std::byte> buffer;
  for (const Record& r : records_) {
    const DiskHeader& h = r.header;
    if (h.sweep != k) continue;
    auto [it, fresh] = open.try_emplace(r.file);
    if (fresh) it->second.open(r.file, std::ios::binary);
    buffer.resize((h.end - h.begin) * h.size);
    it->second.seekg(static_cast<std::streamoff>(r.offset));
    if (!it->second.read(reinterpret_cast<char*>(buffer.data()), static_cast<std::streamsize>(buffer.size())) ||
        record_checksum(h, buffer.data(), buffer.size()) != h.checksum) {
      it->second.clear();
      continue;  // damaged (header or results): these results are computed again
    }
    if (h.n != n || h.size != size)
      throw InputError(
          fmt::format("Invalid resume: the checkpoint {} does not match this run at its sweep {} ({} results "
                      "of {} bytes there, {} of {} here); delete it to start over.",
                      options_.dir.string(), k, h.n, h.size, n, size));
    std::memcpy(slots + h.begin * size, buffer.data(), buffer.size());
    for (std::size_t i = h.begin; i < h.end; ++i) {
      restored_ += done[i] == 0;
      done[i] = 1;
    }
  }
  return k;
}

void Checkpoint::completed(std::size_t k, std::size_t n, std::size_t size, std::size_t b, std::size_t e,
                           const std::byte* slots) {
  const std::size_t bytes = (e - b) * size;
  DiskHeader h{};
  std::memcpy(h.magic, kMagic, sizeof kMagic);
  h.run = run_;
  h.sweep = k;
  h.n = n;
  h.size = size;
  h.begin = b;
  h.end = e;
  h.checksum = record_checksum(h, slots + b * size, bytes);
  const std::lock_guard<std::mutex> lock(mutex_);
  const auto* hb = reinterpret_cast<const std::byte*>(&h);
  pending_.insert(pending_.end(), hb, hb + sizeof h);
  pending_.insert(pending_.end(), slots + b * size, slots + b * size + bytes);
  ++pending_records_;
  if (seconds_since(kStart) - last_write_ >= options_.interval) write_locked();
}

void Checkpoint::write_pending() {
  const std::lock_guard<std::mutex> lock(mutex_);
  write_locked();
}

void Checkpoint::write_locked() {
  if (pending_.empty() || finished_ || broken_) return;
  try {
    write_to_disk();
  } catch (const std::exception& e) {
    // The run goes on without a checkpoint: losing the means to resume must not lose the run.
    broken_ = true;
    pending_.clear();
    pending_records_ = 0;
    fmt::print(stderr, "warning: {}; the run goes on without checkpointing\n", e.what());
  }
}

void Checkpoint::write_to_disk() {
  if (fd_ < 0) {
    std::error_code ec;
    const bool made = fs::create_directories(options_.dir);
    const fs::path manifest = options_.dir / kManifest;
    if (!fs::exists(manifest)) {  // written whole (a temporary renamed), the same text by every process
      const fs::path tmp = options_.dir / fmt::format(".manifest-{}-{}", group_->rank(), ::getpid());
      bool ok;
      {
        std::ofstream out(tmp, std::ios::binary);
        out << options_.identity;
        out.close();
        ok = static_cast<bool>(out);
      }
      const int err = errno;
      if (ok) fs::rename(tmp, manifest, ec);
      if (!ok || ec) {  // leave nothing that looks like a checkpoint: it would hold no work
        fs::remove(tmp, ec);
        if (made) fs::remove(options_.dir, ec);  // only while empty (another process may have written)
        throw std::runtime_error(fmt::format("cannot write the checkpoint {}: {}", manifest.string(),
                                             ok ? ec.message() : std::strerror(err)));
      }
    }
    // A new file per process and start: a resumed run never appends behind a torn record.
    file_ = options_.dir / fmt::format("p{:05}-{}-{}.bin", group_->rank(), ::getpid(),
                                       std::chrono::system_clock::now().time_since_epoch().count());
    fd_ = ::open(file_.c_str(), O_WRONLY | O_CREAT | O_APPEND | O_CLOEXEC, 0644);
    if (fd_ < 0)
      throw std::runtime_error(fmt::format("cannot write the checkpoint {}: {}", file_.string(), std::strerror(errno)));
  }
  write_all(fd_, pending_.data(), pending_.size(), file_);
  if (::fdatasync(fd_) != 0)
    throw std::runtime_error(
        fmt::format("cannot write the checkpoint {}: {}", file_.string(),
                    std::strerror(errno)));  // on disk before the work is counted as kept (a lost node keeps it too)
  pending_.clear();
  written_records_ += pending_records_;
  pending_records_ = 0;
  last_write_ = seconds_since(kStart);
  injected_kill(written_records_);
}

bool Checkpoint::kept() const {
  std::error_code ec;
  return fs::is_regular_file(options_.dir / kManifest, ec) && contents(options_.dir).records;
}

void Checkpoint::finished() {
  const std::lock_guard<std::mutex> lock(mutex_);
  finished_ = true;
  pending_.clear();
  pending_records_ = 0;
  if (fd_ >= 0) ::close(fd_);
  fd_ = -1;
  if (group_->rank() == 0) {
    std::error_code ec;
    fs::remove_all(options_.dir, ec);
    if (ec)
      fmt::print(stderr, "warning: the checkpoint {} of the finished run cannot be deleted ({}); delete it\n",
                 options_.dir.string(), ec.message());
  }
}

}  // namespace mskstab::sweep
