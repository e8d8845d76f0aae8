// Bad input: every class ends in an InputError (API) or exit status 2 (binary) with a
// message that names the file, the line, the key (or CSV column) and what is allowed. A run
// that fails on bad input leaves no output file behind.
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <atomic>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <initializer_list>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include "backends/backend.hpp"
#include "driver/base/toml_text.hpp"
#include "driver/scene/scene.hpp"
#include "driver/scene/setup.hpp"
#include "bin_util.hpp"
#include "kernels/system.hpp"

using namespace jamdem;
namespace fs = std::filesystem;

namespace {

using jamdem::test::Result;
using jamdem::test::run_bin;
using jamdem::test::slurp;
using jamdem::test::TempDir;

// The message of the InputError f throws (a failure if it throws nothing or something else).
template <class F>
std::string input_error(F f) {
  try {
    f();
  } catch (const InputError& e) {
    return e.what();
  } catch (const std::exception& e) {
    ADD_FAILURE() << "expected InputError, got another exception: " << e.what();
    return "";
  }
  ADD_FAILURE() << "expected InputError, nothing was thrown";
  return "";
}

std::string scene_error(const std::string& text, const std::vector<std::string>& overrides = {}) {
  return input_error([&] { parse_scene(text, "bad.toml", overrides); });
}

#define EXPECT_HAS(msg, part) \
  EXPECT_NE(std::string(msg).find(part), std::string::npos) << "message lacks \"" << (part) << "\":\n" << (msg)

void expect_all(const std::string& msg, std::initializer_list<const char*> parts) {
  for (const char* p : parts) EXPECT_HAS(msg, p);
}

// ---- TOML keys, types, ranges ----

TEST(InputScene, ValidSceneParses) {
  const Scene s = parse_scene("[run]\ndt = 0.01\nsteps = 5\n[contact]\nmu = 0.0\n", "ok.toml", {});
  EXPECT_EQ(s.dt, 0.01);
  EXPECT_EQ(s.steps, 5u);
  EXPECT_EQ(s.law.mu, 0.0);
}

TEST(InputScene, UnknownKey) {
  const auto m = scene_error("[run]\ndt = 0.01\nstepz = 5\n");
  expect_all(m, {"bad.toml:3", "run.stepz", "unknown key", "steps", "dt"});
}

TEST(InputScene, UnknownSection) {
  const auto m = scene_error("[run]\ndt = 0.01\n\n[physics]\nmu = 0.1\n");
  expect_all(m, {"bad.toml:4", "physics", "unknown section", "box", "contact", "particles", "run"});
}

TEST(InputScene, WrongTypes) {
  expect_all(scene_error("[run]\n\ndt = \"fast\"\n"), {"bad.toml:3", "run.dt", "expected a number", "string"});
  expect_all(scene_error("[run]\nsteps = 1.5\n"), {"bad.toml:2", "run.steps", "expected an integer"});
  expect_all(scene_error("[contact]\nnormal_clamp = 1\n"),
             {"bad.toml:2", "contact.normal_clamp", "expected true or false"});
  expect_all(scene_error("[run]\nintegrator = 3\n"), {"bad.toml:2", "run.integrator", "adams", "verlet"});
  expect_all(scene_error("[particles]\ndiameters = 1.0\n"), {"bad.toml:2", "particles.diameters", "array"});
  expect_all(scene_error("run = 3\n"), {"bad.toml:1", "run", "table"});
}

// BUG (reported, not fixed here): docs/scenes.md promises the allowed range for a wrong
// type too, but Reader::real / Reader::integer (driver/scene/scene_reader.cpp) only say "expected a
// number, got string". Enable when fixed.
TEST(InputScene, WrongTypeMessagesNameTheAllowedRange) {
  expect_all(scene_error("[run]\ndt = \"fast\"\n"), {"bad.toml:2", "run.dt", "(0, inf)"});
  expect_all(scene_error("[contact]\nmu = true\n"), {"bad.toml:2", "contact.mu", "[0, inf)"});
  expect_all(scene_error("[run]\nsteps = 1.5\n"), {"bad.toml:2", "run.steps", "[0, "});
  expect_all(scene_error("[run]\nadams_order = \"3\"\n"), {"bad.toml:2", "run.adams_order", "[1, 5]"});
}

TEST(InputScene, ValuesOutOfRange) {
  expect_all(scene_error("[contact]\nmu = -0.1\n"), {"bad.toml:2", "contact.mu", "-0.1", "[0, inf)"});
  expect_all(scene_error("[contact]\nkn = 0\n"), {"bad.toml:2", "contact.kn", "(0, inf)"});
  expect_all(scene_error("[run]\nadams_order = 9\n"), {"bad.toml:2", "run.adams_order", "9", "[1, 5]"});
  expect_all(scene_error("[run]\nskin = 20\n"), {"bad.toml:2", "run.skin", "(0, 10]"});
  expect_all(scene_error("[run]\nsteps = -1\n"), {"bad.toml:2", "run.steps", "out of range"});
  expect_all(scene_error("[particles]\nphi = 1.2\n"), {"bad.toml:2", "particles.phi", "(0, 1)"});
  expect_all(scene_error("[particles]\nfractions = [0.5, 1.5]\n"), {"bad.toml:2", "particles.fractions", "[0, 1]"});
  expect_all(scene_error("[particles]\ndiameters = [1.0, -0.5]\n"), {"bad.toml:2", "particles.diameters", "(0, inf)"});
  expect_all(scene_error("[run]\nintegrator = \"euler\"\n"),
             {"bad.toml:2", "run.integrator", "euler", "adams", "verlet"});
  expect_all(scene_error("[contact]\nslip = \"sticky\"\n"), {"bad.toml:2", "contact.slip", "literal", "truncate"});
}

TEST(InputScene, NegativeAndZeroDt) {
  for (const char* v : {"-0.01", "0", "0.0", "-0.0", "-1"}) {
    const auto m = scene_error(std::string("[run]\ndt = ") + v + "\n");
    expect_all(m, {"bad.toml:2", "run.dt", "(0, inf)"});
  }
}

TEST(InputScene, NanAndInfLiterals) {
  for (const char* v : {"nan", "+nan", "-nan", "inf", "+inf", "-inf"}) {
    const auto m = scene_error(std::string("[run]\nsteps = 3\ndt = ") + v + "\n");
    expect_all(m, {"bad.toml:3", "run.dt", "not finite", "(0, inf)"});
  }
  expect_all(scene_error("[contact]\nkn = inf\n"), {"bad.toml:2", "contact.kn", "not finite"});
  expect_all(scene_error("[particles]\ndiameters = [1.0, nan]\n"), {"bad.toml:2", "particles.diameters", "not finite"});
  expect_all(scene_error("", {"run.dt=nan"}), {"--set run.dt=nan", "run.dt", "not finite"});
}

TEST(InputScene, BadSetSyntax) {
  for (const char* ov : {"runsteps", "run.steps", "a.b.c=1", ".dt=1", "run.=1"}) {
    const auto m = scene_error("", {ov});
    expect_all(m, {"--set", ov, "section.key=value"});
  }
  // not valid TOML: strings need quotes, empty values are not values
  expect_all(scene_error("", {"run.integrator=verlet"}), {"--set run.integrator=verlet", "quotes"});
  expect_all(scene_error("", {"run.dt="}), {"--set run.dt=", "not valid TOML"});
  // valid syntax, bad key or value: same messages as in a file, naming the --set
  expect_all(scene_error("", {"run.foo=1"}), {"--set run.foo=1", "run.foo", "unknown key"});
  expect_all(scene_error("", {"run.adams_order=0"}), {"--set run.adams_order=0", "run.adams_order", "[1, 5]"});
  expect_all(scene_error("", {"nosuch.key=1"}), {"nosuch", "unknown section"});
  // and a good --set works
  EXPECT_EQ(parse_scene("[run]\ndt = 0.1\n", "ok.toml", {"run.dt=0.005"}).dt, 0.005);
}

// BUG (reported, not fixed here): a --set that adds an unknown section is reported as
// "unknown file:1: key 'nosuch'": the table made by apply_override has no location, so the
// message does not name the --set. Enable when fixed.
TEST(InputScene, SetOfAnUnknownSectionNamesTheSet) {
  const auto m = scene_error("", {"nosuch.key=1"});
  expect_all(m, {"--set nosuch.key=1", "nosuch", "unknown section"});
  EXPECT_EQ(m.find("unknown file"), std::string::npos) << m;
}

TEST(InputScene, OverDeterminedBox) {
  const auto m = scene_error("[box]\nwidth = 20\n[particles]\ncount = 100\nphi = 0.4\n");
  expect_all(
      m, {"bad.toml:5", "particles.phi", "over-determine", "box.width", "particles.count", "give two of the three"});
  // any two of the three are fine
  EXPECT_NO_THROW(parse_scene("[box]\nwidth = 20\n[particles]\ncount = 100\n", "ok.toml", {}));
  EXPECT_NO_THROW(parse_scene("[box]\nwidth = 20\n[particles]\nphi = 0.4\n", "ok.toml", {}));
  EXPECT_NO_THROW(parse_scene("[particles]\ncount = 100\nphi = 0.4\n", "ok.toml", {}));
  // too many disks for the box
  expect_all(scene_error("[box]\nwidth = 5\n[particles]\ncount = 100\n"), {"bad.toml:2", "box.width", "phi"});
}

TEST(InputScene, InconsistentSpecies) {
  expect_all(scene_error("[particles]\ndiameters = [1.0, 0.5, 0.3]\nfractions = [0.5, 0.5]\n"),
             {"bad.toml:3", "particles.fractions", "3"});
  expect_all(scene_error("[particles]\nfractions = [0.5, 0.4]\n"), {"bad.toml:2", "particles.fractions", "sum to 1"});
}

TEST(InputScene, TomlSyntaxErrorNamesTheFile) {
  const auto m = scene_error("[run]\ndt = = 3\n");
  expect_all(m, {"bad.toml", "syntax"});
}

TEST(InputScene, NestingIsBoundedBeforeParsing) {
  const auto nested = [](int n) { return "[run]\nsteps = " + std::string(n, '[') + std::string(n, ']') + "\n"; };
  EXPECT_NO_THROW(check_toml_nesting(nested(32), "a.toml"));
  try {
    check_toml_nesting(nested(33), "a.toml");
    ADD_FAILURE() << "33 levels accepted";
  } catch (const InputError& e) {
    expect_all(e.what(), {"a.toml:2:", "nested more than 32 deep"});
  }
  // Brackets in strings (basic, literal, multi-line, with escaped quotes) and comments are
  // not nesting, and the line counts them.
  const std::string quiet = "# [[[[ {{{{ " + std::string(40, '[') + "\n[output]\nhdf5 = \"a\\\"" +
                            std::string(40, '[') + ".h5\"\npng = '" + std::string(40, '{') + ".png'\nx = \"\"\"\n" +
                            std::string(40, '[') + "\n\"\"\"\ny = '''" + std::string(40, '[') + "'''\n";
  EXPECT_NO_THROW(check_toml_nesting(quiet, "q.toml"));
  EXPECT_NO_THROW(parse_toml_text(quiet, "q.toml"));
  try {
    check_toml_nesting(quiet + "z = " + std::string(40, '{'), "q.toml");
    ADD_FAILURE() << "40 open inline tables after the strings accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("q.toml:9:"), std::string::npos) << e.what();
  }
}

TEST(InputScene, MissingSceneFile) {
  const TempDir d("missing");
  const std::string path = (d.path() / "nope.toml").string();
  const auto m = input_error([&] { load_scene_file(path, {}); });
  expect_all(m, {"nope.toml", "cannot read"});
}

TEST(InputScene, UnknownBackend) {
  try {
    make_backend("gpu-magic", 1);
    ADD_FAILURE() << "no exception";
  } catch (const std::invalid_argument& e) {
    expect_all(e.what(), {"gpu-magic", "scalar"});
  }
  EXPECT_THROW(make_backend("scalar", 4), std::invalid_argument);
  EXPECT_NO_THROW(make_backend("scalar", 1));
}

// ---- CSV particles ----

const char* kHeader = "id,x,y,vx,vy,omega,diameter\n";

struct CsvCase {
  TempDir dir{"csv"};
  std::string csv_path;
  Scene scene;
  CsvCase(const std::string& csv, const std::string& extra = "", bool write_csv = true) {
    if (write_csv)
      csv_path = dir.file("p.csv", csv);
    else
      csv_path = (dir.path() / "p.csv").string();
    scene = parse_scene("[box]\nwidth = 10\n[particles]\nfile = \"p.csv\"\n" + extra,
                        (dir.path() / "scene.toml").string(), {}, dir.path().string());
  }
  std::string error() {
    System s;
    return input_error([&] { build_system(scene, s); });
  }
};

TEST(InputCsv, ValidFileBuildsInAnyColumnOrder) {
  CsvCase c("# a comment\n\ndiameter,omega,vy,vx,y,x,id\n1,0.5,0,0.1,2,3,7\n0.7142857142857143,0,0,0,5,5,9\n");
  System s;
  ASSERT_NO_THROW(build_system(c.scene, s));
  ASSERT_EQ(s.p.n, 2u);
  EXPECT_EQ(s.p.id[0], 7u);
  EXPECT_EQ(s.p.x[0], 3.0);
  EXPECT_EQ(s.p.y[0], 2.0);
  EXPECT_EQ(s.p.vx[0], 0.1);
  EXPECT_EQ(s.p.omega[0], 0.5);
  EXPECT_EQ(s.p.diameter[1], 1.0 / 1.4);
}

TEST(InputCsv, MissingFile) {
  CsvCase c("", "", /*write_csv=*/false);
  expect_all(c.error(), {"p.csv", "cannot read"});
}

TEST(InputCsv, EmptyFile) {
  CsvCase c("# only a comment\n");
  expect_all(c.error(), {"p.csv", "empty", "id,x,y,vx,vy,omega,diameter"});
}

TEST(InputCsv, BadNumber) {
  CsvCase c(std::string(kHeader) + "0,1,1,0,0,0,1\n1,2.x,5,0,0,0,1\n");
  expect_all(c.error(), {"p.csv:3", "column 'x'", "2.x", "not a number"});
  CsvCase e(std::string(kHeader) + "0,1,1,0,0,0,1\n1,5,5,,0,0,1\n");
  expect_all(e.error(), {"p.csv:3", "column 'vx'", "not a number"});
}

TEST(InputCsv, MissingOrUnknownColumn) {
  CsvCase c("id,x,y,vx,vy,omega\n0,1,1,0,0,0\n");
  expect_all(c.error(), {"p.csv:1", "diameter"});
  CsvCase u("id,x,y,z,vx,vy,omega,diameter\n0,1,1,0,0,0,0,1\n");
  expect_all(u.error(), {"p.csv:1", "'z'", "id,x,y,vx,vy,omega,diameter"});
}

TEST(InputCsv, WrongFieldCount) {
  CsvCase few(std::string(kHeader) + "0,1,1,0,0,0,1\n1,5,5,0,0,1\n");
  expect_all(few.error(), {"p.csv:3", "expected 7 fields, found 6"});
  CsvCase many(std::string(kHeader) + "0,1,1,0,0,0,1,9\n");
  expect_all(many.error(), {"p.csv:2", "expected 7 fields, found 8"});
  CsvCase trailing(std::string(kHeader) + "0,1,1,0,0,0,1,\n");
  expect_all(trailing.error(), {"p.csv:2", "found 8"});
}

TEST(InputCsv, NanAndInf) {
  for (const char* v : {"nan", "NaN", "inf", "-inf", "infinity"}) {
    CsvCase c(std::string(kHeader) + "0,1,1,0,0,0,1\n1,5," + v + ",0,0,0,1\n");
    expect_all(c.error(), {"p.csv:3", "column 'y'", "not finite"});
  }
  CsvCase d(std::string(kHeader) + "0,1,1,0,0,nan,1\n");
  expect_all(d.error(), {"p.csv:2", "column 'omega'", "not finite"});
}

TEST(InputCsv, BadIdAndDiameter) {
  CsvCase neg(std::string(kHeader) + "-1,1,1,0,0,0,1\n");
  expect_all(neg.error(), {"p.csv:2", "column 'id'", "[0, "});
  CsvCase frac(std::string(kHeader) + "1.5,1,1,0,0,0,1\n");
  expect_all(frac.error(), {"p.csv:2", "column 'id'", "integer"});
  CsvCase zero(std::string(kHeader) + "0,1,1,0,0,0,0\n");
  expect_all(zero.error(), {"p.csv:2", "column 'diameter'", "> 0"});
  CsvCase dup(std::string(kHeader) + "4,1,1,0,0,0,1\n4,5,5,0,0,0,1\n");
  expect_all(dup.error(), {"p.csv:3", "id 4", "duplicate"});
}

TEST(InputCsv, ParticlesOutsideTheBox) {
  CsvCase out(std::string(kHeader) + "0,1,1,0,0,0,1\n1,11,5,0,0,0,1\n");
  expect_all(out.error(), {"p.csv:3", "particle id 1", "outside the box", "[0, 10]"});
  CsvCase below(std::string(kHeader) + "0,5,-0.1,0,0,0,1\n");
  expect_all(below.error(), {"p.csv:2", "particle id 0", "outside the box"});
  // centre inside, disk crossing a wall: rejected unless allow_overlap, which is named
  CsvCase wall(std::string(kHeader) + "0,1,1,0,0,0,1\n1,9.8,5,0,0,0,1\n");
  expect_all(wall.error(), {"p.csv:3", "particle id 1", "overlaps a wall", "particles.allow_overlap"});
  CsvCase allowed(std::string(kHeader) + "0,1,1,0,0,0,1\n1,9.8,5,0,0,0,1\n", "allow_overlap = true\n");
  System s;
  EXPECT_NO_THROW(build_system(allowed.scene, s));
  // a centre outside is rejected even with allow_overlap
  CsvCase outside(std::string(kHeader) + "0,10.2,5,0,0,0,1\n", "allow_overlap = true\n");
  expect_all(outside.error(), {"p.csv:2", "outside the box"});
  // touching the wall exactly is inside
  CsvCase touching(std::string(kHeader) + "0,0.5,9.5,0,0,0,1\n");
  EXPECT_NO_THROW(build_system(touching.scene, s));
}

TEST(InputCsv, OverlappingParticles) {
  CsvCase c(std::string(kHeader) + "0,1,1,0,0,0,1\n5,3,3,0,0,0,1\n1,1.5,1.2,0,0,0,1\n");
  expect_all(c.error(), {"p.csv:2", "id 0 (line 2)", "id 1 (line 4)", "overlap", "particles.allow_overlap"});
  CsvCase ok(std::string(kHeader) + "0,1,1,0,0,0,1\n1,2,1,0,0,0,1\n");  // touching, not overlapping
  System s;
  EXPECT_NO_THROW(build_system(ok.scene, s));
  CsvCase allowed(std::string(kHeader) + "0,1,1,0,0,0,1\n1,1.5,1.2,0,0,0,1\n", "allow_overlap = true\n");
  EXPECT_NO_THROW(build_system(allowed.scene, s));
}

TEST(InputCsv, SceneKeysThatConflictWithAFile) {
  const TempDir d("conflict");
  d.file("p.csv", std::string(kHeader) + "0,1,1,0,0,0,1\n");
  const std::string name = (d.path() / "scene.toml").string();
  auto err = [&](const std::string& text) {
    return input_error([&] { parse_scene(text, name, {}, d.path().string()); });
  };
  expect_all(err("[box]\nwidth = 10\n[particles]\nfile = \"p.csv\"\ncount = 5\n"),
             {"scene.toml:5", "particles.count", "not used"});
  expect_all(err("[particles]\nfile = \"p.csv\"\n"), {"scene.toml", "box.width", "required"});
}

// ---- [protocol], [biaxial], [box] height ----

TEST(InputProtocol, KeysAreCheckedPerKind) {
  // a key of another kind
  expect_all(scene_error("[protocol]\nkind = \"relax\"\nphi_target = 0.8\n"),
             {"bad.toml:3", "protocol.phi_target", "not used with protocol.kind = \"relax\"", "max_relax_steps"});
  expect_all(scene_error("[protocol]\nstrain_rate = 1e-3\n"), {"bad.toml:2", "protocol.strain_rate", "\"run\""});
  // compact needs exactly one target, and one rate
  expect_all(scene_error("[protocol]\nkind = \"compact\"\n"), {"bad.toml", "protocol.phi_target", "exactly one"});
  expect_all(scene_error("[protocol]\nkind = \"compact\"\nphi_target = 0.8\npressure_target = 0.01\n"),
             {"bad.toml:4", "protocol.pressure_target", "exactly one"});
  expect_all(scene_error("[protocol]\nkind = \"compact\"\nphi_target = 0.8\nstrain_rate = 1e-3\ndelta_tau = 2\n"),
             {"bad.toml:5", "protocol.delta_tau", "not both"});
  expect_all(scene_error("[protocol]\nkind = \"compact\"\nphi_target = 0.8\nstrain_rate = 10\n"),
             {"bad.toml:4", "protocol.strain_rate", "below one time step"});
  expect_all(scene_error("[protocol]\nkind = \"compact\"\nphi_target = 1.2\n"),
             {"bad.toml:3", "protocol.phi_target", "(0, 1)"});
  expect_all(scene_error("[protocol]\nkind = \"compact\"\nphi_target = 0.97\n"),
             {"bad.toml:3", "protocol.phi_target", "phi_max"});
  expect_all(scene_error("[protocol]\nkind = \"compact\"\nphi_target = 0.8\nmax_relax_steps = 0\n"),
             {"bad.toml:4", "protocol.max_relax_steps", "[1, "});
  expect_all(scene_error("[protocol]\nkind = \"compact\"\npressure_target = 0.01\nprobe_every = 9\nkeep_states = 5\n"),
             {"bad.toml:5", "protocol.keep_states", "probe_every + 1"});
  expect_all(scene_error("[protocol]\nkind = \"compact\"\nphi_target = 0.8\nke_criterion = \"some\"\n"),
             {"bad.toml:4", "protocol.ke_criterion", "no_free_spin", "total"});
  // pressure_curve: an ascending list of targets
  expect_all(scene_error("[protocol]\nkind = \"pressure_curve\"\n"), {"protocol.phi_targets", "required"});
  expect_all(scene_error("[protocol]\nkind = \"pressure_curve\"\nphi_targets = [0.8, 0.79]\n"),
             {"bad.toml:3", "protocol.phi_targets", "ascending"});
  expect_all(scene_error("[protocol]\nkind = \"pressure_curve\"\nphi_targets = [0.8, \"x\"]\n"),
             {"bad.toml:3", "protocol.phi_targets", "expected a number"});
  expect_all(input_error([] {
               parse_scene(
                   "[box]\nwidth = 10\n[particles]\nfile = \"p.csv\"\n[protocol]\nkind = \"pressure_curve\"\n"
                   "phi_targets = [0.8]\nsamples = 2\n",
                   "bad.toml", {});
             }),
             {"bad.toml:8", "protocol.samples", "particles.file"});
  // the biaxial test follows compact or relax
  expect_all(scene_error("[protocol]\nkind = \"pressure_curve\"\nphi_targets = [0.8]\n[biaxial]\nenabled = true\n"),
             {"bad.toml:5", "biaxial.enabled", "compact", "relax"});
  expect_all(scene_error("[biaxial]\nincrements = 0\n"), {"bad.toml:2", "biaxial.increments", "[1, 100000]"});
  expect_all(scene_error("[biaxial]\nstress = \"mean\"\n"), {"bad.toml:2", "biaxial.stress", "virial", "wall"});
  // a rectangular box needs both sides
  expect_all(scene_error("[box]\nheight = 10\n"), {"bad.toml:2", "box.height", "needs box.width"});
}

TEST(InputProtocol, RatesAndBoxResolve) {
  Scene s = parse_scene("[protocol]\nkind = \"compact\"\nphi_target = 0.8\n", "ok.toml", {});
  EXPECT_NEAR(s.width, 34.440, 5e-4);                           // docs/model.md: W0 = 34.440 for N = 1000 at phi = 0.5
  EXPECT_NEAR(s.protocol.delta_tau, 1.452e-3 / 1.42e-3, 1e-3);  // docs/model.md: delta_tau = 1.452e-3 / eps_dot
  s = parse_scene("[protocol]\nkind = \"compact\"\nphi_target = 0.8\ndelta_tau = 2.0\n", "ok.toml", {});
  EXPECT_DOUBLE_EQ(s.protocol.strain_rate, 0.05 / (s.width * 2.0));
  s = parse_scene("[box]\nwidth = 30\nheight = 15\n[particles]\nphi = 0.4\n", "ok.toml", {});
  EXPECT_EQ(s.height, 15.0);
  System sys;
  build_system(s, sys);
  EXPECT_EQ(sys.box.yhi, 15.0);
  for (std::size_t i = 0; i < sys.p.n; ++i) ASSERT_LE(sys.p.y[i] + 0.5 * sys.p.diameter[i], 15.0);
}

// ---- through the binary ----

TEST(InputBinary, BadInputExitsTwoAndNamesTheKey) {
  const TempDir d("bin");
  d.file("unknown.toml", "[run]\nsteps = 10\nstepz = 10\n");
  auto r = run_bin(d, "run unknown.toml --quiet");
  EXPECT_EQ(r.rc, 2);
  expect_all(r.err, {"unknown.toml:3", "run.stepz", "unknown key"});

  r = run_bin(d, "run --set run.dt=-0.5 --quiet");  // the default scene
  EXPECT_EQ(r.rc, 2);
  expect_all(r.err, {"run.dt", "(0, inf)"});

  d.file("nan.toml", "[run]\ndt = nan\n");
  r = run_bin(d, "run nan.toml --quiet");
  EXPECT_EQ(r.rc, 2);
  expect_all(r.err, {"nan.toml:2", "run.dt", "not finite"});

  r = run_bin(d, "run --set runsteps --quiet");
  EXPECT_EQ(r.rc, 2);
  expect_all(r.err, {"--set runsteps", "section.key=value"});

  r = run_bin(d, "run --backend gpu-magic --set run.steps=1 --quiet");
  EXPECT_EQ(r.rc, 2);
  expect_all(r.err, {"gpu-magic", "scalar"});

  d.file("over.toml", "[box]\nwidth = 20\n[particles]\ncount = 100\nphi = 0.4\n");
  r = run_bin(d, "run over.toml --quiet");
  EXPECT_EQ(r.rc, 2);
  expect_all(r.err, {"over.toml:5", "over-determine"});

  r = run_bin(d, "run does_not_exist.toml --quiet");
  EXPECT_EQ(r.rc, 2);
  expect_all(r.err, {"does_not_exist.toml", "cannot read"});
}

TEST(InputBinary, BadCsvExitsTwoAndNamesTheLine) {
  const TempDir d("bincsv");
  d.file("scene.toml", "[box]\nwidth = 10\n[particles]\nfile = \"p.csv\"\n[run]\nsteps = 10\n");
  d.file("p.csv", std::string(kHeader) + "0,1,1,0,0,0,1\n1,5,inf,0,0,0,1\n");
  auto r = run_bin(d, "run scene.toml --quiet");
  EXPECT_EQ(r.rc, 2);
  expect_all(r.err, {"p.csv:3", "column 'y'", "not finite"});
  d.file("p.csv", std::string(kHeader) + "0,1,1,0,0,0,1\n1,1.2,1.3,0,0,0,1\n");
  r = run_bin(d, "run scene.toml --quiet");
  EXPECT_EQ(r.rc, 2);
  expect_all(r.err, {"p.csv:2", "overlap"});
  fs::remove(d.path() / "p.csv");
  r = run_bin(d, "run scene.toml --quiet");
  EXPECT_EQ(r.rc, 2);
  expect_all(r.err, {"p.csv", "cannot read"});
  // and a good file runs
  d.file("p.csv", std::string(kHeader) + "0,2,2,0,0,0,1\n1,5,5,0,0,0,1\n");
  r = run_bin(d, "run scene.toml --quiet");
  EXPECT_EQ(r.rc, 0) << r.err;
}

TEST(InputBinary, InputErrorWithOutWritesNoFile) {
  const TempDir d("noout");
  const auto r = run_bin(d, "run --set run.dt=0 --out result.h5 --quiet");
  EXPECT_EQ(r.rc, 2);
  expect_all(r.err, {"run.dt"});
  EXPECT_FALSE(fs::exists(d.path() / "result.h5"));
  EXPECT_FALSE(fs::exists(d.path() / "result.h5.partial"));
}

// A dt far above the stability limit is refused before the run (exit 2, no file); with
// --force the run blows up, a guard stops it (exit 3) and the last good state is written
// marked aborted (tests/test_check.cpp reads its attributes).
TEST(InputBinary, BlownUpRunIsRefusedOrAbortedWithTheLastGoodState) {
  const TempDir d("blowup");
  const std::string scene =
      "run '" JAMDEM_SOURCE_DIR
      "/driver/scenes/gas.toml' --set run.dt=0.3 --set run.adams_order=3 --set particles.count=50 "
      "--set particles.speed=0.2 --set run.steps=200 --out result.h5 --quiet";
  const auto refused = run_bin(d, scene);
  EXPECT_EQ(refused.rc, 2) << refused.err;
  expect_all(refused.err, {"run.dt", "0.3", "stability limit", "--force"});
  EXPECT_FALSE(fs::exists(d.path() / "result.h5"));
  const auto r = run_bin(d, scene + " --force");
  EXPECT_EQ(r.rc, 3) << r.err;
  expect_all(r.err, {"run aborted", "guard", "aborted"});
  EXPECT_TRUE(fs::exists(d.path() / "result.h5"));
  EXPECT_FALSE(fs::exists(d.path() / "result.h5.partial"));
  // the same scene with a sane dt completes and writes the file
  const auto ok = run_bin(d, "run '" JAMDEM_SOURCE_DIR
                             "/driver/scenes/gas.toml' --set particles.count=50 "
                             "--set particles.speed=1.0 --set run.steps=20 --out result.h5 --quiet");
  EXPECT_EQ(ok.rc, 0) << ok.err;
  EXPECT_TRUE(fs::exists(d.path() / "result.h5"));
  EXPECT_FALSE(fs::exists(d.path() / "result.h5.partial"));
}

// An output whose folder is missing is refused before the run (exit 2), not found after it.
TEST(InputBinary, UnwritableOutputIsRefusedBeforeTheRun) {
  const TempDir d("unwritable");
  const auto r = run_bin(d, "run '" JAMDEM_SOURCE_DIR
                            "/driver/scenes/gas.toml' --set particles.count=50 "
                            "--set run.steps=5 --out no_such_dir/result.h5 --quiet");
  EXPECT_EQ(r.rc, 2);
  expect_all(r.err, {"no_such_dir/result.h5", "does not exist or is not writable"});
  EXPECT_FALSE(fs::exists(d.path() / "no_such_dir"));
}

}  // namespace
