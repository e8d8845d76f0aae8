#include "driver/scene.hpp"

namespace jamdem {

// A cooling granular gas of the paper's system: 1000 bidisperse frictional disks at
// phi = 0.5 with speed 1, in the walled square box, 20,000 steps of the Adams method.
const char* const kDefaultScene = R"(# jamdem default scene
[particles]
count = 1000
phi = 0.5
diameters = [1.0, 0.7142857142857143]
fractions = [0.5, 0.5]
seed = 1
speed = 1.0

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
steps = 20000
)";

}  // namespace jamdem
