// The declared quantities of a relaxed packing (driver/protocol/relaxed_quantities.hpp):
// every field of a Measurement is declared, the checkpoint keeps the field names it always
// had, the printed line and the JSON keys are what they were when written by hand, and
// every measurement array of the run's HDF5 file carries its unit and description. The
// run's own results (driver/protocol/path_quantities.hpp, run_quantities) go to the HDF5
// attributes, JSON keys, sweep columns and checkpoint fields their declarations name, and
// only where the run has them.
#include <gtest/gtest.h>
#include <hdf5.h>

#include <cstdio>
#include <set>
#include <sstream>
#include <string>

#include "bin_util.hpp"
#include "driver/output/checkpoint.hpp"
#include "driver/protocol/path_quantities.hpp"
#include "driver/protocol/protocol_h5.hpp"
#include "driver/protocol/relaxed_quantities.hpp"
#include "driver/sweep/sweep_internal.hpp"

using namespace jamdem;

namespace {

// A record whose every declared field has a value of its own.
template <class Record>
void fill_distinct(std::span<const QuantitySpec<Record>> qs, Record& r) {
  double v = 0.125;
  bool flag = true;
  for (const auto& q : qs) {
    v += 1.0;
    std::visit(
        [&](auto* p) {
          using T = std::remove_pointer_t<decltype(p)>;
          if constexpr (std::is_same_v<T, bool>) {
            *p = flag;
            flag = !flag;
          } else {
            *p = static_cast<T>(v);
          }
        },
        q.at(r));
  }
}

Relaxed sample_packing() {
  Relaxed r;
  fill_distinct(relaxed_quantities(), r);
  return r;
}

double attr_value(hid_t f, const std::string& obj, const char* name) {
  const hid_t a = H5Aopen_by_name(f, obj.c_str(), name, H5P_DEFAULT, H5P_DEFAULT);
  if (a < 0) return std::nan("");
  double v = std::nan("");
  H5Aread(a, H5T_NATIVE_DOUBLE, &v);
  H5Aclose(a);
  return v;
}

// A protocol result with `extra` (a probe and a biaxial increment) or without.
ProtocolResult sample_run(bool extra) {
  ProtocolResult res;
  fill_distinct(run_quantities(), res);
  if (extra) {
    res.probes.push_back(Probe{.jump = 3, .phi_before_relax = 0.8, .r = sample_packing()});
    res.biaxial.push_back(BiaxialPoint{
        .eps_yy = 0, .sigma_xx = 1, .sigma_yy = 1, .eps_xx_interior = 0, .eps_yy_interior = 0, .r = sample_packing()});
  }
  return res;
}

}  // namespace

TEST(Quantities, EveryFieldOfAMeasurementIsDeclaredOnce) {
  // Measurement holds 8-byte fields only, so the declared ones fill it exactly when none is
  // left out: a member added to it without a declaration is not written anywhere.
  Relaxed r;
  std::set<const void*> seen;
  std::size_t bytes = 0;
  for (const auto& q : relaxed_quantities()) {
    const void* p = std::visit([](auto* f) -> const void* { return f; }, q.at(r));
    EXPECT_TRUE(seen.insert(p).second) << q.name << " is declared twice";
    const auto* b = reinterpret_cast<const char*>(&r.m);
    const auto* c = static_cast<const char*>(p);
    if (c >= b && c < b + sizeof r.m) bytes += 8;
  }
  EXPECT_EQ(bytes, sizeof(Measurement)) << "a field of Measurement has no entry in relaxed_quantities.cpp";
}

TEST(Quantities, CheckpointKeepsItsFieldNamesAndEveryBit) {
  const std::set<std::string> names = {"phi",
                                       "window_xlo",
                                       "window_xhi",
                                       "window_ylo",
                                       "window_yhi",
                                       "wall_pressure_0",
                                       "wall_pressure_1",
                                       "wall_pressure_2",
                                       "wall_pressure_3",
                                       "pressure_wall",
                                       "sigma_xx",
                                       "sigma_xy",
                                       "sigma_yx",
                                       "sigma_yy",
                                       "pressure_virial",
                                       "z",
                                       "z_no_rattlers",
                                       "rattler_fraction",
                                       "n_contacts",
                                       "n_wall_contacts",
                                       "psi6",
                                       "n_bond_angles",
                                       "kinetic_energy",
                                       "time",
                                       "step",
                                       "relax_steps",
                                       "relax_reached",
                                       "relax_kinetic_energy",
                                       "relax_pressure_drift",
                                       "relax_literal_static",
                                       "relax_force_imbalance",
                                       "relax_torque_imbalance",
                                       "relax_ke_network",
                                       "relax_ke_rattlers",
                                       "relax_unjammed",
                                       "pressure",
                                       "hash",
                                       "dt_crit",
                                       "dt_over_limit"};
  Relaxed r = sample_packing();
  Bag bag;
  Archive save(bag, false);
  io(save, r);
  std::set<std::string> got;
  for (const auto& [k, e] : bag.entries) got.insert(k);
  EXPECT_EQ(got, names);
  Relaxed back;
  Archive load(bag, true);
  io(load, back);
  for (const auto& q : relaxed_quantities()) {
    if (q.integral())
      EXPECT_EQ(q.count(back), q.count(r)) << q.name;
    else
      EXPECT_EQ(q.real(back), q.real(r)) << q.name;
  }
}

TEST(Quantities, SummaryLineAndJsonKeysAreTheOnesWrittenByHand) {
  const Relaxed r = sample_packing();
  const Measurement& m = r.m;
  char want[400];
  std::snprintf(
      want, sizeof want, "phi %.4f, p %.4e (wall %.4e, virial %.4e), Z %.3f (%.3f without %.1f%% rattlers), psi_6 %.4f",
      m.phi, r.pressure, m.pressure_wall, m.pressure_virial, m.z, m.z_no_rattlers, 100.0 * m.rattler_fraction, m.psi6);
  EXPECT_EQ(print_quantities(relaxed_quantities(), r), want);
  std::ostringstream js;
  json_quantities(js, relaxed_quantities(), r);
  std::string keys;
  for (std::size_t at = js.str().find("\""); at != std::string::npos; at = js.str().find(",\"", at + 1)) {
    const std::size_t a = js.str().find('"', at) + 1;
    keys += js.str().substr(a, js.str().find('"', a) - a) + " ";
  }
  EXPECT_EQ(keys,
            "phi pressure pressure_wall_static pressure_virial z z_no_rattlers rattler_fraction psi6 static "
            "relax_steps pressure_drift static_literal force_imbalance torque_imbalance kinetic_energy_network "
            "kinetic_energy_rattlers ");
}

TEST(Quantities, MeasurementArraysCarryUnitAndDescription) {
  const test::TempDir d("quantities");
  const std::string path = (d.path() / "m.h5").string();
  ProtocolResult res;
  res.has_final = true;
  res.final = sample_packing();
  Scene scene;
  const hid_t f = H5Fcreate(path.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT);
  ASSERT_GE(f, 0);
  write_protocol_h5(f, scene, res);
  std::set<std::string> datasets;
  for (const auto& q : relaxed_quantities())
    if (q.in(kRunH5)) datasets.insert(q.array ? q.array : q.name);
  for (const std::string& name : datasets) {
    const std::string ds = "/measurements/" + name;
    ASSERT_GT(H5Lexists(f, ds.c_str(), H5P_DEFAULT), 0) << ds;
    for (const char* attr : {"unit", "description"})
      EXPECT_GT(H5Aexists_by_name(f, ds.c_str(), attr, H5P_DEFAULT), 0) << ds << " attr " << attr;
  }
  EXPECT_GT(H5Aexists_by_name(f, "/measurements/stress_virial", "columns", H5P_DEFAULT), 0);
  H5Fclose(f);
}

TEST(Quantities, RunResultsGoWhereTheirDeclarationsSay) {
  const test::TempDir d("run_quantities");
  for (const bool extra : {true, false}) {
    const ProtocolResult res = sample_run(extra);
    const std::string path = (d.path() / (extra ? "a.h5" : "b.h5")).string();
    const hid_t f = H5Fcreate(path.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT);
    ASSERT_GE(f, 0);
    write_protocol_h5(f, Scene{}, res);
    std::ostringstream js;
    json_quantities(js, run_quantities(), res);
    TaskResult task;
    sweep_detail::fill_result(res, task);
    for (const auto& q : run_quantities()) {
      const bool held = extra || q.held_by(res);
      const std::string obj = q.group ? std::string("/") + q.group : "/";
      const std::string key = std::string("\"") + q.json_key() + "\":";
      SCOPED_TRACE(std::string(q.name) + (extra ? " (with probes and biaxial)" : " (without)"));
      EXPECT_EQ(held, js.str().find(key) != std::string::npos) << js.str();
      if (q.in(kRunH5Attr)) {
        if (held)
          EXPECT_EQ(attr_value(f, obj, q.name), q.real(res));
        else
          EXPECT_TRUE(std::isnan(attr_value(f, obj, q.name)));
      }
      if (!q.in(kSweepTask)) continue;
      if (q.integral())
        EXPECT_EQ(task.m.integer(q.name), held ? static_cast<std::int64_t>(q.count(res)) : -1);
      else if (held)
        EXPECT_EQ(task.m.real(q.name), q.real(res));
      else
        EXPECT_TRUE(std::isnan(task.m.real(q.name)));
    }
    H5Fclose(f);
  }
  // the moduli and the bracket are the ones a run without them lacks
  const ProtocolResult bare = sample_run(false);
  std::set<std::string> missing;
  for (const auto& q : run_quantities())
    if (!q.held_by(bare)) missing.insert(q.name);
  EXPECT_EQ(missing, (std::set<std::string>{"E", "nu", "pressure_bracketed"}));
}

TEST(Quantities, RunResultsCheckpointEveryBit) {
  ProtocolResult r = sample_run(true);
  Bag bag;
  Archive save(bag, false);
  io(save, r);
  ProtocolResult back;
  Archive load(bag, true);
  io(load, back);
  for (const auto& q : run_quantities()) {
    EXPECT_TRUE(bag.entries.count(q.checkpoint_name())) << q.name;
    if (q.integral())
      EXPECT_EQ(q.count(back), q.count(r)) << q.name;
    else
      EXPECT_EQ(q.real(back), q.real(r)) << q.name;
  }
}
