// The bad-input corpus (tests/bad_input/cases.tsv): every case runs the binary and must end
// with its expected exit status and a message containing its fragment. A new class of bad
// input gets a line there, not a new test.
#include <gtest/gtest.h>

#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "driver/base/errors.hpp"
#include "tests/bin_util.hpp"

namespace {

struct Case {
  std::string name, args, fragment;
  int rc = 0;
};

// s with every occurrence of from replaced by to.
std::string replace_all(const std::string& s, const std::string& from, const std::string& to) {
  std::string out;
  std::size_t pos = 0;
  for (std::size_t at; (at = s.find(from, pos)) != std::string::npos; pos = at + from.size())
    out.append(s, pos, at - pos).append(to);
  return out.append(s, pos, std::string::npos);
}

std::vector<Case> load_cases() {
  const std::string dir = JAMDEM_SOURCE_DIR "/tests/bad_input";
  std::ifstream in(dir + "/cases.tsv");
  std::vector<Case> cases;
  std::string line;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#') continue;
    std::vector<std::string> f;
    std::stringstream ss(line);
    std::string x;
    while (std::getline(ss, x, '\t')) f.push_back(x);
    if (f.size() != 4) {
      ADD_FAILURE() << "cases.tsv: expected 4 tab-separated fields: " << line;
      continue;
    }
    Case c{f[0], f[1], f[3], std::stoi(f[2])};
    // (a copy per replacement: std::string::replace in place trips GCC 12's -Wrestrict)
    c.args = replace_all(replace_all(c.args, "\\n", "\n"), "${DIR}", dir);
    cases.push_back(c);
  }
  return cases;
}

}  // namespace

TEST(BadInput, EveryCaseOfTheCorpusIsRefusedWithItsStatusAndMessage) {
  const auto cases = load_cases();
  ASSERT_GE(cases.size(), 15u);
  const jamdem::test::TempDir d("bad_input");
  for (const Case& c : cases) {
    const auto r = jamdem::test::run_bin(d, c.args);
    EXPECT_EQ(r.rc, c.rc) << c.name << ": jamdem " << c.args << "\n" << r.err;
    EXPECT_NE(r.err.find(c.fragment), std::string::npos) << c.name << ": '" << c.fragment << "' not in:\n" << r.err;
    EXPECT_FALSE(r.err.empty()) << c.name;
    EXPECT_EQ(r.err.find("179769313486231570"), std::string::npos) << c.name << ": DBL_MAX printed in full";
    // nothing a terminal would act on: input quoted in a message is escaped
    for (const char ch : r.err) {
      const auto b = static_cast<unsigned char>(ch);
      EXPECT_FALSE((b < 0x20 && b != '\n' && b != '\t') || b == 0x7f)
          << c.name << ": control character " << static_cast<int>(b) << " in:\n"
          << jamdem::printable(r.err);
    }
  }
}

// A UTF-8 byte-order mark (as some editors write) is not part of the scene or the CSV.
TEST(BadInput, ByteOrderMarksAreAccepted) {
  const jamdem::test::TempDir d("bom");
  d.file("p.csv", "\xEF\xBB\xBFid,x,y,vx,vy,omega,diameter\n0,2,2,0,0,0,1\n1,5,5,0,0,0,1\n");
  d.file("s.toml", "\xEF\xBB\xBF[box]\nwidth = 8\nheight = 8\n[particles]\nfile = \"p.csv\"\n[run]\nsteps = 5\n");
  const auto r = jamdem::test::run_bin(d, "run s.toml --quiet --json");
  EXPECT_EQ(r.rc, 0) << r.err;
  EXPECT_NE(r.out.find("\"n_particles\":2"), std::string::npos) << r.out;
}
