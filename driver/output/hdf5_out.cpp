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
#include "kernels/state_hash.hpp"
#include "kernels/step_kernels.hpp"

namespace jamdem {

namespace {

constexpr int kSchemaVersion = 3;

void write_contents(hid_t f, const Scene& scene, const System& s, const TimeSeries& ts, const std::string& summary_json,
                    const ExtraGroups& extra) {
  h5::put_attr<std::int64_t>(f, "schema_version", kSchemaVersion);
  h5::put_attr(f, "engine", "jamdem " JAMDEM_VERSION);
  h5::put_attr(f, "engine_commit", engine_commit());
  h5::put_attr(f, "summary", summary_json);
  h5::put_string(f, "scene", scene.resolved_toml());

  // /state in id order
  const Particles& p = s.p;
  std::vector<std::uint32_t> order(p.n);
  std::iota(order.begin(), order.end(), 0u);
  std::sort(order.begin(), order.end(), [&](auto a, auto b) { return p.id[a] < p.id[b]; });
  auto pick = [&](const AlignedVector<double>& a) {
    std::vector<double> v(p.n);
    for (std::size_t k = 0; k < p.n; ++k) v[k] = a[order[k]];
    return v;
  };
  {
    const hid_t g = h5::create_group(f, "state");
    std::vector<std::uint32_t> ids(p.n);
    for (std::size_t k = 0; k < p.n; ++k) ids[k] = p.id[order[k]];
    h5::put(g, "id", ids);
    h5::put(g, "x", pick(p.x));
    h5::put(g, "y", pick(p.y));
    h5::put(g, "vx", pick(p.vx));
    h5::put(g, "vy", pick(p.vy));
    h5::put(g, "theta", pick(p.theta));
    h5::put(g, "omega", pick(p.omega));
    h5::put(g, "diameter", pick(p.diameter));
    h5::put(g, "box", std::vector<double>{s.box.xlo, s.box.xhi, s.box.ylo, s.box.yhi});
    h5::put_attr<std::uint64_t>(g, "step", s.step);
    h5::put_attr<double>(g, "time", s.time());
    h5::put_attr(g, "state_hash", hash_hex(state_hash(s)));
    H5Gclose(g);
  }
  // /contacts at the final state; the wall partner j is -1 - wall (left, right, bottom, top)
  {
    std::vector<std::int64_t> ci, cj;
    std::vector<double> fn, ft, ut;
    LawResult<double> r;  // dt = 0: the forces implied by the stored u^t
    for (std::size_t k = 0; k < s.nl.size(); ++k) {
      if (!kernels::observe_pair(s, k, r)) continue;
      ci.push_back(p.id[s.nl.i[k]]);
      cj.push_back(p.id[s.nl.j[k]]);
      fn.push_back(r.fn);
      ft.push_back(r.ft);
      ut.push_back(s.variant.friction ? s.nl.ut[k] : 0.0);
    }
    for (std::size_t i = 0; i < p.n; ++i)
      for (int w = 0; w < kNumWalls; ++w) {
        if (!kernels::observe_wall(s, i, w, r)) continue;
        ci.push_back(p.id[i]);
        cj.push_back(-1 - w);
        fn.push_back(r.fn);
        ft.push_back(r.ft);
        ut.push_back(s.variant.friction ? s.wall.ut[w][i] : 0.0);
      }
    const hid_t g = h5::create_group(f, "contacts");
    h5::put(g, "i", ci);
    h5::put(g, "j", cj);
    h5::put(g, "fn", fn);
    h5::put(g, "ft", ft);
    h5::put(g, "ut", ut);
    H5Gclose(g);
  }
  {
    const hid_t g = h5::create_group(f, "timeseries");
    h5::put(g, "step", ts.step);
    h5::put(g, "time", ts.time);
    h5::put(g, "kinetic_energy", ts.kinetic_energy);
    h5::put(g, "potential_energy", ts.potential_energy);
    h5::put(g, "n_contacts", ts.n_contacts);
    h5::put(g, "pressure_wall", ts.pressure_wall);
    H5Gclose(g);
  }
  if (extra) extra(f);
  h5::put_attr(f, "status", "complete");
}

}  // namespace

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
