#pragma once
// The complete simulation state and the reference (single-thread) kernels that act on it
// as a whole. Backends reuse these or run the same per-element kernels in other ways.
#include <array>
#include <cstdint>
#include <vector>

#include "kernels/box.hpp"
#include "kernels/cell_grid.hpp"
#include "kernels/contact_history.hpp"
#include "kernels/contact_law.hpp"
#include "kernels/integrators.hpp"
#include "kernels/neighbor_list.hpp"
#include "kernels/particles.hpp"
#include "kernels/variant.hpp"

namespace jamdem {

struct IntegratorState {
  IntegratorKind kind = IntegratorKind::Adams;
  int order = 3;  // Adams: number of stored derivatives m (1..5)
  double dt = 0.022;
  int count = 0;                                         // valid stored derivatives
  int head = 0;                                          // slot of f_n in each ring
  bool needs_start = true;                               // next step begins with an evaluation at the current state
  std::array<AlignedVector<double>, kNumQuantities> y0;  // y_n during a step
  std::array<std::array<AlignedVector<double>, kMaxAdamsOrder>, kNumQuantities> hist;
  // Adams at its full order: the corrector of a step also makes the next step's prediction
  // y_p (the same operations as the predictor pass, on values already in registers), so the
  // next step begins by exchanging buffers instead of a pass over memory (Backend::step).
  // The prediction holds only while nothing but Backend::step touches the state: anything
  // that writes positions, velocities, spins, the derivative history, dt or the order
  // between steps calls drop_prediction() (restart() does). dt, order and step are kept
  // with it and compared before it is used.
  std::array<AlignedVector<double>, kNumQuantities> pred;
  bool pred_valid = false;
  double pred_dt = 0.0;
  int pred_order = 0;
  std::uint64_t pred_step = 0;  // System::step at which it is the next step's prediction

  void resize(std::size_t n);
  // Forget the multistep history (after positions jump); the next step restarts.
  void restart() {
    count = 0;
    head = 0;
    needs_start = true;
    drop_prediction();
  }
  void drop_prediction() { pred_valid = false; }
  int ring_slot(int j) const { return ((head - j) % order + order) % order; }  // f_{n-j}
  std::vector<AlignedVector<double>*> arrays();
};

// Tangential history of disk-wall contacts, per slot and wall. A wall contact belongs to
// one particle, so this history moves with the particle's slot when storage is permuted;
// it never goes through the hash (which holds pair history only).
struct WallHistory {
  std::array<AlignedVector<double>, kNumWalls> ut;
  std::array<std::vector<std::uint8_t>, kNumWalls> active;
  void resize(std::size_t n);
};

struct System {
  Particles p;
  Box box;
  ContactParams law;
  IntegratorState integ;
  NeighborList nl;
  WallHistory wall;
  CellGrid grid;
  ContactHistory history;
  KernelVariant variant;  // general unless choose_variant() says otherwise
  int reorder_every = 1;  // reorder storage by cell at every k-th list build (0: never)
  double max_diameter = 0.0;
  std::uint64_t step = 0;
  double time() const { return static_cast<double>(step) * integ.dt; }

  // Sizes every per-particle array for p.n and marks the list and integrator as stale.
  void prepare();
  double list_cutoff() const { return max_diameter + nl.skin; }
};

// r_i - r_j of list pair k at its minimum image, by the operations of the pair kernels
// (kernels/neighbor_list.hpp): the shifts only in a periodic box.
inline double pair_dx(const System& s, std::size_t k) {
  const double d = s.p.x[s.nl.i[k]] - s.p.x[s.nl.j[k]];
  return s.variant.periodic ? d + s.nl.sx[k] * s.box.width() : d;
}
inline double pair_dy(const System& s, std::size_t k) {
  const double d = s.p.y[s.nl.i[k]] - s.p.y[s.nl.j[k]];
  return s.variant.periodic ? d + s.nl.sy[k] * s.box.height() : d;
}

// to becomes a copy of from except for the contact-history hash, which keeps what it held.
// The hash is the list build's scratch: every build clears it and refills it from the list
// before it reads it, so nothing read between builds (the forces, the state hash, an output
// file) depends on its entries, and copying them (a re-insert each) is most of a copy's cost.
void copy_without_history(System& to, const System& from);

// The leanest variant that gives the same bits as the general kernels for this system
// (kernels/variant.hpp); general when force_general. Frees what the variant does not use
// (tangential history: list and wall u^t, the hash).
KernelVariant choose_variant(const System& s, bool force_general);
void apply_variant(System& s, KernelVariant v);

// The tangential history that the first list build takes over, as if the pairs of slots
// (a[k], b[k]) with u^t ut[k] had been the active pairs of an earlier list (a packing read
// back from a file). Only before the first build (nl.builds == 0) and with friction.
void seed_pair_history(System& s, const std::vector<std::uint32_t>& a, const std::vector<std::uint32_t>& b,
                       const std::vector<double>& ut);

// Reference kernels for the list build, used by the scalar backend:
void collect_history(System& s);  // active pair u^t -> hash
void reorder_by_cell(System& s);  // permute storage (and wall history) into cell order
void permute_wall_history(WallHistory& w, const std::vector<std::uint32_t>& perm, AlignedVector<double>& scratch,
                          std::vector<std::uint8_t>& bscratch);
void build_pairs(System& s);  // enumerate the list (reference order)
// Periodic box: every centre outside [lo, hi) of a periodic axis moved by one box length
// into it, and the Adams start-of-step position y0 by the same length (the corrector adds
// to it), before each list build (Backend::rebuild). Nothing else moves; a wall box is left
// as it is.
void wrap_into_box(System& s);
void restore_history(System& s);            // hash -> u^t beside the new list
double max_displacement2(const System& s);  // max |r - r_ref|^2 since the build

}  // namespace jamdem
