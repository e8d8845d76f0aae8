#include "driver/output/output_policy.hpp"

#include <fcntl.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <climits>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <stdexcept>

#include "driver/base/errors.hpp"
#include "driver/base/sealed_file.hpp"
#include "driver/output/trajectory.hpp"

namespace jamdem {

namespace fs = std::filesystem;

namespace {

// The first bytes of path (at most n); empty when it cannot be read.
std::string head(const std::string& path, std::size_t n) {
  std::ifstream in(path, std::ios::binary);
  std::string b(n, '\0');
  in.read(b.data(), static_cast<std::streamsize>(b.size()));
  b.resize(static_cast<std::size_t>(in.gcount()));
  return b;
}

// The PNG at path carries the text chunk Software = "jamdem..." (the plot scripts write it),
// found among the chunks before the image data (read at most 64 KiB).
bool jamdem_png(const std::string& path) {
  const std::string b = head(path, 64 * 1024);
  if (b.compare(0, 8, "\x89PNG\r\n\x1a\n") != 0) return false;
  for (std::size_t at = 8; at + 8 <= b.size();) {
    const auto* p = reinterpret_cast<const unsigned char*>(b.data() + at);
    const std::size_t len = (std::size_t{p[0]} << 24) | (std::size_t{p[1]} << 16) | (std::size_t{p[2]} << 8) | p[3];
    const std::string type = b.substr(at + 4, 4);
    if (type == "IDAT" || type == "IEND" || at + 12 + len > b.size()) return false;
    if (type == "tEXt" && b.compare(at + 8, 15, std::string("Software\0jamdem", 15)) == 0) return true;
    at += 12 + len;
  }
  return false;
}

// The SVG at path names jamdem as its creator in its metadata (matplotlib's
// metadata={"Creator": ...}: <dc:creator><cc:Agent><dc:title>jamdem ...), which comes
// before any drawing (read at most 8 KiB).
bool jamdem_svg(const std::string& path) {
  const std::string b = head(path, 8 * 1024);
  if (b.rfind("<?xml", 0) != 0 && b.rfind("<svg", 0) != 0) return false;
  const auto creator = b.find("<dc:creator>");
  if (creator == std::string::npos) return false;
  const auto title = b.find("<dc:title>", creator);
  const auto end = b.find("</dc:creator>", creator);
  return title != std::string::npos && title < end && b.compare(title + 10, 6, "jamdem") == 0;
}

bool text_kind(const std::string& kind) { return kind == "csv" || kind == "toml" || kind == "md" || kind == "xdmf"; }

// Markdown and XML (the XDMF sidecar) take the marker as a comment: <!-- ... -->.
bool xml_comment_kind(const std::string& kind) { return kind == "md" || kind == "xdmf"; }

bool dump_kind(const std::string& kind) { return kind == "dump" || kind == "dump_contacts"; }

// The text file at path begins with jamdem's first line for its kind (text_marker).
bool jamdem_text(const std::string& path, const std::string& kind) {
  const std::string marker = text_marker(kind, "");
  const std::string lead = marker.substr(0, marker.find("jamdem ") + 7);  // up to the writer's name
  return head(path, lead.size()) == lead;
}

bool same_file(const std::string& a, const std::string& b) {
  std::error_code ec;
  return fs::exists(a, ec) && fs::exists(b, ec) && fs::equivalent(a, b, ec);
}

std::string describe(const std::string& path, const std::string& kind) {
  if (kind == "png" || kind == "svg") return "not a picture jamdem drew";
  if (text_kind(kind))
    return std::string("not a file jamdem wrote (its first line is not ") +
           (xml_comment_kind(kind) ? "<!-- written by jamdem ... -->" : "# written by jamdem ...") + ")";
  if (dump_kind(kind)) return "not a dump jamdem wrote (its first frame's header lines are not jamdem's)";
  try {
    const SealHeader h = read_seal_header(path);
    return "a jamdem " + h.kind + " file, not a " + kind + " file";
  } catch (const SealError&) {
    return "not a file jamdem wrote";
  }
}

}  // namespace

std::string text_marker(const std::string& kind, const std::string& writer) {
  if (xml_comment_kind(kind)) return "<!-- written by jamdem " + writer + " -->\n";
  return "# written by jamdem " + writer + "\n";
}

bool jamdem_file(const std::string& path, const std::string& kind) {
  std::error_code ec;
  if (!fs::is_regular_file(path, ec)) return false;
  if (kind == "png") return jamdem_png(path);
  if (kind == "svg") return jamdem_svg(path);
  if (text_kind(kind)) return jamdem_text(path, kind);
  if (dump_kind(kind)) return jamdem_dump(path, kind);
  try {
    return read_seal_header(path).kind == kind;
  } catch (const SealError&) {
    return false;
  }
}

std::string output_refusal(const OutputPath& out, const std::vector<std::string>& inputs, bool overwrite) {
  if (out.path.empty()) return "";
  const std::string where = out.what + " " + out.path + ": ";
  const fs::path p = fs::absolute(out.path);
  if (p.filename().string().size() > NAME_MAX || p.string().size() >= PATH_MAX)
    return where + "the file name is longer than the file system allows";
  const fs::path dir = p.parent_path();
  std::error_code ec;
  if (!fs::is_directory(dir, ec) || ::access(dir.c_str(), W_OK) != 0)
    return where + "the folder " + dir.string() + " does not exist or is not writable";
  // a file is renamed over what is there; a folder cannot be, and is not jamdem's to remove
  if (fs::is_directory(fs::symlink_status(p, ec)))
    return where + "a folder is there, which jamdem never replaces (remove it or write elsewhere)";
  if (overwrite) return "";
  const std::string flag = " (--overwrite replaces it)";
  for (const std::string& in : inputs)
    if (!in.empty() && same_file(out.path, in)) return where + "it is an input of this run" + flag;
  if (!fs::exists(p, ec)) return "";
  if (!fs::is_regular_file(p, ec)) return where + "not a regular file" + flag;
  if (jamdem_file(p.string(), out.kind)) return "";
  return where + "a file is there that jamdem would replace: " + describe(p.string(), out.kind) + flag;
}

void FileLock::take(const std::string& lock, const std::string& target, const std::string& busy) {
  fd_ = ::open(lock.c_str(), O_CREAT | O_RDWR | O_CLOEXEC, 0644);
  if (fd_ < 0)
    throw std::runtime_error("cannot write next to " + target + " (" + lock + ": " + std::strerror(errno) + ")");
  if (::flock(fd_, LOCK_EX | LOCK_NB) != 0) {
    ::close(fd_);
    fd_ = -1;
    throw std::runtime_error(busy);
  }
}

FileLock::FileLock(const std::string& path, const std::string& holder) {
  const std::string lock = path + ".lock";
  take(lock, path,
       path + " is being written by " + holder + " (it holds " + lock + "); wait for it or write elsewhere");
}

std::unique_ptr<FileLock> FileLock::folder(const std::string& dir, const std::string& holder) {
  std::unique_ptr<FileLock> l(new FileLock);
  const std::string lock = (fs::path(dir) / ".jamdem.lock").string();
  l->take(lock, dir,
          "the folder " + dir + " is being written by " + holder + " (it holds " + lock +
              "); wait for it or give another --out");
  return l;
}

FileLock::~FileLock() {
  if (fd_ < 0) return;
  ::flock(fd_, LOCK_UN);
  ::close(fd_);
}

namespace {

// A refusal of the output policy: bad input (exit 2), before any work.
class BadOutput : public Error {
 public:
  explicit BadOutput(const std::string& what) : Error(what, Exit::BadInput) {}
};

}  // namespace

std::unique_ptr<FileLock> claim_output_folder(const std::string& dir, const std::vector<OutputPath>& files,
                                              bool overwrite, const std::string& holder) {
  const std::string where = "--out " + dir + ": ";
  const fs::path abs = fs::absolute(dir);
  for (const auto& part : abs)
    if (part.string().size() > NAME_MAX)
      throw BadOutput(where + "the folder name is longer than the file system allows");
  if (abs.string().size() >= PATH_MAX) throw BadOutput(where + "the path is longer than the file system allows");
  std::error_code ec;
  if (fs::exists(abs, ec)) {
    if (!fs::is_directory(abs, ec)) throw BadOutput(where + "not a folder (a file of that name is there)");
    if (::access(abs.c_str(), W_OK | X_OK) != 0) throw BadOutput(where + "the folder is not writable");
  } else {
    fs::create_directories(abs, ec);
    if (ec) throw BadOutput(where + "cannot create the folder: " + ec.message());
  }
  std::unique_ptr<FileLock> lock;
  try {
    lock = FileLock::folder(dir, holder);
  } catch (const std::runtime_error& e) {
    throw BadOutput(e.what());
  }
  for (const OutputPath& f : files)
    if (const std::string why = output_refusal(f, {}, overwrite); !why.empty()) throw BadOutput(why);
  return lock;
}

}  // namespace jamdem
