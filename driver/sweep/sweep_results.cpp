// What a task's protocol run leaves in its result (docs/sweep.md, /summary and /tasks/<t>):
// the measured quantities of its packings, by their declarations, and the protocol's own.
#include <stdexcept>
#include <string>

#include "driver/protocol/relaxed_quantities.hpp"
#include "driver/sweep/sweep.hpp"
#include "driver/sweep/sweep_internal.hpp"

namespace jamdem {

namespace sweep_detail {

namespace {

MeasuredColumns make_columns(unsigned place) {
  MeasuredColumns c;
  for (const auto& q : relaxed_quantities())
    if (q.in(place)) (q.integral() ? c.ints : c.reals).push_back(&q);
  return c;
}

// The index of the quantity `name` among cols (std::out_of_range when not there).
std::size_t index_of(const std::vector<const QuantitySpec<Relaxed>*>& cols, std::string_view name) {
  for (std::size_t k = 0; k < cols.size(); ++k)
    if (cols[k]->name == name) return k;
  throw std::out_of_range("this sweep table keeps no quantity " + std::string(name));
}

}  // namespace

const MeasuredColumns& measured_columns(unsigned place) {
  static const MeasuredColumns task = make_columns(kSweepTask), curve = make_columns(kSweepCurve),
                               biaxial = make_columns(kSweepBiaxial);
  if (place == kSweepTask) return task;
  if (place == kSweepCurve) return curve;
  if (place == kSweepBiaxial) return biaxial;
  throw std::invalid_argument("not a sweep table: " + std::to_string(place));
}

void record(const Relaxed& r, Measured& m) {
  const MeasuredColumns& c = measured_columns(m.place);
  for (std::size_t k = 0; k < c.reals.size(); ++k) m.reals[k] = c.reals[k]->real(r);
  for (std::size_t k = 0; k < c.ints.size(); ++k) m.ints[k] = static_cast<std::int64_t>(c.ints[k]->count(r));
}

void fill_result(const Scene& sc, const ProtocolResult& pres, TaskResult& r) {
  if (pres.has_final) record(pres.final, r.m);
  if (sc.protocol.kind == Scene::Kind::Compact && sc.protocol.pressure_target > 0)
    r.pressure_bracketed = pres.pressure_bracketed ? 1 : 0;
  if (!pres.biaxial.empty()) {
    r.E = pres.E;
    r.nu = pres.nu;
  }
  if (!pres.curve.empty()) copy_own(pres.phi_c, r);
  r.relaxations = static_cast<std::int64_t>(pres.relaxations);
  r.relax_guard_hits = static_cast<std::int64_t>(pres.relax_guard_hits);
  r.relax_steps_total = static_cast<std::int64_t>(pres.relax_steps_total);
  r.relax_unjammed = static_cast<std::int64_t>(pres.unjammed);
  const StepStats st = step_stats(pres.relax_steps);
  r.relax_steps_median = static_cast<std::int64_t>(st.median);
  r.relax_steps_max = static_cast<std::int64_t>(st.max);
  r.dt_over_limit = pres.relaxations > 0 ? pres.dt_over_limit : kNaN;
  for (const CurvePoint& c : pres.curve) {
    CurveRow row;
    copy_own(c, row);
    record(c.r, row.m);
    r.curve.push_back(row);
  }
  for (const BiaxialPoint& b : pres.biaxial) {
    BiaxialRow row;
    copy_own(b, row);
    record(b.r, row.m);
    r.biaxial.push_back(row);
  }
}

}  // namespace sweep_detail

Measured::Measured(unsigned p) : place(p) {
  const sweep_detail::MeasuredColumns& c = sweep_detail::measured_columns(p);
  reals.assign(c.reals.size(), kNaN);
  ints.assign(c.ints.size(), -1);
}

double Measured::real(std::string_view name) const {
  return reals.at(sweep_detail::index_of(sweep_detail::measured_columns(place).reals, name));
}

std::int64_t Measured::integer(std::string_view name) const {
  return ints.at(sweep_detail::index_of(sweep_detail::measured_columns(place).ints, name));
}

}  // namespace jamdem
