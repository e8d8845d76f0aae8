#pragma once
// The output policy (docs/reliability.md): a file at an output path is replaced only when it
// is jamdem's own file of the same kind (its sealed header says so,
// driver/base/sealed_file.hpp; a picture says so in its PNG text chunk `Software` or its SVG
// creator; a table or a scene in its first line, text_marker), never when it is an input of
// the run (the scene, its particle file, the checkpoint resumed from), not a regular file, or
// another program's file, unless --overwrite says so; a folder at an output path is never
// replaced. Every output path is checked before the work starts (its folder exists and is
// writable, its name fits the file system), and the files being written are locked, so that
// two runs cannot write one checkpoint or one output at once. A symbolic link at an output
// path is replaced by the file (the link is renamed over, never followed), and is judged by
// what it points to. `jamdem run` checks its --out, --png, --checkpoint and the trajectory
// files of [output] (trajectory.hpp, Trajectory::outputs); `jamdem figures`
// and `jamdem accuracy` every file they write into their folder (claim_output_folder).
#include <memory>
#include <string>
#include <vector>

namespace jamdem {

struct OutputPath {
  std::string path;  // empty: not written
  // "run", "checkpoint", "sweep", "trajectory" (sealed HDF5); "png", "svg" (pictures); "csv",
  // "toml", "md", "xdmf" (text that begins with text_marker); "dump", "dump_contacts" (LAMMPS
  // dumps, told by their first frame's header lines: trajectory.hpp, jamdem_dump)
  std::string kind;
  std::string what;  // how the user named it: "--out", "--checkpoint", "--png"
};

// The first line of jamdem's own text outputs, which tells them from another program's:
// "# written by jamdem WRITER\n" for CSV and TOML (a comment line to the tools that read
// them: Python's csv after skipping it, pandas with comment="#", numpy, every TOML parser),
// "<!-- written by jamdem WRITER -->\n" for Markdown (hidden when it is rendered) and XDMF (an
// XML comment before the root element, where an XML declaration may be left out). The plot
// scripts (driver/studies/figures.py) write the same line.
std::string text_marker(const std::string& kind, const std::string& writer);

// Whether path holds jamdem's own file of this kind (see OutputPath::kind).
bool jamdem_file(const std::string& path, const std::string& kind);

// "" when the run may write out, else the reason (naming the path, what is there and the
// flag that allows it). inputs: the files the run reads.
std::string output_refusal(const OutputPath& out, const std::vector<std::string>& inputs, bool overwrite);

// An exclusive lock (flock) on path + ".lock", held while the object lives. Throws
// std::runtime_error naming who holds it when another process does.
class FileLock {
 public:
  FileLock(const std::string& path, const std::string& holder);
  // The lock of a whole folder, dir/.jamdem.lock: a study writes many files there, and
  // one lock keeps a second study out of all of them. The message names the folder.
  static std::unique_ptr<FileLock> folder(const std::string& dir, const std::string& holder);
  ~FileLock();
  FileLock(const FileLock&) = delete;
  FileLock& operator=(const FileLock&) = delete;

 private:
  FileLock() = default;
  void take(const std::string& lock, const std::string& target, const std::string& busy);
  int fd_ = -1;
};

// The folder of a study (`jamdem figures`, `jamdem accuracy`: --out DIR) claimed before any
// work: its name fits the file system, it is a writable folder (created when missing),
// it is locked (FileLock::folder, held by the returned lock) and every file of files (the
// names the study will write there) passes output_refusal. Throws Error with Exit::BadInput (exit 2)
// with the reason; holder names who else would hold the lock, in its message.
std::unique_ptr<FileLock> claim_output_folder(const std::string& dir, const std::vector<OutputPath>& files,
                                              bool overwrite, const std::string& holder);

}  // namespace jamdem
