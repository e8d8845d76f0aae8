#pragma once
// The compile-time side of a kernel variant (kernels/variant.hpp): one kernel template is
// instantiated for each combination of these features, and with_features() maps a run's
// variant onto its instantiation. A kernel asks F::friction, F::damping, F::polydisperse
// and leaves out, at compile time, whatever the answer makes unnecessary. Rotation is not
// here: it only skips whole integrator loops, so it stays a run-time flag; nor are the
// walls (the step leaves the wall kernel out as a whole when both axes are periodic).
// F::periodic is the box's geometry, not a part left out: the pair kernels add each pair's
// image shift to r_i - r_j (kernels/neighbor_list.hpp) only in a periodic box.
// Plain header with no includes: the instruction-set translation units use it.

namespace jamdem {

template <bool Friction, bool Damping, bool Polydisperse, bool Periodic = false>
struct Features {
  // the tangential law, u^t and its history, spin and torques
  static constexpr bool friction = Friction;
  // the relative velocity of a contact; friction needs it for u^t whatever eta is
  static constexpr bool damping = Damping || Friction;
  // a diameter per particle; without it every disk has the variant's one diameter
  static constexpr bool polydisperse = Polydisperse;
  // image shifts of the pairs (a box periodic along an axis)
  static constexpr bool periodic = Periodic;
};
using GeneralFeatures = Features<true, true, true>;

// Calls fn.template operator()<Features<...>>() for the given flags (damping is implied by
// friction). Every kernel dispatches through here, so a new feature is one more flag.
template <class Fn>
decltype(auto) with_features(bool friction, bool damping, bool polydisperse, Fn&& fn) {
  auto poly = [&]<bool Fr, bool Dm>() -> decltype(auto) {
    if (polydisperse) return fn.template operator()<Features<Fr, Dm, true>>();
    return fn.template operator()<Features<Fr, Dm, false>>();
  };
  if (friction) return poly.template operator()<true, true>();
  if (damping) return poly.template operator()<false, true>();
  return poly.template operator()<false, false>();
}

// The same with the box's periodic flag (the pair kernels and the observers; the wall
// kernels do not depend on it).
template <class Fn>
decltype(auto) with_features(bool friction, bool damping, bool polydisperse, bool periodic, Fn&& fn) {
  auto poly = [&]<bool Fr, bool Dm, bool Pe>() -> decltype(auto) {
    if (polydisperse) return fn.template operator()<Features<Fr, Dm, true, Pe>>();
    return fn.template operator()<Features<Fr, Dm, false, Pe>>();
  };
  auto per = [&]<bool Fr, bool Dm>() -> decltype(auto) {
    if (periodic) return poly.template operator()<Fr, Dm, true>();
    return poly.template operator()<Fr, Dm, false>();
  };
  if (friction) return per.template operator()<true, true>();
  if (damping) return per.template operator()<false, true>();
  return per.template operator()<false, false>();
}

}  // namespace jamdem
