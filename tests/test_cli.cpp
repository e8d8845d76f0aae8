// The command line end to end: repeatable state hashes, a head-on collision against the
// closed-form restitution (docs/model.md), the HDF5 layout of --out, --help and `backends`.
#include <gtest/gtest.h>
#include <hdf5.h>
#include <sys/wait.h>
#include <unistd.h>

#include <atomic>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <numbers>
#include <regex>
#include <sstream>
#include <string>
#include <vector>

#include "backends/backend.hpp"
#include "driver/scene/scene.hpp"
#include "driver/scene/setup.hpp"
#include "kernels/state_hash.hpp"
#include "bin_util.hpp"
#include "h5_file.hpp"
#include "test_util.hpp"

namespace fs = std::filesystem;

namespace {

using jamdem::test::H5File;
using jamdem::test::Result;
using jamdem::test::run_bin;
using jamdem::test::slurp;
using jamdem::test::TempDir;

std::string last_line(const std::string& s) {
  std::istringstream is(s);
  std::string line, last;
  while (std::getline(is, line))
    if (!line.empty()) last = line;
  return last;
}

// Flat JSON object of numbers and strings -> map of raw value texts.
std::map<std::string, std::string> parse_json(const std::string& line) {
  std::map<std::string, std::string> m;
  static const std::regex kv("\"([a-z_]+)\":(\"[^\"]*\"|[-+0-9.eE]+|null)");
  for (auto it = std::sregex_iterator(line.begin(), line.end(), kv); it != std::sregex_iterator(); ++it) {
    std::string v = (*it)[2];
    if (!v.empty() && v.front() == '"') v = v.substr(1, v.size() - 2);
    m[(*it)[1]] = v;
  }
  return m;
}

const char* kGasScene = "[particles]\ncount = 80\nphi = 0.5\nseed = 3\nspeed = 1.0\n[run]\nsteps = 300\n";

// NAME.toml: the disks of NAME.csv (rows of id,x,y,vx,vy,omega,diameter) in a 10 x 10 box,
// run for `steps` steps.
void csv_scene(const TempDir& d, const std::string& name, const std::string& rows, int steps) {
  d.file(name + ".csv", "id,x,y,vx,vy,omega,diameter\n" + rows);
  d.file(name + ".toml",
         "[box]\nwidth = 10\n[particles]\nfile = \"" + name + ".csv\"\n[run]\nsteps = " + std::to_string(steps) + "\n");
}

// ---- tests ----

TEST(Cli, JsonStateHashIsRepeatable) {
  const TempDir d("hash");
  d.file("gas.toml", kGasScene);
  const auto a = run_bin(d, "run gas.toml --json");
  const auto b = run_bin(d, "run gas.toml --json");
  ASSERT_EQ(a.rc, 0) << a.err;
  ASSERT_EQ(b.rc, 0) << b.err;
  const auto ja = parse_json(last_line(a.out)), jb = parse_json(last_line(b.out));
  ASSERT_TRUE(ja.count("state_hash")) << "last line of stdout is not the JSON summary:\n" << a.out;
  EXPECT_TRUE(std::regex_match(ja.at("state_hash"), std::regex("[0-9a-f]{16}"))) << ja.at("state_hash");
  EXPECT_EQ(ja.at("state_hash"), jb.at("state_hash"));
  EXPECT_EQ(ja.at("steps"), "300");
  EXPECT_EQ(ja.at("n_particles"), "80");
  // the default backend is the fastest this CPU runs, named as what it resolved to
  EXPECT_TRUE(ja.at("backend") == "scalar" || ja.at("backend").rfind("simd:", 0) == 0) << ja.at("backend");
  const auto sc = run_bin(d, "run gas.toml --json --quiet --backend scalar");
  ASSERT_EQ(sc.rc, 0) << sc.err;
  EXPECT_EQ(parse_json(last_line(sc.out)).at("backend"), "scalar");
  EXPECT_EQ(parse_json(last_line(sc.out)).at("state_hash"), ja.at("state_hash"));
  // --quiet --json prints the JSON alone, with the same hash
  const auto q = run_bin(d, "run gas.toml --json --quiet");
  ASSERT_EQ(q.rc, 0) << q.err;
  EXPECT_EQ(q.out.find('\n'), q.out.size() - 1) << "--quiet --json should print one line:\n" << q.out;
  EXPECT_EQ(parse_json(last_line(q.out)).at("state_hash"), ja.at("state_hash"));
  // the hash depends on the state: another seed, or one step fewer, gives another hash
  const auto c = run_bin(d, "run gas.toml --set particles.seed=4 --json --quiet");
  ASSERT_EQ(c.rc, 0) << c.err;
  EXPECT_NE(parse_json(last_line(c.out)).at("state_hash"), ja.at("state_hash"));
  const auto e = run_bin(d, "run gas.toml --set run.steps=299 --json --quiet");
  ASSERT_EQ(e.rc, 0) << e.err;
  EXPECT_NE(parse_json(last_line(e.out)).at("state_hash"), ja.at("state_hash"));
}

// The binary and the library agree: the same scene stepped in-process has the hash the
// binary prints.
TEST(Cli, JsonStateHashEqualsInProcessRun) {
  const TempDir d("inprocess");
  d.file("gas.toml", kGasScene);
  const auto r = run_bin(d, "run gas.toml --json --quiet");
  ASSERT_EQ(r.rc, 0) << r.err;
  const jamdem::Scene sc = jamdem::load_scene_file((d.path() / "gas.toml").string(), {});
  jamdem::System s;
  jamdem::build_system(sc, s);
  auto b = jamdem::make_backend("scalar", 1);
  for (std::uint64_t k = 0; k < sc.steps; ++k) b->step(s);
  EXPECT_EQ(parse_json(last_line(r.out)).at("state_hash"), jamdem::hash_hex(jamdem::state_hash(s)));
}

TEST(Cli, HeadOnCollisionReproducesClosedFormRestitution) {
  const TempDir d("restitution");
  csv_scene(d, "pair", "0,4.4,5,0.5,0,0,1\n1,5.6,5,-0.5,0,0,1\n", 400);
  const auto r = run_bin(d, "run pair.toml --out pair.h5 --json --quiet");
  ASSERT_EQ(r.rc, 0) << r.err;
  const H5File f((d.path() / "pair.h5").string());
  ASSERT_TRUE(f.ok());
  const auto id = f.uints("/state/id");
  const auto vx = f.doubles("/state/vx"), vy = f.doubles("/state/vy"), x = f.doubles("/state/x");
  ASSERT_EQ(id.size(), 2u);
  ASSERT_EQ(vx.size(), 2u);
  ASSERT_EQ(id[0], 0u);
  ASSERT_EQ(id[1], 1u);

  // e = exp(-pi g / w), g = eta_n / (2 meff), w = sqrt(kn/meff - g^2), meff = m/2.
  const double m = std::numbers::pi / 4.0;  // d = 1, rho = 1
  const double meff = m * m / (m + m);
  const double g = 0.35 / (2.0 * meff), w = std::sqrt(1.0 / meff - g * g);
  const double e_closed = std::exp(-std::numbers::pi * g / w);
  EXPECT_NEAR(e_closed, 0.401, 5e-4);  // docs/model.md's number for a large-large pair

  const double v_rel_before = 0.5 - (-0.5);
  const double e = (vx[1] - vx[0]) / v_rel_before;
  EXPECT_NEAR(e / e_closed, 1.0, 0.01) << "e = " << e << ", closed form " << e_closed;
  EXPECT_LT(vx[0], 0.0);
  EXPECT_GT(vx[1], 0.0);
  EXPECT_NEAR(vx[0] + vx[1], 0.0, 1e-12) << "momentum not conserved";
  EXPECT_NEAR(vy[0], 0.0, 1e-12);
  EXPECT_NEAR(vy[1], 0.0, 1e-12);
  // they separated and never reached a wall
  EXPECT_GT(x[1] - x[0], 1.0);
  EXPECT_GT(x[0], 0.5);
  EXPECT_LT(x[1], 9.5);
  // the JSON agrees: no contacts left, KE_after / KE_before = e^2
  const auto j = parse_json(last_line(r.out));
  EXPECT_EQ(j.at("n_contacts"), "0");
  const double ke_before = 2 * 0.5 * m * 0.25;
  EXPECT_NEAR(std::stod(j.at("kinetic_energy")) / ke_before, e * e, 1e-6);
  // and the summary prints it (README: "two disks: restitution 0.401")
  const auto t = run_bin(d, "run pair.toml --png \"\"");
  ASSERT_EQ(t.rc, 0) << t.err;
  char want[64];
  std::snprintf(want, sizeof want, "restitution      %.4f (two disks", e);
  EXPECT_NE(t.out.find(want), std::string::npos) << t.out;
}

TEST(Cli, OutWritesTheDocumentedHdf5Layout) {
  const TempDir d("layout");
  d.file("gas.toml", kGasScene);
  const auto r = run_bin(d, "run gas.toml --out run.h5 --json --quiet");
  ASSERT_EQ(r.rc, 0) << r.err;
  EXPECT_FALSE(fs::exists(d.path() / "run.h5.partial"));
  const H5File f((d.path() / "run.h5").string());
  ASSERT_TRUE(f.ok()) << "cannot open run.h5";
  EXPECT_TRUE(f.is_group("/state"));
  EXPECT_TRUE(f.is_group("/contacts"));
  EXPECT_TRUE(f.is_group("/timeseries"));
  EXPECT_TRUE(f.is_dataset("/scene"));
  EXPECT_FALSE(f.is_group("/scene"));
  EXPECT_EQ(f.string_attr("/", "status"), "complete");

  const auto j = parse_json(last_line(r.out));
  // /state: every particle once, in id order, with the run's state hash
  const auto ids = f.uints("/state/id");
  ASSERT_EQ(ids.size(), 80u);
  for (std::size_t k = 0; k < ids.size(); ++k) EXPECT_EQ(ids[k], k);
  for (const char* n :
       {"/state/x", "/state/y", "/state/vx", "/state/vy", "/state/theta", "/state/omega", "/state/diameter"})
    EXPECT_EQ(f.doubles(n).size(), 80u) << n;
  EXPECT_EQ(f.doubles("/state/box").size(), 4u);
  EXPECT_EQ(f.string_attr("/state", "state_hash"), j.at("state_hash"));
  EXPECT_NE(f.string_attr("/", "summary").find(j.at("state_hash")), std::string::npos);
  // /contacts: one row per touching pair or wall contact, as counted in the JSON
  const auto ci = f.ints("/contacts/i"), cj = f.ints("/contacts/j");
  EXPECT_EQ(std::to_string(ci.size()), j.at("n_contacts"));
  EXPECT_EQ(cj.size(), ci.size());
  for (const char* n : {"/contacts/fn", "/contacts/ft", "/contacts/ut"}) EXPECT_EQ(f.doubles(n).size(), ci.size()) << n;
  std::size_t walls = 0;
  for (std::size_t k = 0; k < cj.size(); ++k) {
    EXPECT_GE(cj[k], -4);
    EXPECT_NE(ci[k], cj[k]);
    walls += cj[k] < 0;
  }
  EXPECT_EQ(std::to_string(walls), j.at("n_wall_contacts"));
  // /timeseries: one sample at step 0 and every steps/100 = 3 steps after
  const auto st = f.read<std::uint64_t>("/timeseries/step", H5T_NATIVE_UINT64);
  ASSERT_EQ(st.size(), 101u);
  EXPECT_EQ(st.front(), 0u);
  EXPECT_EQ(st.back(), 300u);
  for (const char* n :
       {"/timeseries/time", "/timeseries/kinetic_energy", "/timeseries/potential_energy", "/timeseries/pressure_wall"})
    EXPECT_EQ(f.doubles(n).size(), st.size()) << n;
  // /scene: the resolved scene
  const std::string scene = f.string_dataset("/scene");
  EXPECT_NE(scene.find("[box]"), std::string::npos) << scene;
  EXPECT_NE(scene.find("count = 80"), std::string::npos) << scene;
  EXPECT_NE(scene.find("steps = 300"), std::string::npos) << scene;
}

// The /scene of a run ("every default filled in") is itself an input that reproduces the run.
void expect_stored_scene_reproduces(const TempDir& d, const std::string& scene_file) {
  const auto r = run_bin(d, "run " + scene_file + " --out first.h5 --json --quiet");
  ASSERT_EQ(r.rc, 0) << r.err;
  std::string scene;
  {
    const H5File f((d.path() / "first.h5").string());
    ASSERT_TRUE(f.ok());
    scene = f.string_dataset("/scene");
  }
  ASSERT_FALSE(scene.empty());
  d.file("resolved.toml", scene);
  const auto again = run_bin(d, "run resolved.toml --json --quiet");
  ASSERT_EQ(again.rc, 0) << "the stored scene is not a valid input:\n" << again.err << "\n" << scene;
  EXPECT_EQ(parse_json(last_line(again.out)).at("state_hash"), parse_json(last_line(r.out)).at("state_hash"))
      << "the stored scene does not reproduce the run:\n"
      << scene;
}

TEST(Cli, StoredSceneOfAFileRunReproducesTheRun) {
  const TempDir d("resolved_file");
  d.file("pair.csv", "id,x,y,vx,vy,omega,diameter\n0,4.4,5,0.5,0.1,0,1\n1,5.6,5,-0.5,0,0.2,1\n");
  d.file("pair.toml",
         "[box]\nwidth = 10\n[particles]\nfile = \"pair.csv\"\n[contact]\nmu = 0.3\n"
         "[run]\nsteps = 200\nintegrator = \"verlet\"\n");
  expect_stored_scene_reproduces(d, "pair.toml");
}

// BUG (reported, not fixed here): Scene::resolved_toml() writes box.width, particles.count
// and particles.phi together, which parse_scene rejects as over-determined, so the /scene of
// every generated run is not a valid input. Enable when fixed.
TEST(Cli, StoredSceneOfAGeneratedRunReproducesTheRun) {
  const TempDir d("resolved_gen");
  d.file("gas.toml", kGasScene);
  expect_stored_scene_reproduces(d, "gas.toml");
}

// `jamdem --version` names the version and the commit of the build; the run's HDF5 file,
// its checkpoint and its JSON summary record the same commit; it is the source tree's HEAD.
TEST(Cli, VersionNamesTheCommitAndTheOutputsRecordIt) {
  const TempDir d("version");
  const auto v = run_bin(d, "--version");
  ASSERT_EQ(v.rc, 0) << v.err;
  std::smatch m;
  ASSERT_TRUE(std::regex_match(
      v.out, m, std::regex("jamdem " JAMDEM_VERSION " \\(commit (([0-9a-f]{7,40})(-dirty)?|unknown)\\)\n")))
      << v.out;
  const std::string commit = m[1];
  d.file("gas.toml", kGasScene);
  const auto r = run_bin(d, "run gas.toml --out run.h5 --json --quiet --checkpoint c.h5 --every-steps 100");
  ASSERT_EQ(r.rc, 0) << r.err;
  const auto j = parse_json(last_line(r.out));
  EXPECT_EQ(j.at("engine_commit"), commit);
  EXPECT_EQ(j.at("engine"), "jamdem " JAMDEM_VERSION);
  const H5File f((d.path() / "run.h5").string());
  EXPECT_EQ(f.string_attr("/", "engine_commit"), commit);
  EXPECT_NE(f.string_attr("/", "command_line").find("run gas.toml --out run.h5"), std::string::npos);
  const H5File c((d.path() / "c.h5").string());  // the checkpoint too
  EXPECT_EQ(c.string_attr("/", "engine_commit"), commit);
  const auto head = jamdem::run_child({"/usr/bin/git", "-C", JAMDEM_SOURCE_DIR, "rev-parse", "HEAD"},
                                      {"", (d.path() / "head.txt").string(), "/dev/null"});
  if (!head.ok()) GTEST_SKIP() << "no git repository at " << JAMDEM_SOURCE_DIR;
  EXPECT_NE(commit, "unknown");
  EXPECT_EQ(slurp(d.path() / "head.txt").rfind(m[2].str(), 0), 0u) << "HEAD is not the built commit " << commit;
}

// A scene read from a CSV prints the packing fraction of its disks in its box (it printed
// 0.0000, the generated scenes' resolved phi, which a file scene does not have).
TEST(Cli, CsvScenePrintsItsInitialPhi) {
  const TempDir d("csv_phi");
  csv_scene(d, "s", "0,2,2,0,0,0,1\n1,5,5,0,0,0,1\n2,8,2,0,0,0,2\n", 10);
  const auto r = run_bin(d, "run s.toml --png \"\"");
  ASSERT_EQ(r.rc, 0) << r.err;
  const double phi = std::numbers::pi / 4 * (1 + 1 + 4) / 100;  // 0.0471
  char want[64];
  std::snprintf(want, sizeof want, "(initial phi %.4f)", phi);
  EXPECT_NE(r.out.find(want), std::string::npos) << r.out;
}

// --out '' and --png '' turn off the outputs a scene names (output.hdf5, output.png); not
// given, the scene's are written.
TEST(Cli, EmptyOutAndPngTurnOffTheScenesOutputs) {
  const TempDir d("no_outputs");
  d.file("gas.toml", std::string(kGasScene) + "[output]\nhdf5 = \"g.h5\"\npng = \"g.png\"\n");
  const auto a = run_bin(d, "run gas.toml --png '' --quiet");
  ASSERT_EQ(a.rc, 0) << a.err;
  EXPECT_TRUE(fs::exists(d.path() / "g.h5"));
  EXPECT_FALSE(fs::exists(d.path() / "g.png"));
  fs::remove(d.path() / "g.h5");
  const auto b = run_bin(d, "run gas.toml --out '' --png '' --quiet");
  ASSERT_EQ(b.rc, 0) << b.err;
  EXPECT_FALSE(fs::exists(d.path() / "g.h5"));
  EXPECT_FALSE(fs::exists(d.path() / "g.png"));
}

TEST(Cli, RunHelpExitsZero) {
  const TempDir d("help");
  const auto r = run_bin(d, "run --help");
  EXPECT_EQ(r.rc, 0);
  EXPECT_NE(r.out.find("Usage"), std::string::npos) << r.out;
  for (const char* opt : {"--set", "--backend", "--out", "--json", "--quiet"})
    EXPECT_NE(r.out.find(opt), std::string::npos) << opt;
}

TEST(Cli, BackendsListsScalar) {
  const TempDir d("backends");
  const auto r = run_bin(d, "backends");
  EXPECT_EQ(r.rc, 0);
  EXPECT_TRUE(std::regex_search(r.out, std::regex("(^|\n)scalar +available"))) << r.out;
}

TEST(Cli, NoSubcommandIsAnError) {
  const TempDir d("nosub");
  EXPECT_NE(run_bin(d, "").rc, 0);
  EXPECT_NE(run_bin(d, "frobnicate").rc, 0);
}

TEST(Cli, DefaultScenePrintsAParsableScene) {
  const TempDir d("default");
  const auto r = run_bin(d, "default-scene");
  ASSERT_EQ(r.rc, 0);
  EXPECT_EQ(r.out, jamdem::kDefaultScene);
  EXPECT_NO_THROW(jamdem::parse_scene(r.out, "default.toml", {}));
}

// ---- protocols through the binary ----

// A small protocol scene: compaction to phi 0.78, relaxation, a two-step biaxial test.
const char* kCompactScene =
    "[particles]\ncount = 200\nseed = 4\n[protocol]\nkind = \"compact\"\nstrain_rate = 1e-2\n"
    "phi_target = 0.78\nmax_relax_steps = 800\n[biaxial]\nenabled = true\nincrements = 2\n";

TEST(CliProtocol, StoredSceneOfAProtocolRunReproducesTheRun) {
  const TempDir d("resolved_protocol");
  d.file("compact.toml", kCompactScene);
  expect_stored_scene_reproduces(d, "compact.toml");
}

TEST(CliProtocol, CompactWritesMeasurementsBiaxialPathAndJson) {
  const TempDir d("protocol_out");
  d.file("compact.toml", kCompactScene);
  const auto r = run_bin(d, "run compact.toml --out run.h5 --json");
  ASSERT_EQ(r.rc, 0) << r.err;
  const auto j = parse_json(last_line(r.out));
  for (const char* k : {"phi", "pressure_virial", "z", "z_no_rattlers", "psi6", "E", "nu", "static", "relax_steps"})
    EXPECT_TRUE(j.count(k) || last_line(r.out).find(std::string("\"") + k + "\"") != std::string::npos) << k;
  EXPECT_FALSE(j.count("phi_c"));  // only a pressure_curve measures it
  // the guard (800 steps) stops every relaxation here, and the run says so
  EXPECT_NE(last_line(r.out).find("\"static\":false"), std::string::npos);
  EXPECT_NE(r.out.find("NOT static"), std::string::npos) << r.out;
  EXPECT_NE(r.err.find("max_relax_steps"), std::string::npos) << r.err;
  const H5File f((d.path() / "run.h5").string());
  ASSERT_TRUE(f.ok());
  EXPECT_EQ(f.string_attr("/", "protocol"), "compact");
  EXPECT_NEAR(f.doubles("/measurements/phi").at(0), std::stod(j.at("phi")), 1e-9);
  EXPECT_EQ(f.doubles("/measurements/wall_pressure").size(), 4u);
  EXPECT_EQ(f.doubles("/measurements/stress_virial").size(), 4u);
  const auto phi = f.doubles("/compaction/phi");
  ASSERT_GT(phi.size(), 10u);
  EXPECT_GE(phi.back(), 0.78);
  EXPECT_LT(phi[phi.size() - 2], 0.78);  // stopped at the first jump past the target
  const auto eps = f.doubles("/biaxial/eps_yy");
  ASSERT_EQ(eps.size(), 3u);
  EXPECT_EQ(eps[0], 0.0);
  EXPECT_NEAR(eps[2], 0.01, 1e-12);
  EXPECT_EQ(f.doubles("/biaxial/sigma_yy").size(), 3u);
  EXPECT_EQ(f.doubles("/biaxial/z").size(), 3u);
  EXPECT_FALSE(f.is_group("/pressure_curve"));
}

// The "done": a pressure_curve scene at mu = 0 gives phi_c near 0.84 with the curve
// in HDF5 (driver/scenes/pressure_curve_mu0.toml: 1000 disks, strain rate 1.42e-3, 12
// targets, relaxations of at most 20,000 steps). Measured: fit 0.842, threshold 0.840
// (see the printed line); asked: both in [0.82, 0.86], the band of the paper's 0.842 and
// the spread of single small samples.
TEST(CliProtocol, FrictionlessPressureCurveGivesPhiCNear084) {
  const TempDir d("phic");
  const auto r =
      run_bin(d, "run '" JAMDEM_SOURCE_DIR "/driver/scenes/pressure_curve_mu0.toml' --out pc.h5 --json --quiet");
  ASSERT_EQ(r.rc, 0) << r.err;
  const auto j = parse_json(last_line(r.out));
  std::printf("[phi_c mu=0] fit %s +- %s, threshold %s +- %s\n", j.at("phi_c").c_str(), j.at("phi_c_error").c_str(),
              j.at("phi_c_threshold").c_str(), j.at("phi_c_threshold_error").c_str());
  ASSERT_NE(j.at("phi_c"), "null");
  ASSERT_NE(j.at("phi_c_threshold"), "null");
  EXPECT_NEAR(std::stod(j.at("phi_c")), 0.84, 0.02);
  EXPECT_NEAR(std::stod(j.at("phi_c_threshold")), 0.84, 0.02);
  const H5File f((d.path() / "pc.h5").string());
  ASSERT_TRUE(f.ok());
  const auto target = f.doubles("/pressure_curve/phi_target");
  const auto phi = f.doubles("/pressure_curve/phi"), p = f.doubles("/pressure_curve/pressure");
  ASSERT_EQ(target.size(), 12u);
  ASSERT_EQ(phi.size(), 12u);
  ASSERT_EQ(p.size(), 12u);
  EXPECT_LT(p.front(), 1e-4);  // unjammed
  EXPECT_GT(p.back(), 5e-3);   // jammed
  for (std::size_t k = 1; k < p.size(); ++k) EXPECT_GT(target[k], target[k - 1]);
}

// The default job with a small system: every printed quantity is there, and the PNG is drawn.
TEST(CliProtocol, DefaultJobPrintsTheValuesAndDrawsThePicture) {
  if (!jamdem::test::python_imports("matplotlib, h5py"))
    GTEST_SKIP() << "/usr/bin/python3 lacks matplotlib or h5py (.ci/setup installs them)";
  const TempDir d("default_job");
  const auto r = run_bin(d,
                         "run --set particles.count=200 --set protocol.max_relax_steps=600 "
                         "--set protocol.pressure_target=0.01 --set biaxial.increments=2 --json");
  ASSERT_EQ(r.rc, 0) << r.err;
  for (const char* k : {"packing", "phi", "Z", "psi_6", "biaxial", "E ", "nu", "wall time"})
    EXPECT_NE(r.out.find(k), std::string::npos) << k << " missing from:\n" << r.out;
  EXPECT_TRUE(fs::exists(d.path() / "jamdem_default.h5"));
  ASSERT_TRUE(fs::exists(d.path() / "jamdem_default.png")) << r.err;
  EXPECT_GT(fs::file_size(d.path() / "jamdem_default.png"), 10000u);
  const H5File f((d.path() / "jamdem_default.h5").string());
  EXPECT_TRUE(f.is_group("/probes"));
  EXPECT_TRUE(f.is_group("/biaxial"));
  // The picture marks the rattlers of /state (a legend entry with their count), and says
  // which state it draws: /state is the last biaxial increment, not the relaxed packing of
  // /measurements; and it is fit to print (tests/figure_checks.py).
  const auto rattler = f.uints("/state/rattler");
  std::size_t rattlers = 0;
  for (auto v : rattler) rattlers += v;
  ASSERT_GT(rattlers, 0u) << "the packing has no rattlers to mark";
  ASSERT_LT(rattlers, rattler.size());
  const std::string script = (fs::path(JAMDEM_BIN).parent_path() / "jamdem_plot.py").string();
  const auto c =
      jamdem::test::figure_checks(d, {"--require-any", "rattler (" + std::to_string(rattlers) + ")", "--require-any",
                                      "after biaxial increment 2 of 2", "--require-any", "$|F^n|$ = ", "--forbid",
                                      "psi6", "--", script, "jamdem_default.h5", "again.png"});
  EXPECT_EQ(c.rc, 0) << c.out << c.err;
}

}  // namespace

// Command-line errors are bad input for every subcommand: exit 2 and a message that names
// the problem, never CLI11's own codes (105-109); --help still exits 0.
TEST(CliExit, CommandLineErrorsExitTwoInEverySubcommand) {
  const TempDir d("cli_exit");
  const auto unknown = run_bin(d, "nonsense");
  EXPECT_EQ(unknown.rc, 2);
  EXPECT_NE(unknown.err.find("unknown subcommand 'nonsense'"), std::string::npos) << unknown.err;
  EXPECT_NE(unknown.err.find("run, check"), std::string::npos) << unknown.err;
  EXPECT_EQ(run_bin(d, "").rc, 2);
  for (const char* sub : {"run", "check", "accuracy", "figures", "sweep s.toml", "backends", "default-scene"}) {
    const auto r = run_bin(d, std::string(sub) + " --no-such-option");
    EXPECT_EQ(r.rc, 2) << sub << ": " << r.err;
    EXPECT_NE(r.err.find("--no-such-option"), std::string::npos) << sub << ": " << r.err;
    EXPECT_EQ(run_bin(d, std::string(sub) + " --help").rc, 0) << sub;
  }
  const auto missing = run_bin(d, "sweep");  // its file is required
  EXPECT_EQ(missing.rc, 2);
  EXPECT_NE(missing.err.find("required"), std::string::npos) << missing.err;
  const auto range = run_bin(d, "run --threads 0");
  EXPECT_EQ(range.rc, 2);
  EXPECT_NE(range.err.find("--threads"), std::string::npos) << range.err;
}
