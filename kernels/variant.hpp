#pragma once
// Kernel variants: the parts of the model a scene does not need are left out of the
// kernels (docs/ARCHITECTURE.md, "Kernel variants"). One kernel template, switched by
// these flags (contact_law<T, Friction>, the lane and reference kernels); every backend
// has every variant.
//
//   friction  the tangential law, u^t and its history (list, walls, the hash), the spin in
//             the relative velocity and the torques. Off when mu = 0: F^t is then +-0 in the
//             general law, so leaving it out gives the same bits.
//   rotation  integration of omega and theta. Off when friction is off and every omega is
//             +0 and no theta is -0: torques are then exactly +0, so omega stays +0 and
//             theta keeps its bits; leaving them out gives the same bits.
// A variant holds for the whole run: nothing a run does turns friction or spin back on.
#include <string>

namespace jamdem {

struct KernelVariant {
  bool friction = true;
  bool rotation = true;
  bool general() const { return friction && rotation; }
  std::string name() const {
    if (general()) return "general";
    return rotation ? "frictionless" : "frictionless-norotation";
  }
};

}  // namespace jamdem
