#pragma once
// Checkpoint and resume for the sweep engine. A long run (a command, the study) is a fixed sequence
// of sweeps: the program is deterministic, so the k-th sweep of a run and the k-th sweep of the same
// run started again compute the same n results of the same size. While a Checkpoint is active,
// every process appends the chunks it finished to its own file in the checkpoint directory (about
// every `interval` seconds, and at once when the run is cancelled, e.g. by a scheduler's SIGTERM);
// a run started again with resume = true reads every process's files, restores those results into
// their slots and computes only the rest. The outputs are therefore byte-identical to an
// uninterrupted run, for any number of processes and threads before and after.
//
// The directory holds manifest.txt (what the run computes: its identity, i.e. the command and its
// resolved configuration, compared line by line on resume) and one file of records per process and
// start, each record a header (sweep, n, size, index range, checksum) and the results' bytes. A
// record cut short by a kill is detected by its length or checksum and ignored, so a process killed
// at any moment (SIGKILL, a lost node) loses at most the work since its last write.
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <mutex>
#include <string>
#include <vector>

#include "mskstab/sweep/group.hpp"

namespace mskstab::sweep {

struct CheckpointOptions {
  static constexpr double kMaxInterval = 86400;
  std::filesystem::path dir;  // the checkpoint directory (the commands use <out>.checkpoint)
  std::string identity;       // what the run computes; a resume must present the same text
  double interval = 60;       // seconds between writes of finished chunks, in [0, kMaxInterval]; 0 = every chunk
  bool resume = false;        // continue from `dir` if it exists (else start from the beginning)
  void validate() const;
};

class Checkpoint {
 public:
  // Without resume, an existing checkpoint directory is refused (InputError: resume it or delete
  // it), so that a finished part of a long run is never thrown away by accident. With resume, a
  // directory whose manifest differs from `identity` is refused, naming the first difference. A
  // directory without a manifest that holds only a checkpoint's own files (a run that could not
  // write its manifest) holds no work: it is removed, with a warning, with or without resume.
  // `group`: the processes of the run (each keeps its own files; process 0 reports and deletes). It
  // must outlive the checkpoint.
  explicit Checkpoint(CheckpointOptions options, const Group& group = alone());
  ~Checkpoint();  // writes what is pending (a run ending by an error keeps its finished chunks)
  Checkpoint(const Checkpoint&) = delete;
  Checkpoint& operator=(const Checkpoint&) = delete;

  const std::filesystem::path& dir() const { return options_.dir; }
  std::size_t restored() const { return restored_; }  // results restored so far

  // For the sweep engine. begin_sweep numbers the next sweep of the run and copies its restored
  // results into `slots` (n slots of `size` bytes), marking them in `done`.
  std::size_t begin_sweep(std::size_t n, std::size_t size, std::byte* slots, std::vector<char>& done);
  // The results [b, e) of sweep k are final (thread-safe); written now if the interval has passed.
  void completed(std::size_t k, std::size_t n, std::size_t size, std::size_t b, std::size_t e, const std::byte* slots);
  // Writes every finished chunk not yet on disk (thread-safe). A disk that refuses is not an error
  // of the run: it gives one warning, and checkpointing stops.
  void write_pending();
  // The checkpoint holds finished work of this run on disk (records under its manifest), for --resume.
  bool kept() const;
  // The run's output is committed: the checkpoint is no longer needed (process 0 deletes it).
  void finished();

  // A record's header on disk. `run` identifies the run that wrote it (a hash of its identity): a
  // run into the same directory with another configuration, at the same time, writes records that
  // are not this run's. The checksum covers the other fields and the results.
  struct Header {
    char magic[8];
    std::uint64_t run, sweep, n, size, begin, end, checksum;
  };

 private:
  struct Record {
    Header header;
    std::filesystem::path file;
    std::size_t offset;  // of the results
  };
  void scan();
  void write_locked();
  void write_to_disk();  // throws when the disk refuses

  CheckpointOptions options_;
  const Group* group_;
  std::uint64_t run_;            // hash of the identity, in every record
  std::vector<Record> records_;  // this run's, read on resume  // read on resume
  std::size_t sweeps_ = 0, restored_ = 0;
  std::mutex mutex_;
  std::vector<std::byte> pending_;  // finished records not yet written, serialised
  std::size_t pending_records_ = 0, written_records_ = 0;
  double last_write_ = 0;  // seconds since construction
  bool finished_ = false, broken_ = false;
  int fd_ = -1;
  std::filesystem::path file_;
};

}  // namespace mskstab::sweep
