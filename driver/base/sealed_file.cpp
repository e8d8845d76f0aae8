#include "driver/base/sealed_file.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cinttypes>
#include <cstdio>
#include <cstring>
#include <sstream>

namespace jamdem {

namespace {

std::string header_text(std::string_view kind, std::int64_t schema, std::uint64_t bytes, std::uint64_t sum) {
  char b[kSealBytes];
  const int n =
      std::snprintf(b, sizeof b, "jamdem %.*s\nschema %" PRId64 "\nbytes %" PRIu64 "\nchecksum %016" PRIx64 "\n",
                    static_cast<int>(kind.size()), kind.data(), schema, bytes, sum);
  return std::string(b, static_cast<std::size_t>(n));
}

// An open file descriptor that closes itself.
struct Fd {
  int fd;
  ~Fd() {
    if (fd >= 0) ::close(fd);
  }
};

std::string errno_text() { return std::strerror(errno); }

// Opens path for reading, refusing what is not a regular file (a FIFO or a device would
// block or never end).
int open_regular(const std::string& path, int flags, off_t* size) {
  const int fd = ::open(path.c_str(), flags | O_CLOEXEC | O_NONBLOCK);
  if (fd < 0) throw SealError(path + ": cannot open it (" + errno_text() + ")");
  struct stat st {};
  if (::fstat(fd, &st) != 0 || !S_ISREG(st.st_mode)) {
    ::close(fd);
    throw SealError(path + ": not a regular file");
  }
  *size = st.st_size;
  return fd;
}

// The hash of the bytes from kSealBytes to the end, read in chunks.
std::uint64_t hash_after_header(int fd, const std::string& path, std::uint64_t* bytes) {
  std::vector<unsigned char> buf(1 << 20);
  std::uint64_t n = 0;
  std::size_t have = 0;  // bytes kept from the last chunk (words straddle chunks)
  off_t at = kSealBytes;
  Hash64 hs;
  for (;;) {
    const ssize_t got = ::pread(fd, buf.data() + have, buf.size() - have, at);
    if (got < 0) throw SealError(path + ": cannot read it (" + errno_text() + ")");
    if (got == 0) break;
    at += got;
    n += static_cast<std::uint64_t>(got);
    const std::size_t total = have + static_cast<std::size_t>(got), whole = total / 8 * 8;
    for (std::size_t k = 0; k < whole; k += 8) {
      std::uint64_t w;
      std::memcpy(&w, buf.data() + k, 8);
      hs.word(w);
    }
    have = total - whole;
    std::memmove(buf.data(), buf.data() + whole, have);
  }
  hs.bytes(buf.data(), have);  // fewer than 8 left: the tail word
  *bytes = n;
  return hs.h;
}

SealHeader parse_header(const unsigned char* p, std::size_t n, const std::string& path) {
  const std::string text(reinterpret_cast<const char*>(p), n);
  const auto end = text.find('\0');
  const std::string lines = text.substr(0, end);
  if (text.compare(0, 7, "jamdem ") != 0) throw SealError(path + ": no jamdem header (not a file jamdem wrote)");
  if (end == std::string::npos || text.find_first_not_of('\0', end) != std::string::npos)
    throw SealError(path + ": truncated or corrupted: its jamdem header is damaged");
  SealHeader h;
  std::istringstream in(lines);
  std::string word, sum;
  if (!(in >> word >> h.kind) || !(in >> word) || word != "schema" || !(in >> h.schema) || !(in >> word) ||
      word != "bytes" || !(in >> h.bytes) || !(in >> word) || word != "checksum" || !(in >> sum) || sum.size() != 16 ||
      sum.find_first_not_of("0123456789abcdef") != std::string::npos)
    throw SealError(path + ": truncated or corrupted: its jamdem header is damaged");
  h.checksum = std::strtoull(sum.c_str(), nullptr, 16);
  if (lines != header_text(h.kind, h.schema, h.bytes, h.checksum))
    throw SealError(path + ": truncated or corrupted: its jamdem header is damaged");
  return h;
}

}  // namespace

void Hash64::bytes(const unsigned char* p, std::size_t n) {
  std::size_t k = 0;
  for (; k + 8 <= n; k += 8) {
    std::uint64_t w;
    std::memcpy(&w, p + k, 8);
    word(w);
  }
  std::uint64_t tail = 0;
  for (std::size_t b = 0; k + b < n; ++b) tail |= std::uint64_t{p[k + b]} << (8 * b);
  word(tail);
}

void seal_image(std::vector<unsigned char>& image, std::string_view kind, std::int64_t schema) {
  if (image.size() < kSealBytes) throw SealError("a sealed image is shorter than its header");
  const std::uint64_t n = image.size() - kSealBytes;
  const std::string h = header_text(kind, schema, n, hash64(image.data() + kSealBytes, n));
  std::memset(image.data(), 0, kSealBytes);
  std::memcpy(image.data(), h.data(), h.size());
}

void seal_file(const std::string& path, std::string_view kind, std::int64_t schema) {
  off_t size = 0;
  Fd f{open_regular(path, O_RDWR, &size)};
  if (size < static_cast<off_t>(kSealBytes)) throw SealError(path + ": shorter than its header");
  std::uint64_t n = 0;
  const std::uint64_t sum = hash_after_header(f.fd, path, &n);
  std::vector<char> block(kSealBytes, '\0');
  const std::string h = header_text(kind, schema, n, sum);
  std::memcpy(block.data(), h.data(), h.size());
  if (::pwrite(f.fd, block.data(), block.size(), 0) != static_cast<ssize_t>(block.size()))
    throw SealError(path + ": cannot write its header (" + errno_text() + ")");
}

namespace {

// The header of the open file fd of size bytes.
SealHeader header_of(int fd, off_t size, const std::string& path) {
  if (size < static_cast<off_t>(kSealBytes))
    throw SealError(path + (size < 7 ? ": no jamdem header (not a file jamdem wrote)"
                                     : ": truncated or corrupted: shorter than its jamdem header"));
  unsigned char b[kSealBytes];
  if (::pread(fd, b, sizeof b, 0) != static_cast<ssize_t>(sizeof b))
    throw SealError(path + ": cannot read it (" + errno_text() + ")");
  return parse_header(b, sizeof b, path);
}

}  // namespace

SealHeader read_seal_header(const std::string& path) {
  off_t size = 0;
  Fd f{open_regular(path, O_RDONLY, &size)};
  return header_of(f.fd, size, path);
}

SealHeader verify_sealed(const std::string& path, std::string_view kind) {
  off_t size = 0;
  Fd f{open_regular(path, O_RDONLY, &size)};
  const SealHeader h = header_of(f.fd, size, path);
  if (h.kind != kind) throw SealError(path + ": a jamdem " + h.kind + " file, not a " + std::string(kind) + " file");
  const std::uint64_t after = static_cast<std::uint64_t>(size) - kSealBytes;
  if (after != h.bytes)
    throw SealError(path + ": truncated or corrupted: it holds " + std::to_string(after) + " bytes after its header, " +
                    std::to_string(h.bytes) + " were written");
  std::uint64_t n = 0;
  const std::uint64_t sum = hash_after_header(f.fd, path, &n);
  if (n != h.bytes || sum != h.checksum)
    throw SealError(path +
                    ": truncated or corrupted: checksum mismatch over its bytes (the file changed after it was "
                    "written)");
  return h;
}

}  // namespace jamdem
