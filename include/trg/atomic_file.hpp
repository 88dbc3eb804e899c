// trg: writing files so that nothing good is lost and nothing unexpected is written.
//
// Every file trg writes (paths, pictures, graph files and exports, sim records and frames,
// bench tables) goes through AtomicFile: the bytes go to a new temporary file in the target's
// folder, created with O_CREAT | O_EXCL (so never through an existing name or a symlink planted
// there), which is flushed, fsynced and renamed over the target only when it is complete; the
// folder is then fsynced. On any error (a write error, a full disk, an exception from the code
// producing the contents) the old file stays as it was and the temporary is removed.
//
// A target that is a symlink is replaced by the new file (the link, not what it points to: the
// file it pointed to is never written); a target that exists but is not a regular file (a
// folder, a device, a FIFO) is refused. An existing target's permission bits are kept; a new file
// gets 0666 less the umask (0644 with the usual umask 022). Part of the I/O layer (trg::io).
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <ostream>
#include <string>
#include <string_view>

#include "trg/io.hpp"

namespace trg::io {

struct AtomicFileOptions {
  /// Start the temporary with the target's current contents (when it is a regular file), so
  /// that what is written is appended to them: an atomic append.
  bool append = false;
  /// For tests: the suffix of the next temporary name to try (called again when that name
  /// exists). Empty: random suffixes.
  std::function<std::string()> temp_suffix;
};

/// One file being written. Write with write() or stream(), then commit(); a file destroyed
/// before commit() (an exception, an early return) leaves the target untouched and removes its
/// temporary. Not copyable; one thread at a time.
class AtomicFile {
 public:
  /// Creates the temporary next to `target`. Throws IoError naming the target and the reason
  /// (the folder is missing or not writable, the target is a folder or not a regular file, ...).
  explicit AtomicFile(std::string target, AtomicFileOptions options = {});
  ~AtomicFile();
  AtomicFile(const AtomicFile&) = delete;
  AtomicFile& operator=(const AtomicFile&) = delete;

  /// Appends bytes. Throws IoError naming the target and strerror on a write error.
  void write(const void* data, std::size_t size);
  void write(std::string_view text) { write(text.data(), text.size()); }
  /// Overwrites `size` bytes at `offset` of what was written so far (a header whose checksum is
  /// known only at the end). Throws IoError when the range is not written yet or on an error.
  void write_at(std::uint64_t offset, const void* data, std::size_t size);
  /// A stream onto the file (buffered). A write error makes it bad(); commit() then throws the
  /// IoError with the error's strerror.
  std::ostream& stream();

  /// Flushes, fsyncs, renames the temporary over the target and fsyncs the folder. Throws
  /// IoError (and removes the temporary, leaving the old target) when any of it fails.
  void commit();
  /// Removes the temporary without touching the target (what the destructor does before commit).
  void discard() noexcept;

  const std::string& target() const { return target_; }
  /// The temporary's path (empty after commit or discard).
  const std::string& temp_path() const { return temp_; }
  bool committed() const { return committed_; }

 private:
  class Buf;
  [[noreturn]] void fail(const std::string& what, int err);
  void flush_stream();

  std::string target_, temp_;
  int fd_ = -1;
  bool committed_ = false;
  std::unique_ptr<Buf> buf_;
  std::unique_ptr<std::ostream> stream_;
};

/// Writes `target` atomically with what `produce` writes to the stream (see AtomicFile). An
/// exception from `produce` propagates, the target untouched. Throws IoError.
void write_file_atomically(const std::string& target, const std::function<void(std::ostream&)>& produce,
                           AtomicFileOptions options = {});

/// Checks, before any work, that `target` could be written: its folder exists and is a writable
/// folder, and the target is not a folder or another non-regular file. Throws IoError naming
/// the file and what is wrong.
void check_output_path(const std::string& target);

/// True when both paths name the same existing file (the same device and inode, symlinks
/// followed): an output that would overwrite an input.
bool same_file(const std::string& a, const std::string& b);

}  // namespace trg::io
