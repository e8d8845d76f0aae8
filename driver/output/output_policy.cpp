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

#include "driver/base/sealed_file.hpp"

namespace jamdem {

namespace fs = std::filesystem;

namespace {

// The PNG at path carries the text chunk Software = "jamdem..." (the plot scripts write it),
// found among the chunks before the image data (read at most 64 KiB).
bool jamdem_png(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::string b(64 * 1024, '\0');
  in.read(b.data(), static_cast<std::streamsize>(b.size()));
  b.resize(static_cast<std::size_t>(in.gcount()));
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

bool same_file(const std::string& a, const std::string& b) {
  std::error_code ec;
  return fs::exists(a, ec) && fs::exists(b, ec) && fs::equivalent(a, b, ec);
}

std::string describe(const std::string& path, const std::string& kind) {
  if (kind == "png") return "not a picture jamdem drew";
  try {
    const SealHeader h = read_seal_header(path);
    return "a jamdem " + h.kind + " file, not a " + kind + " file";
  } catch (const SealError&) {
    return "not a file jamdem wrote";
  }
}

}  // namespace

std::string output_refusal(const OutputPath& out, const std::vector<std::string>& inputs, bool overwrite) {
  if (out.path.empty()) return "";
  const std::string where = out.what + " " + out.path + ": ";
  const fs::path p = fs::absolute(out.path);
  if (p.filename().string().size() > NAME_MAX) return where + "the file name is longer than the file system allows";
  const fs::path dir = p.parent_path();
  std::error_code ec;
  if (!fs::is_directory(dir, ec) || ::access(dir.c_str(), W_OK) != 0)
    return where + "the folder " + dir.string() + " does not exist or is not writable";
  if (overwrite) return "";
  const std::string flag = " (--overwrite replaces it)";
  for (const std::string& in : inputs)
    if (!in.empty() && same_file(out.path, in)) return where + "it is an input of this run" + flag;
  if (!fs::exists(p, ec)) return "";
  if (!fs::is_regular_file(p, ec)) return where + "not a regular file" + flag;
  const bool ours = out.kind == "png" ? jamdem_png(p.string()) : [&] {
    try {
      return read_seal_header(p.string()).kind == out.kind;
    } catch (const SealError&) {
      return false;
    }
  }();
  if (ours) return "";
  return where + "a file is there that jamdem would replace: " + describe(p.string(), out.kind) + flag;
}

FileLock::FileLock(const std::string& path, const std::string& holder) {
  const std::string lock = path + ".lock";
  fd_ = ::open(lock.c_str(), O_CREAT | O_RDWR | O_CLOEXEC, 0644);
  if (fd_ < 0)
    throw std::runtime_error("cannot write next to " + path + " (" + lock + ": " + std::strerror(errno) + ")");
  if (::flock(fd_, LOCK_EX | LOCK_NB) != 0) {
    ::close(fd_);
    fd_ = -1;
    throw std::runtime_error(path + " is being written by " + holder + " (it holds " + lock +
                             "); wait for it or write elsewhere");
  }
}

FileLock::~FileLock() {
  if (fd_ < 0) return;
  ::flock(fd_, LOCK_UN);
  ::close(fd_);
}

}  // namespace jamdem
