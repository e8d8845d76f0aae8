#pragma once
// The output policy of `jamdem run` (docs/reliability.md): a file at an output path is
// replaced only when it is jamdem's own file of the same kind (its sealed header says so,
// driver/base/sealed_file.hpp; a picture says so in its PNG text chunk `Software`), never
// when it is an input of the run (the scene, its particle file, the checkpoint resumed
// from), not a regular file, or another program's file, unless --overwrite says so. Every
// output path is checked before the run starts (its folder exists and is writable, its name
// fits the file system), and the files being written are locked, so that two runs cannot
// write one checkpoint or one output at once. A symbolic link at an output path is replaced
// by the file (the link is renamed over, never followed), and is judged by what it points to.
#include <string>
#include <vector>

namespace jamdem {

struct OutputPath {
  std::string path;  // empty: not written
  std::string kind;  // "run", "checkpoint" (sealed HDF5), "png"
  std::string what;  // how the user named it: "--out", "--checkpoint", "--png"
};

// "" when the run may write out, else the reason (naming the path, what is there and the
// flag that allows it). inputs: the files the run reads.
std::string output_refusal(const OutputPath& out, const std::vector<std::string>& inputs, bool overwrite);

// An exclusive lock (flock) on path + ".lock", held while the object lives. Throws
// std::runtime_error naming who holds it when another process does.
class FileLock {
 public:
  FileLock(const std::string& path, const std::string& holder);
  ~FileLock();
  FileLock(const FileLock&) = delete;
  FileLock& operator=(const FileLock&) = delete;

 private:
  int fd_ = -1;
};

}  // namespace jamdem
