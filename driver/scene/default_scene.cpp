#include "driver/scene/scene.hpp"

namespace jamdem {

// The paper in miniature (docs/scenes.md): 1000 bidisperse frictional disks (mu = 0.4)
// scattered at phi = 0.5, compacted by jumps at strain rate 1.42e-3 until the static wall
// pressure of relaxed forks reaches 0.025, relaxed, then the biaxial test (eps_yy = 0.01 in
// 5 increments), with adams-1 (the default order) at dt 0.022. Each relaxation stops when
// the load-bearing network is static (docs/scenes.md, [protocol]); the 200,000-step guard
// is twice the longest relaxation measured on this job.
const char* const kDefaultScene = R"(# jamdem default scene: the paper in miniature
[particles]
count = 1000
phi = 0.5
diameters = [1.0, 0.7142857142857143]
fractions = [0.5, 0.5]
seed = 1

[contact]
kn = 1.0
kt = 0.1
eta_n = 0.35
eta_t = 0.35
mu = 0.4
slip = "literal"

[run]
dt = 0.022
integrator = "adams"

[protocol]
kind = "compact"
strain_rate = 1.42e-3
pressure_target = 0.025
ke_threshold = 1e-14
max_relax_steps = 200000

[biaxial]
enabled = true
strain = 0.01
increments = 5

[output]
hdf5 = "jamdem_default.h5"
png = "jamdem_default.png"
)";

}  // namespace jamdem
