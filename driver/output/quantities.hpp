#pragma once
// Declared quantities: one entry per measured quantity of a record (a relaxed packing,
// driver/protocol/relaxed_quantities.hpp), from which every writer is made: the printed
// summary, the JSON summary, the HDF5 datasets with their `unit` and `description`
// attributes, the checkpoint fields and the sweep's result columns. A writer never names a
// quantity; it walks the declarations and the places each one goes to, so a new quantity
// is one more entry (docs/ARCHITECTURE.md, "Adding a measured quantity").
#include <hdf5.h>

#include <cstdint>
#include <cstdio>
#include <optional>
#include <ostream>
#include <span>
#include <string>
#include <string_view>
#include <type_traits>
#include <variant>
#include <vector>

#include "driver/base/h5.hpp"
#include "driver/output/checkpoint.hpp"

namespace jamdem {

// Where a quantity is written besides the checkpoint (which holds every declared field:
// a resumed run must lose nothing of a record).
enum Place : unsigned {
  kRunH5 = 1u << 0,         // a dataset of its group in the run's HDF5 file, a row per record (docs/hdf5.md)
  kJson = 1u << 1,          // the --json summary of a run (the run's final packing)
  kSweepTask = 1u << 2,     // a sweep's /summary row (the task's final packing)
  kSweepCurve = 1u << 3,    // a sweep task's curve/ rows (one per relaxed fork)
  kSweepBiaxial = 1u << 4,  // a sweep task's biaxial/ rows (one per increment)
  kRunH5Attr = 1u << 5,     // an attribute of its group in the run's HDF5 file (one value per run)
};

// The field a quantity reads and (checkpoint loading) writes. Counts are uint64 (size_t is
// the same type here: see the static_assert), yes/no flags bool.
using FieldRef = std::variant<double*, std::uint64_t*, bool*>;
static_assert(std::is_same_v<std::size_t, std::uint64_t>, "counts are declared as uint64 fields");

template <class Record>
struct QuantitySpec {
  const char* name;     // dataset, column and checkpoint field name
  const char* unit;     // "1" dimensionless; else in the units of docs/model.md ("k_n", "d", ...)
  const char* meaning;  // one line: the `description` attribute and the plot script's label
  unsigned places;      // Place bits
  FieldRef (*at)(Record&);
  // Its piece of the printed summary line of the record, a printf format with one
  // conversion and the words around it (null: not printed), and the factor applied first.
  const char* print = nullptr;
  double print_scale = 1;
  // A column of a multi-column dataset (`array`, m x k) under the column name `column`;
  // the columns of one array are declared one after the other.
  const char* array = nullptr;
  const char* column = nullptr;
  const char* json = nullptr;        // its JSON key where it differs from name
  const char* checkpoint = nullptr;  // its checkpoint field where it differs from name
  // Whether the record has it (null: always). A quantity it does not have is left out of
  // the JSON summary and the HDF5 attributes, and is NaN (a count -1) in a sweep column:
  // the moduli of a run without a biaxial test, say.
  bool (*has)(const Record&) = nullptr;
  // kRunH5Attr: the group (below the one the writer is given) it is an attribute of; null:
  // that group itself.
  const char* group = nullptr;

  bool in(unsigned p) const { return (places & p) != 0; }
  bool held_by(const Record& r) const { return !has || has(r); }
  const char* json_key() const { return json ? json : name; }
  const char* checkpoint_name() const { return checkpoint ? checkpoint : name; }
  // The writers only read through the reference: the record they are given stays const.
  FieldRef ref(const Record& r) const { return at(const_cast<Record&>(r)); }
  bool integral() const {  // a count or a flag (uint64 in HDF5, int64 in a sweep), else a real
    static Record probe{};
    return !std::holds_alternative<double*>(at(probe));
  }
  double real(const Record& r) const {
    return std::visit([](auto* p) { return static_cast<double>(*p); }, ref(r));
  }
  std::uint64_t count(const Record& r) const {
    return std::visit([](auto* p) { return static_cast<std::uint64_t>(*p); }, ref(r));
  }
};

// ---- the checkpoint: every declared field, bit for bit

template <class Record>
void io_quantities(Archive& a, std::span<const QuantitySpec<Record>> qs, Record& r) {
  for (const auto& q : qs) {
    const std::string name = q.checkpoint_name();
    std::visit(
        [&](auto* p) {
          using T = std::remove_pointer_t<decltype(p)>;
          if constexpr (std::is_same_v<T, double>)
            a.f64(name, *p);
          else
            a.val(name, *p);
        },
        q.at(r));
  }
}

// ---- the printed and the JSON summary

// The record's summary line: the print pieces of its quantities in declaration order.
template <class Record>
std::string print_quantities(std::span<const QuantitySpec<Record>> qs, const Record& r) {
  std::string line;
  char b[160];
  for (const auto& q : qs) {
    if (!q.print) continue;
    if (q.integral())
      std::snprintf(b, sizeof b, q.print, static_cast<unsigned long long>(q.count(r)));
    else
      std::snprintf(b, sizeof b, q.print, q.print_scale * q.real(r));
    line += b;
  }
  return line;
}

// A number as the JSON summary writes it: %.10g, null when not finite.
std::string json_number(double x);

// `,"key":value` for each quantity that goes to the JSON summary, in declaration order.
template <class Record>
void json_quantities(std::ostream& js, std::span<const QuantitySpec<Record>> qs, const Record& r) {
  for (const auto& q : qs) {
    if (!q.in(kJson) || !q.held_by(r)) continue;
    js << ",\"" << q.json_key() << "\":";
    std::visit(
        [&](auto* p) {
          using T = std::remove_pointer_t<decltype(p)>;
          if constexpr (std::is_same_v<T, double>)
            js << json_number(*p);
          else if constexpr (std::is_same_v<T, bool>)
            js << (*p ? "true" : "false");
          else
            js << *p;
        },
        q.ref(r));
  }
}

// ---- HDF5

// The `unit` and `description` attributes of dataset `name` in loc, and `columns` (the
// column names, one string each) when it has several.
void describe_dataset(hid_t loc, const std::string& name, const char* unit, const char* meaning,
                      const std::vector<std::string>& columns = {});

// An m x k float64 dataset (row-major values).
void put_matrix(hid_t loc, const std::string& name, std::size_t rows, std::size_t cols, const std::vector<double>& v,
                hid_t dcpl = H5P_DEFAULT);

// The quantities with place `p` as one dataset each (named name + suffix), one row per
// record (float64 for real quantities, uint64 for counts and flags), each described; the
// columns of an array as one m x k dataset.
template <class Record>
void put_quantities(hid_t g, std::span<const QuantitySpec<Record>> qs, const std::vector<const Record*>& rs, unsigned p,
                    const std::string& suffix = "") {
  for (std::size_t k = 0; k < qs.size(); ++k) {
    const auto& q = qs[k];
    if (!q.in(p)) continue;
    if (q.array) {  // the run of columns of this array
      std::size_t e = k;
      std::vector<std::string> cols;
      while (e < qs.size() && qs[e].array && std::string_view(qs[e].array) == q.array) cols.push_back(qs[e++].column);
      std::vector<double> v;
      for (const Record* r : rs)
        for (std::size_t c = k; c < e; ++c) v.push_back(qs[c].real(*r));
      put_matrix(g, q.array + suffix, rs.size(), cols.size(), v);
      describe_dataset(g, q.array + suffix, q.unit, q.meaning, cols);
      k = e - 1;
      continue;
    }
    if (q.integral()) {
      std::vector<std::uint64_t> v;
      for (const Record* r : rs) v.push_back(q.count(*r));
      h5::put(g, q.name + suffix, v);
    } else {
      std::vector<double> v;
      for (const Record* r : rs) v.push_back(q.real(*r));
      h5::put(g, q.name + suffix, v);
    }
    describe_dataset(g, q.name + suffix, q.unit, q.meaning);
  }
}

// The quantities with place `p` that one record has, as scalar attributes of g or of
// their group below it, which must exist (float64; counts and flags int64, as the run's
// other integer attributes).
template <class Record>
void put_quantity_attrs(hid_t g, std::span<const QuantitySpec<Record>> qs, const Record& r, unsigned p) {
  for (const auto& q : qs) {
    if (!q.in(p) || !q.held_by(r)) continue;
    std::optional<h5::Handle> sub;
    if (q.group) sub.emplace(H5Gopen2(g, q.group, H5P_DEFAULT), H5Gclose, std::string("open group ") + q.group);
    const hid_t loc = sub ? static_cast<hid_t>(*sub) : g;
    if (q.integral())
      h5::put_attr<std::int64_t>(loc, q.name, static_cast<std::int64_t>(q.count(r)));
    else
      h5::put_attr<double>(loc, q.name, q.real(r));
  }
}

}  // namespace jamdem
