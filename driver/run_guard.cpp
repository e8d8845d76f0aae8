#include "driver/run_guard.hpp"

#include <hdf5.h>

#include <cstdio>
#include <filesystem>
#include <iostream>

#include "driver/check.hpp"
#include "kernels/state_hash.hpp"

namespace jamdem {

int refuse_unstable_dt(const Scene& scene, const System& s, bool force) {
  const SceneStability st = scene_stability(scene, s, true);
  const auto msg = dt_refusal(scene, st);
  if (!msg) return 0;
  std::cerr << "jamdem: " << (force ? "warning (--force): " : "error: ") << *msg << "\n";
  return force ? 0 : 2;
}

void RunGuard::keep(const System& s) {
  if (!lim_.enabled) return;
  good_ = s;
  have_good_ = true;
}

int RunGuard::abort(const std::string& kind, const std::string& message, std::uint64_t step,
                    const RunOptions& opt, const Scene& scene, const TimeSeries& ts) const {
  std::cerr << "jamdem: error: run aborted (" << kind << " guard) at step " << step << ": "
            << message << "\n";
  if (opt.out.empty()) return 3;
  if (!have_good_) {
    std::cerr << "jamdem: " << (lim_.enabled ? "no state passed the guards" : "the guards are off (--no-guards)")
              << "; no output file was written to " << opt.out << "\n";
    return 3;
  }
  try {
    write_aborted_h5(opt.out, scene, good_, ts, kind, message, step);
    std::cerr << "jamdem: the last good state (step " << good_.step << ") is in " << opt.out
              << ", marked aborted (status = \"aborted\")\n";
  } catch (const std::exception& e) {
    std::cerr << "jamdem: error: " << e.what() << "\n";
  }
  return 3;
}

namespace {

void set_string_attr(hid_t loc, const char* name, const std::string& value) {
  if (H5Aexists(loc, name) > 0) H5Adelete(loc, name);
  const hid_t type = H5Tcopy(H5T_C_S1);
  H5Tset_size(type, H5T_VARIABLE);
  H5Tset_cset(type, H5T_CSET_UTF8);
  const hid_t space = H5Screate(H5S_SCALAR);
  const hid_t a = H5Acreate2(loc, name, type, space, H5P_DEFAULT, H5P_DEFAULT);
  const char* p = value.c_str();
  const bool ok = a >= 0 && H5Awrite(a, type, &p) >= 0;
  if (a >= 0) H5Aclose(a);
  H5Sclose(space);
  H5Tclose(type);
  if (!ok) throw std::runtime_error(std::string("HDF5: cannot write attribute ") + name);
}

}  // namespace

void write_aborted_h5(const std::string& path, const Scene& scene, const System& good,
                      const TimeSeries& ts, const std::string& kind, const std::string& reason,
                      std::uint64_t abort_step) {
  const std::string tmp = path + ".aborted";
  const std::string summary = "{\"status\":\"aborted\",\"abort_step\":" + std::to_string(abort_step) +
                              ",\"state_step\":" + std::to_string(good.step) +
                              ",\"state_hash\":\"" + hash_hex(state_hash(good)) + "\"}";
  write_run_h5(tmp, scene, good, ts, summary);
  const hid_t f = H5Fopen(tmp.c_str(), H5F_ACC_RDWR, H5P_DEFAULT);
  if (f < 0) throw std::runtime_error(tmp + ": cannot reopen to mark it aborted");
  try {
    set_string_attr(f, "status", "aborted");
    set_string_attr(f, "abort_kind", kind);
    set_string_attr(f, "abort_reason", reason);
    const hid_t space = H5Screate(H5S_SCALAR);
    const hid_t a = H5Acreate2(f, "abort_step", H5T_NATIVE_UINT64, space, H5P_DEFAULT, H5P_DEFAULT);
    if (a < 0 || H5Awrite(a, H5T_NATIVE_UINT64, &abort_step) < 0)
      throw std::runtime_error("HDF5: cannot write attribute abort_step");
    H5Aclose(a);
    H5Sclose(space);
  } catch (...) {
    H5Fclose(f);
    std::remove(tmp.c_str());
    throw;
  }
  H5Fclose(f);
  std::error_code ec;
  std::filesystem::rename(tmp, path, ec);
  if (ec) {
    std::remove(tmp.c_str());
    throw std::runtime_error(path + ": cannot rename the aborted output into place: " + ec.message());
  }
}

}  // namespace jamdem
