// The quasi-static biaxial test from the relaxed state: the top and bottom walls move in
// `increments` equal steps of the height to eps_yy = strain (the side walls held), each
// followed by relaxation; E and nu from isotropic_moduli over the path. The interior strain
// is fitted to the disks (by id) whose centre starts in the interior window.
#include <cstdio>
#include <map>

#include "driver/protocol/protocol_internal.hpp"

namespace jamdem {

namespace {

// The stress of the chosen kind (biaxial.stress: virial or wall), compression positive.
void stress(const Scene::Biaxial& bx, const Measurement& m, double& sxx, double& syy) {
  if (bx.virial_stress) {
    sxx = m.sigma_xx;
    syy = m.sigma_yy;
  } else {
    sxx = 0.5 * (m.wall_pressure[0] + m.wall_pressure[1]);
    syy = 0.5 * (m.wall_pressure[2] + m.wall_pressure[3]);
  }
}

// The test begins: the reference height, the interior disks and the first point (the
// relaxed packing itself).
void begin(Context& ctx, const System& s) {
  BiaxialState& bs = ctx.st.biaxial;
  ProtocolResult& res = ctx.res();
  bs = BiaxialState{};
  bs.started = true;
  bs.h0 = s.box.height();
  const Window w0 = res.final.m.window;
  for (std::size_t i = 0; i < s.p.n; ++i)
    if (w0.contains(s.p.x[i], s.p.y[i])) {
      bs.ids.push_back(s.p.id[i]);
      bs.x0.push_back(s.p.x[i]);
      bs.y0.push_back(s.p.y[i]);
    }
  BiaxialPoint p0{0.0, 0, 0, 0.0, 0.0, res.final};
  stress(ctx.sc.biaxial, p0.r.m, p0.sigma_xx, p0.sigma_yy);
  res.biaxial.push_back(p0);
}

// Least-squares slopes of the interior disks' displacements since the start against their
// starting positions.
void interior_strain(const BiaxialState& bs, const System& s, double& exx, double& eyy) {
  std::vector<double> dx, dy;
  std::map<std::uint32_t, std::size_t> where;
  for (std::size_t i = 0; i < s.p.n; ++i) where[s.p.id[i]] = i;
  for (std::size_t k = 0; k < bs.ids.size(); ++k) {
    const std::size_t i = where.at(bs.ids[k]);
    dx.push_back(s.p.x[i] - bs.x0[k]);
    dy.push_back(s.p.y[i] - bs.y0[k]);
  }
  exx = -ls_slope(bs.x0, dx);
  eyy = -ls_slope(bs.y0, dy);
}

void fit_moduli(const Scene::Biaxial& bx, ProtocolResult& res) {
  const BiaxialPoint& p0 = res.biaxial.front();
  std::vector<double> exx, eyy, dsx, dsy;
  for (const auto& bp : res.biaxial) {
    exx.push_back(bx.interior_strain ? bp.eps_xx_interior : 0.0);
    eyy.push_back(bx.interior_strain ? bp.eps_yy_interior : bp.eps_yy);
    dsx.push_back(bp.sigma_xx - p0.sigma_xx);
    dsy.push_back(bp.sigma_yy - p0.sigma_yy);
  }
  const Moduli mod = isotropic_moduli(exx, eyy, dsx, dsy);
  res.nu = mod.nu;
  res.E = mod.E;
}

// Increment bs.k of the test: the top and bottom walls moved to its height (unless a resumed
// run had moved them before its checkpoint), the relaxation and the measurement; the row goes
// into the results.
void increment(Context& ctx, System& s) {
  const Scene::Biaxial& bx = ctx.sc.biaxial;
  BiaxialState& bs = ctx.st.biaxial;
  if (!bs.jumped) {
    const double h = bs.h0 * (1.0 - bx.strain * bs.k / bx.increments);
    affine_jump(s, 1.0, h / s.box.height());
    bs.jumped = true;
  }
  BiaxialPoint bp{1.0 - s.box.height() / bs.h0, 0, 0, 0, 0, relax_measure(ctx, s, "biaxial", true)};
  bs.jumped = false;
  stress(bx, bp.r.m, bp.sigma_xx, bp.sigma_yy);
  interior_strain(bs, s, bp.eps_xx_interior, bp.eps_yy_interior);
  if (ctx.progress)
    std::fprintf(stderr,
                 "jamdem: biaxial %d/%d: eps_yy %.4g (interior %.4g, eps_xx %.3g), sigma_xx %.4e, sigma_yy %.4e%s\n",
                 bs.k, bx.increments, bp.eps_yy, bp.eps_yy_interior, bp.eps_xx_interior, bp.sigma_xx, bp.sigma_yy,
                 bp.r.relax.reached ? "" : " [relaxation guard hit]");
  ctx.res().biaxial.push_back(bp);
  ++bs.k;
}

}  // namespace

void biaxial(Context& ctx, System& s) {
  BiaxialState& bs = ctx.st.biaxial;
  if (!bs.started) begin(ctx, s);
  while (bs.k <= ctx.sc.biaxial.increments) increment(ctx, s);
  fit_moduli(ctx.sc.biaxial, ctx.res());
}

const BiaxialPoint& biaxial_increment(Context& ctx, System& s) {
  BiaxialState& bs = ctx.st.biaxial;
  if (!bs.started) begin(ctx, s);
  increment(ctx, s);
  fit_moduli(ctx.sc.biaxial, ctx.res());
  return ctx.res().biaxial.back();
}

}  // namespace jamdem
