#include "driver/run/run_guard.hpp"

#include <hdf5.h>

#include <cstdio>
#include <filesystem>
#include <iostream>

#include "driver/base/atomic_file.hpp"
#include "driver/scene/check.hpp"
#include "driver/base/h5.hpp"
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
  copy_without_history(good_, s);  // an aborted file holds no history hash (the list's u^t)
  have_good_ = true;
}

int RunGuard::abort(const std::string& kind, const std::string& message, std::uint64_t step, const std::string& out,
                    const Scene& scene, const TimeSeries& ts) const {
  std::cerr << "jamdem: error: run aborted (" << kind << " guard) at step " << step << ": " << message << "\n";
  if (out.empty()) return 3;
  if (!have_good_) {
    std::cerr << "jamdem: " << (lim_.enabled ? "no state passed the guards" : "the guards are off (--no-guards)")
              << "; no output file was written to " << out << "\n";
    return 3;
  }
  try {
    write_aborted_h5(out, scene, good_, ts, kind, message, step);
    std::cerr << "jamdem: the last good state (step " << good_.step << ") is in " << out
              << ", marked aborted (status = \"aborted\")\n";
  } catch (const std::exception& e) {
    std::cerr << "jamdem: error: " << e.what() << "\n";
  }
  return 3;
}

void write_aborted_h5(const std::string& path, const Scene& scene, const System& good, const TimeSeries& ts,
                      const std::string& kind, const std::string& reason, std::uint64_t abort_step,
                      const std::string& status) {
  const std::string summary = "{\"status\":\"" + status + "\",\"abort_step\":" + std::to_string(abort_step) +
                              ",\"state_step\":" + std::to_string(good.step) + ",\"state_hash\":\"" +
                              hash_hex(state_hash(good)) + "\"}";
  write_run_h5(path, scene, good, ts, summary, {}, [&](hid_t f) {
    h5::put_attr(f, "status", status);
    h5::put_attr(f, "abort_kind", kind);
    h5::put_attr(f, "abort_reason", reason);
    h5::put_attr<std::uint64_t>(f, "abort_step", abort_step);
  });
}

}  // namespace jamdem
