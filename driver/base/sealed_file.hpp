#pragma once
// Files jamdem can verify on their raw bytes before any parser reads them. A sealed file
// begins with a header of kSealBytes bytes (HDF5's user block, which libhdf5, h5py and the
// HDF5 tools skip):
//   jamdem <kind>\n  schema <n>\n  bytes <length of what follows the header>\n
//   checksum <16 hex digits: hash64 of what follows the header>\n
// and zeros to kSealBytes. A reader checks the header, the length and the checksum on the
// bytes as they are on disk; only a file that passes is handed to libhdf5, so a flipped bit
// or a truncation anywhere is a clear refusal, never a parse of a damaged file (libhdf5
// can crash or loop on one). The kind also tells jamdem's own files apart from others
// before one is replaced.
#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "driver/base/errors.hpp"
#include "kernels/word_hash.hpp"

namespace jamdem {

inline constexpr std::size_t kSealBytes = 512;  // the HDF5 user block (a power of two >= 512)

// The checksum of a sealed file and of a checkpoint's contents (Bag::checksum): the word
// hash of kernels/word_hash.hpp over 8-byte little-endian words.
struct Hash64 : WordHash<31> {
  // The whole 8-byte words of p, then the tail (zero-padded) as one more word.
  void bytes(const unsigned char* p, std::size_t n);
};
inline std::uint64_t hash64(const unsigned char* p, std::size_t n) {
  Hash64 hs;
  hs.bytes(p, n);
  return hs.h;
}

// The header of a sealed file, as read.
struct SealHeader {
  std::string kind;  // "checkpoint", "run", "sweep"
  std::int64_t schema = 0;
  std::uint64_t bytes = 0, checksum = 0;
};

// Writes the header into the first kSealBytes of image (which the writer left as zeros:
// the HDF5 user block it reserved).
void seal_image(std::vector<unsigned char>& image, std::string_view kind, std::int64_t schema);
// The same for a file on disk (written with the user block reserved), in place.
void seal_file(const std::string& path, std::string_view kind, std::int64_t schema);

// A sealed file that is not whole (the reason says how), or not of the kind expected.
class SealError : public Error {
 public:
  explicit SealError(const std::string& what) : Error(what, Exit::BadInput) {}
};

// Reads path's header (none: SealError "no jamdem header"); a non-regular file is refused
// without reading it.
SealHeader read_seal_header(const std::string& path);
// Verifies path: a regular file, its header of this kind, its length and its checksum over
// the bytes after the header (read in bounded chunks). Returns the header; throws SealError.
SealHeader verify_sealed(const std::string& path, std::string_view kind);

}  // namespace jamdem
