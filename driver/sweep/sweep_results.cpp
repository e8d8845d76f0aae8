// What a task's protocol run leaves in its result (docs/sweep.md, /summary and /tasks/<t>):
// the declared quantities of the run, its paths and its packings.
#include <stdexcept>
#include <string>

#include "driver/protocol/path_quantities.hpp"
#include "driver/protocol/relaxed_quantities.hpp"
#include "driver/sweep/sweep.hpp"
#include "driver/sweep/sweep_internal.hpp"

namespace jamdem {

namespace sweep_detail {

namespace {

// The records a row is made from (null: the run has none, its columns stay NaN and -1).
struct Sources {
  const ProtocolResult* run = nullptr;
  const PhiC* phi_c = nullptr;
  const Relaxed* packing = nullptr;
  const CurvePoint* curve = nullptr;
  const BiaxialPoint* biaxial = nullptr;
};

// The declarations of a table, in column order: f(declarations, place, source) for each
// part. The columns and the recording walk the same parts, so they cannot disagree.
template <class F>
void parts(SweepTable t, F&& f) {
  switch (t) {
    case SweepTable::Task:
      f(run_quantities(), kSweepTask, &Sources::run);
      f(phi_c_quantities(), kSweepTask, &Sources::phi_c);
      f(relaxed_quantities(), kSweepTask, &Sources::packing);
      return;
    case SweepTable::Curve:
      f(curve_point_quantities(), kSweepCurve, &Sources::curve);
      f(relaxed_quantities(), kSweepCurve, &Sources::packing);
      return;
    case SweepTable::Biaxial:
      f(biaxial_point_quantities(), kSweepBiaxial, &Sources::biaxial);
      f(relaxed_quantities(), kSweepBiaxial, &Sources::packing);
      return;
  }
  throw std::invalid_argument("not a sweep table: " + std::to_string(static_cast<int>(t)));
}

MeasuredColumns make_columns(SweepTable t) {
  MeasuredColumns c;
  parts(t, [&](auto qs, unsigned place, auto) {
    for (const auto& q : qs)
      if (q.in(place)) (q.integral() ? c.ints : c.reals).push_back({q.name, q.unit, q.meaning});
  });
  return c;
}

// The index of the quantity `name` among cols (std::out_of_range when not there).
std::size_t index_of(const std::vector<ColumnDecl>& cols, std::string_view name) {
  for (std::size_t k = 0; k < cols.size(); ++k)
    if (cols[k].name == name) return k;
  throw std::out_of_range("this sweep table keeps no quantity " + std::string(name));
}

// The values of the sources that a Measured of its table keeps, into m.
void record(const Sources& s, Measured& m) {
  std::size_t ri = 0, ii = 0;
  parts(m.table, [&](auto qs, unsigned place, auto source) {
    const auto* r = s.*source;
    for (const auto& q : qs) {
      if (!q.in(place)) continue;
      const bool held = r && q.held_by(*r);
      if (q.integral())
        m.ints.at(ii++) = held ? static_cast<std::int64_t>(q.count(*r)) : -1;
      else
        m.reals.at(ri++) = held ? q.real(*r) : kNaN;
    }
  });
}

}  // namespace

const MeasuredColumns& measured_columns(SweepTable t) {
  static const MeasuredColumns task = make_columns(SweepTable::Task), curve = make_columns(SweepTable::Curve),
                               biaxial = make_columns(SweepTable::Biaxial);
  switch (t) {
    case SweepTable::Task:
      return task;
    case SweepTable::Curve:
      return curve;
    case SweepTable::Biaxial:
      return biaxial;
  }
  throw std::invalid_argument("not a sweep table: " + std::to_string(static_cast<int>(t)));
}

void fill_result(const ProtocolResult& pres, TaskResult& r) {
  record({.run = &pres,
          .phi_c = pres.curve.empty() ? nullptr : &pres.phi_c,
          .packing = pres.has_final ? &pres.final : nullptr},
         r.m);
  for (const CurvePoint& c : pres.curve) {
    CurveRow row;
    record({.packing = &c.r, .curve = &c}, row.m);
    r.curve.push_back(row);
  }
  for (const BiaxialPoint& b : pres.biaxial) {
    BiaxialRow row;
    record({.packing = &b.r, .biaxial = &b}, row.m);
    r.biaxial.push_back(row);
  }
}

}  // namespace sweep_detail

Measured::Measured(SweepTable t) : table(t) {
  const sweep_detail::MeasuredColumns& c = sweep_detail::measured_columns(t);
  reals.assign(c.reals.size(), kNaN);
  ints.assign(c.ints.size(), -1);
}

double Measured::real(std::string_view name) const {
  return reals.at(sweep_detail::index_of(sweep_detail::measured_columns(table).reals, name));
}

std::int64_t Measured::integer(std::string_view name) const {
  return ints.at(sweep_detail::index_of(sweep_detail::measured_columns(table).ints, name));
}

}  // namespace jamdem
