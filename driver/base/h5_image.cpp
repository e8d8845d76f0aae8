#include "driver/base/h5_image.hpp"

#include <atomic>
#include <stdexcept>

#include "driver/base/sealed_file.hpp"

namespace jamdem {

std::vector<unsigned char> h5_image(const std::function<void(hid_t)>& fill, const std::string& what) {
  const hid_t fapl = H5Pcreate(H5P_FILE_ACCESS);
  H5Pset_fapl_core(fapl, 1 << 20, 0);
  const hid_t fcpl = H5Pcreate(H5P_FILE_CREATE);
  H5Pset_userblock(fcpl, kSealBytes);
  // A name of its own: HDF5 (thread-safe in Debian's build) refuses a second in-memory file
  // of one name, and the tasks of a sweep write from several threads at once.
  static std::atomic<std::uint64_t> images{0};
  const std::string name = "jamdem-image-" + std::to_string(images++);
  const hid_t f = H5Fcreate(name.c_str(), H5F_ACC_TRUNC, fcpl, fapl);
  H5Pclose(fcpl);
  H5Pclose(fapl);
  if (f < 0) throw std::runtime_error("cannot create " + what + " in memory");
  std::vector<unsigned char> image;
  try {
    fill(f);
    if (H5Fflush(f, H5F_SCOPE_GLOBAL) < 0) throw std::runtime_error("cannot build " + what + " in memory");
    // The image starts at the superblock: the user block is not in it, so it goes in front
    // (libhdf5 finds the superblock at offset kSealBytes, where the file says it is).
    const ssize_t size = H5Fget_file_image(f, nullptr, 0);
    if (size <= 0) throw std::runtime_error("cannot build " + what + " in memory");
    image.resize(kSealBytes + static_cast<std::size_t>(size));
    if (H5Fget_file_image(f, image.data() + kSealBytes, static_cast<std::size_t>(size)) != size)
      throw std::runtime_error("cannot copy " + what + " from memory");
  } catch (...) {
    H5Fclose(f);
    throw;
  }
  H5Fclose(f);
  return image;
}

}  // namespace jamdem
