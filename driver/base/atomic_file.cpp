#include "driver/base/atomic_file.hpp"

#include <fcntl.h>
#include <unistd.h>

#include <cstring>
#include <filesystem>

namespace jamdem {

namespace {

std::string with_errno(const std::string& what, int e) { return e ? what + ": " + std::strerror(e) : what; }

void fsync_path(const std::string& path) {
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) throw AtomicWriteError("cannot reopen " + path + " to flush it to disk", errno);
  if (::fsync(fd) != 0) {
    const int e = errno;
    ::close(fd);
    throw AtomicWriteError("cannot flush " + path + " to disk", e);
  }
  ::close(fd);
}

}  // namespace

AtomicWriteError::AtomicWriteError(const std::string& what, int error)
    : Error(with_errno(what, error), Exit::Failed), error_(error) {}

AtomicFile::AtomicFile(std::string path, std::string suffix) : path_(std::move(path)), temp_(path_ + suffix) {
  std::error_code ec;
  std::filesystem::remove(temp_, ec);  // what an earlier, interrupted write left
}

AtomicFile::~AtomicFile() {
  if (done_) return;
  std::error_code ec;
  std::filesystem::remove(temp_, ec);
}

void AtomicFile::write(std::string_view bytes) {
  const int fd = ::open(temp_.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0) throw AtomicWriteError("cannot create " + temp_, errno);
  std::size_t at = 0;
  while (at < bytes.size()) {
    const ssize_t w = ::write(fd, bytes.data() + at, bytes.size() - at);
    if (w < 0 && errno == EINTR) continue;
    if (w <= 0) {
      const int e = w < 0 ? errno : ENOSPC;
      ::close(fd);
      throw AtomicWriteError("cannot write " + temp_, e);
    }
    at += static_cast<std::size_t>(w);
  }
  if (::fsync(fd) != 0) {
    const int e = errno;
    ::close(fd);
    throw AtomicWriteError("cannot flush " + temp_ + " to disk", e);
  }
  if (::close(fd) != 0) throw AtomicWriteError("cannot close " + temp_, errno);
  synced_ = true;
}

void AtomicFile::commit() {
  if (!synced_) fsync_path(temp_);  // written by another writer (HDF5, the plot script)
  std::error_code ec;
  std::filesystem::rename(temp_, path_, ec);
  if (ec) throw AtomicWriteError("cannot rename " + temp_ + " to " + path_ + ": " + ec.message(), 0);
  done_ = true;
  const auto dir = std::filesystem::absolute(path_).parent_path();
  fsync_directory(dir.string());
}

void write_file_atomic(const std::string& path, std::string_view bytes) {
  AtomicFile f(path);
  f.write(bytes);
  f.commit();
}

void fsync_directory(const std::string& dir) {
  const int fd = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (fd < 0) return;
  ::fsync(fd);
  ::close(fd);
}

}  // namespace jamdem
