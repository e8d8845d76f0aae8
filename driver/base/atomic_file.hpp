#pragma once
// The one way jamdem puts a file in place: whoever reads `path` sees its old content or
// the whole new one, never a part, and a crash just after the rename does not undo it.
//   1. the content is made at a temporary name beside the target (same directory, so the
//      rename cannot cross file systems);
//   2. the temporary is flushed to disk (fsync);
//   3. it is renamed over the target;
//   4. the directory is flushed, so that the rename itself is on disk.
// Used by every output: run and aborted HDF5, sweep HDF5, checkpoints, the accuracy and
// figures tables, the scene files figures writes.
#include "driver/base/errors.hpp"
#include <cerrno>
#include <stdexcept>
#include <string>
#include <string_view>

namespace jamdem {

// A write that did not happen: `what` names the file and the step, `error` is errno (0:
// none). The target is as it was.
class AtomicWriteError : public Error {
 public:
  AtomicWriteError(const std::string& what, int error);
  int error() const { return error_; }

 private:
  int error_;
};

class AtomicFile {
 public:
  // suffix: appended to path for the temporary (".tmp"; end it with the target's
  // extension where a writer infers the format from the name, e.g. ".partial.png").
  explicit AtomicFile(std::string path, std::string suffix = ".tmp");
  ~AtomicFile();  // a temporary not committed is removed
  AtomicFile(const AtomicFile&) = delete;
  AtomicFile& operator=(const AtomicFile&) = delete;

  const std::string& path() const { return path_; }
  const std::string& temp() const { return temp_; }  // where the writer writes
  // Writes bytes to the temporary (replacing it) and flushes them to disk.
  void write(std::string_view bytes);
  // Steps 2-4: the temporary (written by write() or by another writer, e.g. HDF5, and
  // closed) replaces path. Throws AtomicWriteError; the temporary is then removed.
  void commit();

 private:
  std::string path_, temp_;
  bool done_ = false;
  bool synced_ = false;  // write() flushed the temporary: commit() need not again
};

// write + commit for a whole file.
void write_file_atomic(const std::string& path, std::string_view bytes);

// fsync of a directory (best effort: some file systems refuse to open directories).
void fsync_directory(const std::string& dir);

}  // namespace jamdem
