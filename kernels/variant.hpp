#pragma once
// Kernel variants: the parts of the model a scene does not need are left out of the
// kernels (docs/ARCHITECTURE.md, "Kernel variants"). One kernel template, switched by
// these flags (Features in kernels/features.hpp for the contact law, the lane and the
// reference kernels); every backend has every variant.
//
//   friction      the tangential law, u^t and its history (list, walls, the hash), the spin
//                 in the relative velocity and the torques. Off when mu = 0: F^t is then
//                 +-0 in the general law, so leaving it out gives the same bits.
//   rotation      integration of omega and theta. Off when friction is off and every omega
//                 is +0 and no theta is -0: torques are then exactly +0, so omega stays +0
//                 and theta keeps its bits; leaving them out gives the same bits.
//   damping       the relative velocity in the normal law (and so every velocity fetch of
//                 the contact kernels). Off when friction is off and eta_n = 0: the term is
//                 then eta_n v^n = +-0, and -(k_n delta) + (+-0) = -(k_n delta) because
//                 k_n delta is not zero for a touching contact (k_n > 0; delta is at least
//                 an ulp of the diameters). Velocities must be finite (0 * inf is NaN);
//                 the guards stop a run on a non-finite velocity anyway.
//   polydisperse  a diameter per particle in the contact test and the law. Off when every
//                 disk has the same diameter (bit for bit): the kernels then use that one
//                 value, the same operand as each load would give.
//   walls         the wall kernel (disk-wall contacts and their history). Off when both
//                 axes are periodic: the general kernel then finds every wall distance
//                 +inf (Box::wall_box), so no wall ever touches, and leaving the wall
//                 kernel out of the step gives the same bits.
// `periodic` is not a part: it is the box (image shifts in the pair kernels), set whenever
// an axis is periodic, for the general kernel too.
// A variant holds for the whole run: nothing a run does turns friction, spin or damping
// back on or changes a diameter.
#include <string>

#include "kernels/features.hpp"

namespace jamdem {

struct KernelVariant {
  bool friction = true;
  bool rotation = true;
  bool damping = true;
  bool polydisperse = true;
  bool walls = true;
  bool periodic = false;  // the box is periodic along an axis (not a part left out)
  double diameter = 0.0;  // every disk's diameter when !polydisperse

  bool general() const { return friction && rotation && damping && polydisperse && walls; }
  // "general", or the parts left out joined by '-': frictionless, norotation, undamped,
  // monodisperse, nowalls (in that order).
  std::string name() const {
    if (general()) return "general";
    std::string n;
    auto add = [&n](const char* part) {
      if (!n.empty()) n += '-';
      n += part;
    };
    if (!friction) add("frictionless");
    if (!rotation) add("norotation");
    if (!damping) add("undamped");
    if (!polydisperse) add("monodisperse");
    if (!walls) add("nowalls");
    return n;
  }
};

// Runs fn.template operator()<F>() with the Features of variant v.
template <class Fn>
decltype(auto) with_variant(const KernelVariant& v, Fn&& fn) {
  return with_features(v.friction, v.damping, v.polydisperse, v.periodic, static_cast<Fn&&>(fn));
}

}  // namespace jamdem
