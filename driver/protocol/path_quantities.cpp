#include "driver/protocol/path_quantities.hpp"

namespace jamdem {

namespace {

#define JAMDEM_AT(Record, field) [](Record& r) -> FieldRef { return &r.field; }

constexpr const char* kTime = "sqrt(rho d^2 / k_n)";

constexpr QuantitySpec<CompactionSample> kCompaction[] = {
    {.name = "jump",
     .unit = "1",
     .meaning = "number of the jump",
     .places = kRunH5,
     .at = JAMDEM_AT(CompactionSample, jump)},
    {.name = "step",
     .unit = "1",
     .meaning = "the step the jump came after",
     .places = kRunH5,
     .at = JAMDEM_AT(CompactionSample, step)},
    {.name = "time",
     .unit = kTime,
     .meaning = "time of the jump",
     .places = kRunH5,
     .at = JAMDEM_AT(CompactionSample, time)},
    {.name = "width",
     .unit = "d",
     .meaning = "box width after the jump",
     .places = kRunH5,
     .at = JAMDEM_AT(CompactionSample, width)},
    {.name = "height",
     .unit = "d",
     .meaning = "box height after the jump",
     .places = kRunH5,
     .at = JAMDEM_AT(CompactionSample, height)},
    {.name = "phi",
     .unit = "1",
     .meaning = "interior packing fraction after the jump (not relaxed)",
     .places = kRunH5,
     .at = JAMDEM_AT(CompactionSample, phi)},
    {.name = "pressure_wall_dynamic",
     .unit = "k_n",
     .meaning = "mean wall pressure right after the jump (dynamic)",
     .places = kRunH5,
     .at = JAMDEM_AT(CompactionSample, pressure_wall),
     .checkpoint = "pressure_wall"},
};

constexpr QuantitySpec<Probe> kProbe[] = {
    {.name = "jump",
     .unit = "1",
     .meaning = "the compaction jump the probe was forked after",
     .places = kRunH5,
     .at = JAMDEM_AT(Probe, jump)},
    {.name = "phi_before_relax",
     .unit = "1",
     .meaning = "interior packing fraction of the fork before its relaxation",
     .places = 0,
     .at = JAMDEM_AT(Probe, phi_before_relax)},
};

constexpr QuantitySpec<CurvePoint> kCurvePoint[] = {
    {.name = "phi_target",
     .unit = "1",
     .meaning = "the target phi this fork was taken past",
     .places = kRunH5 | kSweepCurve,
     .at = JAMDEM_AT(CurvePoint, phi_target)},
    {.name = "jump",
     .unit = "1",
     .meaning = "the compaction jump the fork was taken after",
     .places = kRunH5 | kSweepCurve,
     .at = JAMDEM_AT(CurvePoint, jump)},
    {.name = "sample",
     .unit = "1",
     .meaning = "the compaction (sample) of the point, 0 .. protocol.samples - 1",
     .places = kRunH5,
     .at = JAMDEM_AT(CurvePoint, sample)},
};

constexpr const char* kStress = "stress of the kind biaxial.stress, compression positive";
constexpr QuantitySpec<BiaxialPoint> kBiaxialPoint[] = {
    {.name = "eps_yy",
     .unit = "1",
     .meaning = "imposed strain 1 - H / H0 (compression positive), row 0 the start",
     .places = kRunH5 | kSweepBiaxial,
     .at = JAMDEM_AT(BiaxialPoint, eps_yy)},
    {.name = "sigma_xx",
     .unit = "k_n",
     .meaning = kStress,
     .places = kRunH5 | kSweepBiaxial,
     .at = JAMDEM_AT(BiaxialPoint, sigma_xx)},
    {.name = "sigma_yy",
     .unit = "k_n",
     .meaning = kStress,
     .places = kRunH5 | kSweepBiaxial,
     .at = JAMDEM_AT(BiaxialPoint, sigma_yy)},
    {.name = "eps_xx_interior",
     .unit = "1",
     .meaning = "strain xx fitted to the disks that start in the interior window",
     .places = kRunH5 | kSweepBiaxial,
     .at = JAMDEM_AT(BiaxialPoint, eps_xx_interior)},
    {.name = "eps_yy_interior",
     .unit = "1",
     .meaning = "strain yy fitted to the disks that start in the interior window",
     .places = kRunH5 | kSweepBiaxial,
     .at = JAMDEM_AT(BiaxialPoint, eps_yy_interior)},
};

// The run's estimate is in /pressure_curve's attributes, each sample's in its datasets
// NAME_per_sample (not the fit's points and slope).
constexpr unsigned kEstimate = kRunH5 | kRunH5Attr | kJson | kSweepTask;
constexpr QuantitySpec<PhiC> kPhiC[] = {
    {.name = "phi_c_fit",
     .unit = "1",
     .meaning = "phi_c: the linear low-pressure branch of p(phi) extrapolated to p = 0",
     .places = kEstimate,
     .at = JAMDEM_AT(PhiC, fit),
     .json = "phi_c",
     .checkpoint = "fit"},
    {.name = "phi_c_fit_error",
     .unit = "1",
     .meaning = "error of phi_c_fit: the fit's (one sample) or the sample-to-sample SD",
     .places = kEstimate,
     .at = JAMDEM_AT(PhiC, fit_error),
     .json = "phi_c_error",
     .checkpoint = "fit_error"},
    {.name = "phi_c_fit_points",
     .unit = "1",
     .meaning = "points of the fit of phi_c_fit (all samples)",
     .places = kRunH5Attr | kSweepTask,
     .at = JAMDEM_AT(PhiC, fit_points),
     .checkpoint = "fit_points"},
    {.name = "phi_c_fit_slope",
     .unit = "k_n",
     .meaning = "slope dp / dphi of that linear branch",
     .places = kRunH5Attr,
     .at = JAMDEM_AT(PhiC, slope),
     .checkpoint = "slope"},
    {.name = "phi_c_threshold",
     .unit = "1",
     .meaning = "phi_c: the first crossing of protocol.phi_c_threshold",
     .places = kEstimate,
     .at = JAMDEM_AT(PhiC, threshold),
     .checkpoint = "threshold"},
    {.name = "phi_c_threshold_error",
     .unit = "1",
     .meaning = "error of phi_c_threshold: half its phi interval (one sample) or the sample-to-sample SD",
     .places = kEstimate,
     .at = JAMDEM_AT(PhiC, threshold_error),
     .checkpoint = "threshold_error"},
};

// The run's own results: attributes of the run's HDF5 groups, JSON keys, /summary columns
// of a sweep and checkpoint fields. A run has the moduli only after a biaxial test and
// pressure_bracketed only with a static-pressure stop; the counts of its relaxations
// always, their steps and dt_over_limit once it has run one.
bool searched(const ProtocolResult& r) { return !r.probes.empty(); }
bool tested(const ProtocolResult& r) { return !r.biaxial.empty(); }
bool relaxed(const ProtocolResult& r) { return r.relaxations > 0; }
constexpr unsigned kRunTotal = kRunH5Attr | kJson | kSweepTask;
constexpr QuantitySpec<ProtocolResult> kRun[] = {
    {.name = "pressure_bracketed",
     .unit = "1",
     .meaning = "pressure_target: 1 when a probe below the target was kept, 0: open bracket",
     .places = kRunTotal,
     .at = JAMDEM_AT(ProtocolResult, pressure_bracketed),
     .has = searched,
     .group = "probes"},
    {.name = "E",
     .unit = "k_n",
     .meaning = "Young's modulus of the biaxial test",
     .places = kRunTotal,
     .at = JAMDEM_AT(ProtocolResult, E),
     .has = tested,
     .group = "biaxial"},
    {.name = "nu",
     .unit = "1",
     .meaning = "Poisson ratio of the biaxial test",
     .places = kRunTotal,
     .at = JAMDEM_AT(ProtocolResult, nu),
     .has = tested,
     .group = "biaxial"},
    {.name = "relaxations",
     .unit = "1",
     .meaning = "relaxations run (main path and forks)",
     .places = kRunTotal,
     .at = JAMDEM_AT(ProtocolResult, relaxations),
     .group = "relaxations"},
    {.name = "relax_guard_hits",
     .unit = "1",
     .meaning = "relaxations stopped by protocol.max_relax_steps",
     .places = kRunTotal,
     .at = JAMDEM_AT(ProtocolResult, relax_guard_hits),
     .group = "relaxations"},
    {.name = "relax_steps_total",
     .unit = "1",
     .meaning = "steps of every relaxation",
     .places = kRunTotal,
     .at = JAMDEM_AT(ProtocolResult, relax_steps_total),
     .group = "relaxations"},
    {.name = "relax_steps_min",
     .unit = "1",
     .meaning = "fewest steps of a relaxation",
     .places = kRunTotal,
     .at = JAMDEM_AT(ProtocolResult, relax_stats.min),
     .has = relaxed,
     .group = "relaxations"},
    {.name = "relax_steps_median",
     .unit = "1",
     .meaning = "median steps of a relaxation (the lower middle one)",
     .places = kRunTotal,
     .at = JAMDEM_AT(ProtocolResult, relax_stats.median),
     .has = relaxed,
     .group = "relaxations"},
    {.name = "relax_steps_max",
     .unit = "1",
     .meaning = "most steps of a relaxation",
     .places = kRunTotal,
     .at = JAMDEM_AT(ProtocolResult, relax_stats.max),
     .has = relaxed,
     .group = "relaxations"},
    {.name = "relax_static_literal",
     .unit = "1",
     .meaning = "relaxations that met the paper's criterion too, total KE < ke_threshold",
     .places = kRunTotal,
     .at = JAMDEM_AT(ProtocolResult, literal_static),
     .checkpoint = "literal_static",
     .group = "relaxations"},
    {.name = "relax_unjammed",
     .unit = "1",
     .meaning = "relaxations that ended unjammed (no load-bearing network)",
     .places = kRunTotal,
     .at = JAMDEM_AT(ProtocolResult, unjammed),
     .checkpoint = "unjammed",
     .group = "relaxations"},
    {.name = "dt_over_limit",
     .unit = "1",
     .meaning = "largest run.dt / dt_crit over the run's measured packings",
     .places = kRunTotal,
     .at = JAMDEM_AT(ProtocolResult, dt_over_limit),
     .has = relaxed,
     .group = "relaxations"},
    {.name = "steps_total",
     .unit = "1",
     .meaning = "every step run, main path and forks",
     .places = kRunTotal,
     .at = JAMDEM_AT(ProtocolResult, steps_total)},
};

#undef JAMDEM_AT

}  // namespace

std::span<const QuantitySpec<CompactionSample>> compaction_quantities() { return kCompaction; }
std::span<const QuantitySpec<Probe>> probe_quantities() { return kProbe; }
std::span<const QuantitySpec<CurvePoint>> curve_point_quantities() { return kCurvePoint; }
std::span<const QuantitySpec<BiaxialPoint>> biaxial_point_quantities() { return kBiaxialPoint; }
std::span<const QuantitySpec<PhiC>> phi_c_quantities() { return kPhiC; }
std::span<const QuantitySpec<ProtocolResult>> run_quantities() { return kRun; }

}  // namespace jamdem
