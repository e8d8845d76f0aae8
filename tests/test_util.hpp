#pragma once
// Helpers shared by the tests: build a System from an explicit list of disks, run it; the
// backend configurations a test runs on, and the comparison of their bits with scalar's.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <memory>
#include <numbers>
#include <ostream>
#include <stdexcept>
#include <string>
#include <tuple>
#include <utility>
#include <vector>

#include "backends/backend.hpp"
#include "kernels/state_hash.hpp"
#include "kernels/system.hpp"

namespace jamdem {

// How GoogleTest prints an integrator parameter (in failure messages and in the
// "# GetParam() = ..." that gtest_discover_tests appends to the ctest names of suites with
// named parameters): without it, a scoped enum prints as "1-byte object <00>". ADL finds
// PrintTo only in the enum's own namespace, hence jamdem, not jamdem::test.
inline void PrintTo(IntegratorKind k, std::ostream* os) { *os << (k == IntegratorKind::Adams ? "Adams" : "Verlet"); }

}  // namespace jamdem

namespace jamdem::test {

// The paper's two disk sizes (docs/model.md): the large diameter is the unit length.
inline constexpr double kLarge = 1.0;
inline constexpr double kSmall = 1.0 / 1.4;

// A pair of particle ids, smaller first: the key of a contact whatever its slots' order.
using IdPair = std::pair<std::uint32_t, std::uint32_t>;
inline IdPair ordered(std::uint32_t a, std::uint32_t b) { return a < b ? IdPair{a, b} : IdPair{b, a}; }

struct Disk {
  std::uint32_t id;
  double x, y, vx, vy, omega, d;
};

struct Setup {
  double width = 20.0;
  ContactParams law{};
  IntegratorKind integrator = IntegratorKind::Adams;
  double dt = 0.022;
  int order = 3;
  double skin = 0.3;
  int reorder_every = 1;
  double density = 1.0;
  bool periodic_x = false, periodic_y = false;  // box.boundary (a periodic axis has no walls)
};

inline void make_system(System& s, const std::vector<Disk>& disks, const Setup& st) {
  s.p.resize(disks.size());
  for (std::size_t i = 0; i < disks.size(); ++i) {
    const Disk& d = disks[i];
    s.p.id[i] = d.id;
    s.p.x[i] = d.x;
    s.p.y[i] = d.y;
    s.p.vx[i] = d.vx;
    s.p.vy[i] = d.vy;
    s.p.omega[i] = d.omega;
    s.p.set_disk(i, d.d, st.density);
  }
  s.box = Box{0.0, st.width, 0.0, st.width};
  s.box.periodic_x = st.periodic_x;
  s.box.periodic_y = st.periodic_y;
  s.variant.periodic = s.box.periodic_any();  // the geometry (choose_variant sets it so)
  s.law = st.law;
  s.integ.kind = st.integrator;
  s.integ.order = st.order;
  s.integ.dt = st.dt;
  s.nl.skin = st.skin;
  s.reorder_every = st.reorder_every;
  s.step = 0;
  s.prepare();
}

inline double disk_mass(double d, double rho = 1.0) { return std::numbers::pi * d * d / 4.0 * rho; }

// Closed-form linear spring-dashpot collision (docs/model.md): restitution and contact time.
struct Closed {
  double e, t_contact;
};
inline Closed closed_form(double kn, double eta_n, double meff) {
  const double g = eta_n / (2.0 * meff);
  const double w = std::sqrt(kn / meff - g * g);
  return {std::exp(-std::numbers::pi * g / w), std::numbers::pi / w};
}

// Index of the slot holding particle `id` (storage is reordered by cell).
inline std::size_t slot_of(const System& s, std::uint32_t id) {
  for (std::size_t i = 0; i < s.p.n; ++i)
    if (s.p.id[i] == id) return i;
  return s.p.n;
}

// ---- backends ---------------------------------------------------------------------------
// Every backend gives the same bits as scalar (docs/ARCHITECTURE.md): tests that run on all
// of them keep their physical assertions per backend and compare state_hash with scalar's
// for the same case.

// A backend configuration: a name as make_backend takes it ("omp-simd:avx2") and threads.
struct BackendConfig {
  std::string backend;
  int threads;
};

// gtest prints the parameter (failure messages, the ctest names): "omp-simd:avx2 x2".
inline void PrintTo(const BackendConfig& c, std::ostream* os) { *os << c.backend << " x" << c.threads; }

// Its part of a test name: "omp_simd_avx2_t2".
inline std::string config_name(const BackendConfig& c) {
  std::string n = c.backend + "_t" + std::to_string(c.threads);
  for (auto& ch : n)
    if (ch == ':' || ch == '-') ch = '_';
  return n;
}

inline BackendConfig reference_config() { return {"scalar", 1}; }
inline bool is_reference(const BackendConfig& c) { return c.backend == "scalar"; }

// The backends this build compiled in: scalar; simd at each instruction set; omp at each of
// `threads`; omp-simd at each of `threads`, at each instruction set where threaded_isas,
// else at the best this CPU runs (plain "omp-simd"). Whether this CPU runs one is left to
// the test, which skips it (unavailable()), so the list and the test names are the build's
// on every CPU.
inline std::vector<BackendConfig> backend_configs(const std::vector<int>& threads, bool threaded_isas) {
  std::vector<BackendConfig> out;
  for (const auto& b : list_backends()) {
    if (!b.compiled) continue;
    if (b.name == "scalar") out.push_back({"scalar", 1});
    if (b.name == "omp")
      for (int t : threads) out.push_back({"omp", t});
    if (b.name == "simd")
      for (const char* isa : {"simd:avx2", "simd:avx512"}) out.push_back({isa, 1});
    if (b.name == "omp-simd") {
      std::vector<const char*> isas{"omp-simd"};
      if (threaded_isas) isas = {"omp-simd:avx2", "omp-simd:avx512"};
      for (const char* isa : isas)
        for (int t : threads) out.push_back({isa, t});
    }
  }
  return out;
}

// Each backend once, for the physics tests that also run on all of them (collisions,
// conservation): scalar, simd:avx2, simd:avx512, omp x2 and omp-simd x2. Two threads with
// parallel_min = 0 (backend_for) run the threaded code: OpenMP regions, the pair list
// cut into shares (one pair leaves a share empty and no slot shared; the 1000-disk gas has
// boundary slots to replay). In systems of one or two disks the OpenMP regions of a step
// cost most of its time, so omp-simd runs at one instruction set here, the best this CPU
// runs (the lanes of each are checked by simd:avx2 and simd:avx512, and
// tests/test_backends.cpp runs omp-simd at each, at 1, 2 and 3 threads).
inline std::vector<BackendConfig> each_backend() { return backend_configs({2}, false); }

// Why this CPU does not run c (make_backend's message), or "" where it does.
inline std::string unavailable(const BackendConfig& c) {
  try {
    make_backend(c.backend, c.threads);
    return {};
  } catch (const std::invalid_argument& e) {
    return e.what();
  }
}

// The fixture of a test run on every backend: the parameter is a BackendConfig, or a tuple
// whose last element is one; SetUp skips a backend this CPU does not run, saying why.
template <class Param>
class OnEveryBackend : public testing::TestWithParam<Param> {
 protected:
  static const BackendConfig& config() { return config_of(testing::TestWithParam<Param>::GetParam()); }
  void SetUp() override {
    const std::string why = unavailable(config());
    if (!why.empty()) GTEST_SKIP() << why;
  }

 private:
  static const BackendConfig& config_of(const BackendConfig& c) { return c; }
  template <class... T>
  static const BackendConfig& config_of(const std::tuple<T...>& t) {
    return std::get<sizeof...(T) - 1>(t);
  }
};

// "omp-simd:avx512 x2": the backend c makes on this CPU (plain simd and omp-simd pick
// the instruction set), for the printed lines of a test.
inline std::string describe(const BackendConfig& c) {
  return make_backend(c.backend, c.threads)->name() + " x" + std::to_string(c.threads);
}

// Threaded backends run ranges shorter than BackendOptions::parallel_min (8192 by default)
// on the calling thread; the tests make theirs with 0, so that systems of one or two disks
// take the threaded paths.
inline BackendOptions threaded_paths() {
  BackendOptions o;
  o.parallel_min = 0;
  return o;
}

// The backend of a test: backend name and thread count, every range split.
inline std::unique_ptr<Backend> test_backend(const std::string& name, int threads) {
  return make_backend(name, threads, threaded_paths());
}

// The backend of c.
inline std::unique_ptr<Backend> backend_for(const BackendConfig& c) { return test_backend(c.backend, c.threads); }

// The state_hash of the states a run passed through (every step, or every sample).
struct HashTrace {
  std::vector<std::uint64_t> h;
  void record(const System& s) { h.push_back(state_hash(s)); }
};

// Expects the trace of c to equal the reference's (the scalar run of the same case, `what`);
// a difference names the first state that differs.
inline void expect_same_bits(const HashTrace& got, const HashTrace& ref, const BackendConfig& c,
                             const std::string& what) {
  EXPECT_FALSE(ref.h.empty()) << what;
  if (got.h == ref.h) return;
  std::size_t k = 0;
  while (k < got.h.size() && k < ref.h.size() && got.h[k] == ref.h[k]) ++k;
  ADD_FAILURE() << c.backend << " x" << c.threads << " differs from scalar in " << what << ": " << got.h.size()
                << " vs " << ref.h.size() << " states recorded, first "
                << "difference at recorded state " << k
                << " (0-based: " << (k < got.h.size() ? hash_hex(got.h[k]) : std::string("none")) << " vs "
                << (k < ref.h.size() ? hash_hex(ref.h[k]) : std::string("none")) << "), final "
                << (got.h.empty() ? std::string("none") : hash_hex(got.h.back())) << " vs "
                << (ref.h.empty() ? std::string("none") : hash_hex(ref.h.back()));
}

}  // namespace jamdem::test
