#include "driver/protocol/protocol_h5.hpp"

#include <map>
#include <string>
#include <utility>
#include <vector>

#include "driver/base/h5.hpp"
#include "driver/protocol/path_quantities.hpp"
#include "driver/protocol/relaxed_quantities.hpp"

namespace jamdem {

namespace {

// One entry per relaxed, measured state: the measurement arrays of docs/hdf5.md, made from
// the declared quantities (driver/protocol/relaxed_quantities.hpp), each with its unit and
// description.
void write_relaxed(hid_t g, const std::vector<const Relaxed*>& rs) {
  put_quantities(g, relaxed_quantities(), rs, kRunH5);
}

// The stored packings of a group's rows: `packings/<row>/state` and `/contacts` for each
// row that kept one. A state already written (the final packing is biaxial row 0) is
// linked, not written again: `written` maps a state's step and hash to its path.
void write_packings(hid_t g, const std::string& group_path, const std::vector<const Relaxed*>& rs,
                    std::map<std::pair<std::uint64_t, std::string>, std::string>& written) {
  bool any = false;
  for (const Relaxed* r : rs) any = any || r->packing;
  if (!any) return;
  h5::Handle pg(h5::create_group(g, "packings"), H5Gclose, "create group packings");
  h5::put_attr(pg, "description",
               "the state and contact network of each row's relaxed packing, one group per row (its number)");
  for (std::size_t k = 0; k < rs.size(); ++k) {
    const Snapshot* snap = rs[k]->packing.get();
    if (!snap) continue;
    const std::string name = std::to_string(k);
    const std::string path = group_path + "/packings/" + name;
    const auto key = std::make_pair(snap->step, snap->hash);
    if (auto it = written.find(key); it != written.end()) {
      if (H5Lcreate_hard(pg, it->second.c_str(), pg, name.c_str(), H5P_DEFAULT, H5P_DEFAULT) < 0)
        throw h5::Error("HDF5: cannot link " + path);
      continue;
    }
    h5::Handle row(h5::create_group(pg, name.c_str()), H5Gclose, "create group " + path);
    write_snapshot_h5(row, *snap);
    written.emplace(key, path);
  }
}

template <class T>
std::vector<const T*> pointers(const std::vector<T>& v) {
  std::vector<const T*> p;
  for (const T& x : v) p.push_back(&x);
  return p;
}

}  // namespace

void write_protocol_h5(hid_t f, const Scene& scene, const ProtocolResult& r) {
  h5::put_attr(f, "protocol", kind_name(scene.protocol.kind));
  std::map<std::pair<std::uint64_t, std::string>, std::string> written;
  if (H5Lexists(f, "timeseries", H5P_DEFAULT) > 0) {  // (a file of measurements only has none)
    h5::Handle ts(H5Gopen2(f, "timeseries", H5P_DEFAULT), H5Gclose, "open group timeseries");
    const bool branched = r.branch_step != ProtocolResult::kNoBranch;
    h5::put_attr(ts, "path",
                 branched ? "the compaction up to branch_step, then the relaxation of the fork made there, which "
                            "became the run's state, then the rest of the main path (biaxial test)"
                          : "the run's main path: compaction, the relaxation of its state, the biaxial test");
    if (branched) h5::put_attr<std::uint64_t>(ts, "branch_step", r.branch_step);
  }
  if (!r.discarded.step.empty()) {
    h5::Handle g(h5::create_group(f, "timeseries_discarded"), H5Gclose, "create group timeseries_discarded");
    h5::put_attr(g, "description",
                 "samples of the compaction after /timeseries branch_step: the branch the run left when it took the "
                 "relaxed fork of that step as its state");
    write_timeseries(g, r.discarded);
  }
  {
    const hid_t g = h5::create_group(f, "relaxations");
    h5::put(g, "steps", r.relax_steps);
    describe_dataset(g, "steps", "1", "steps of each relaxation, in the order run");
    H5Gclose(g);
  }
  if (r.has_final) {
    const hid_t g = h5::create_group(f, "measurements");
    write_relaxed(g, {&r.final});
    write_packings(g, "/measurements", {&r.final}, written);
    H5Gclose(g);
  }
  if (!r.compaction.empty()) {
    const hid_t g = h5::create_group(f, "compaction");
    put_quantities(g, compaction_quantities(), pointers(r.compaction), kRunH5);
    h5::put_attr<double>(g, "strain_rate", scene.protocol.strain_rate);
    h5::put_attr<double>(g, "delta_tau", scene.protocol.delta_tau);
    h5::put_attr<double>(g, "delta_w", scene.protocol.delta_w);
    if (r.chosen_jump != 0) h5::put_attr<std::uint64_t>(g, "chosen_jump", r.chosen_jump);
    H5Gclose(g);
  }
  // A group of relaxed states: the declared fields of each item (the jump it was forked
  // at, ...) and the measurement arrays of its packing; returns the open group for the
  // caller's own datasets.
  auto forks = [&](const char* name, const auto& items, auto declared) {
    const hid_t g = h5::create_group(f, name);
    put_quantities(g, declared, pointers(items), kRunH5);
    std::vector<const Relaxed*> rs;
    for (const auto& it : items) rs.push_back(&it.r);
    write_relaxed(g, rs);
    write_packings(g, std::string("/") + name, rs, written);
    return g;
  };
  if (!r.probes.empty()) {
    const hid_t g = forks("probes", r.probes, probe_quantities());
    h5::put_attr<double>(g, "pressure_target", scene.protocol.pressure_target);
    H5Gclose(g);
  }
  if (!r.curve.empty()) {
    const hid_t g = forks("pressure_curve", r.curve, curve_point_quantities());
    put_quantities(g, phi_c_quantities(), pointers(r.phi_c_samples), kRunH5, "_per_sample");
    h5::put_attr<std::int64_t>(g, "samples", static_cast<std::int64_t>(r.phi_c_samples.size()));
    put_quantity_attrs(g, phi_c_quantities(), r.phi_c, kRunH5Attr);
    h5::put_attr<double>(g, "threshold_pressure", scene.protocol.phi_c_threshold);
    h5::put_attr<double>(g, "fit_max_pressure", scene.protocol.phi_c_fit_max_pressure);
    H5Gclose(g);
  }
  if (!r.biaxial.empty()) {
    const hid_t g = forks("biaxial", r.biaxial, biaxial_point_quantities());
    h5::put_attr(g, "stress", scene.biaxial.virial_stress ? "virial" : "wall");
    h5::put_attr(g, "strain_measure", scene.biaxial.interior_strain ? "interior" : "box");
    H5Gclose(g);
  }
  // The run's own results, each an attribute of its group (made above).
  put_quantity_attrs(f, run_quantities(), r, kRunH5Attr);
}

}  // namespace jamdem
