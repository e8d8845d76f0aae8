#include "driver/output/hdf5_out.hpp"

#include "driver/base/atomic_file.hpp"
#include "driver/base/build_info.hpp"

#include <hdf5.h>

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <numeric>
#include <stdexcept>

#include "driver/base/h5.hpp"
#include "driver/base/h5_image.hpp"
#include "driver/base/sealed_file.hpp"
#include "driver/output/quantities.hpp"
#include "driver/output/snapshot.hpp"
#include "kernels/state_hash.hpp"
#include "kernels/step_kernels.hpp"

namespace jamdem {

void write_timeseries(hid_t g, const TimeSeries& ts) {
  auto put = [&](const char* name, const auto& v, const char* unit, const char* meaning) {
    h5::put(g, name, v);
    describe_dataset(g, name, unit, meaning);
  };
  put("step", ts.step, "1", "step of the sample");
  put("time", ts.time, "sqrt(rho d^2 / k_n)", "time of the sample");
  put("kinetic_energy", ts.kinetic_energy, "k_n d^2", "translational + rotational kinetic energy");
  put("potential_energy", ts.potential_energy, "k_n d^2", "sum of 0.5 k_n delta^2 + 0.5 k_t u^t^2 over contacts");
  put("n_contacts", ts.n_contacts, "1", "disk-disk plus disk-wall contacts");
  put("pressure_wall", ts.pressure_wall, "k_n", "mean over the four walls of (sum of -F^n on the wall) / wall length");
}

namespace {

constexpr int kSchemaVersion = 3;

void write_contents(hid_t f, const Scene& scene, const System& s, const TimeSeries& ts, const std::string& summary_json,
                    const ExtraGroups& extra) {
  h5::put_attr<std::int64_t>(f, "schema_version", kSchemaVersion);
  h5::put_attr(f, "engine", "jamdem " JAMDEM_VERSION);
  h5::put_attr(f, "engine_commit", engine_commit());
  h5::put_attr(f, "command_line", command_line());
  h5::put_attr(f, "units", kUnitSystem);
  h5::put_attr(f, "summary", summary_json);
  h5::put_string(f, "scene", scene.resolved_toml());
  describe_dataset(f, "scene", "text", "the resolved scene as TOML, every default filled in");

  write_snapshot_h5(f, take_snapshot(s, scene.measure.rattler_min_contacts));
  {
    h5::Handle g(h5::create_group(f, "timeseries"), H5Gclose, "create group timeseries");
    write_timeseries(g, ts);
  }
  if (extra) extra(f);
  h5::put_attr(f, "status", "complete");
}

}  // namespace

TimeSeries TimeSeries::split_after(std::uint64_t last) {
  const std::size_t k = static_cast<std::size_t>(std::upper_bound(step.begin(), step.end(), last) - step.begin());
  TimeSeries tail;
  zip(*this, tail, [k](auto& from, auto& to) {
    to.assign(from.begin() + static_cast<std::ptrdiff_t>(k), from.end());
    from.resize(k);
  });
  return tail;
}

void TimeSeries::append(const TimeSeries& o) {
  zip(*this, o, [](auto& to, const auto& from) { to.insert(to.end(), from.begin(), from.end()); });
}

void write_run_h5(const std::string& path, const Scene& scene, const System& s, const TimeSeries& ts,
                  const std::string& summary_json, const ExtraGroups& extra, const ExtraGroups& last) {
  H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);  // errors are reported by us, once
  // Built in memory and sealed (driver/base/sealed_file.hpp), then put in place with POSIX
  // calls: a full disk is a failed write with its errno, and no HDF5 handle stays open.
  std::vector<unsigned char> image = h5_image(
      [&](hid_t f) {
        write_contents(f, scene, s, ts, summary_json, extra);
        if (last) last(f);
      },
      "the output file " + path);
  seal_image(image, "run", kSchemaVersion);
  try {
    AtomicFile out(path, ".partial");
    out.write(std::string_view(reinterpret_cast<const char*>(image.data()), image.size()));
    out.commit();
  } catch (const AtomicWriteError& e) {
    throw std::runtime_error(path + ": the output file was not written: " + e.what());
  }
}

}  // namespace jamdem
