#pragma once
// From a scene to the initial System: generated particles or a CSV file, validated.
#include "driver/scene/scene.hpp"
#include "kernels/system.hpp"

namespace jamdem {

// Throws InputError (file, line and particle named) on bad particles.
void build_system(const Scene& scene, System& s);

// CSV particle file: header "id,x,y,vx,vy,omega,diameter" (columns in any order), one
// particle per line; blank lines and lines starting with '#' are skipped.
struct CsvParticle {
  std::uint32_t id;
  double x, y, vx, vy, omega, diameter;
  std::size_t line;
};
std::vector<CsvParticle> read_particle_csv(const std::string& path);

}  // namespace jamdem
