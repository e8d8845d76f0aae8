#pragma once
// An HDF5 file built in memory (HDF5's core driver, no backing store) with the user block
// a sealed file's header goes into (driver/base/sealed_file.hpp). The writer then puts the
// bytes on disk with plain POSIX calls (AtomicFile), so a full disk is one failed write()
// with its errno: HDF5 never sees an I/O error, and no file handle is ever left open in the
// library (one it cannot flush breaks its exit).
#include <hdf5.h>

#include <functional>
#include <string>
#include <vector>

namespace jamdem {

// The bytes of the file that fill(f) makes, the first kSealBytes of them zero (the user
// block, which the library leaves out of its image; it is put in front here). Throws std::runtime_error naming `what`;
// the in-memory file is closed on every path.
std::vector<unsigned char> h5_image(const std::function<void(hid_t)>& fill, const std::string& what);

}  // namespace jamdem
