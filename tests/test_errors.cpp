// One error base and one exit-status table (driver/base/errors.hpp, README "Exit status"):
// every error the driver throws is a jamdem::Error with the status of its kind.
#include <gtest/gtest.h>

#include <fstream>
#include <sstream>

#include "driver/base/atomic_file.hpp"
#include "driver/output/checkpoint.hpp"
#include "driver/base/h5.hpp"
#include "driver/protocol/protocol.hpp"
#include "driver/scene/scene.hpp"

using namespace jamdem;

namespace {

template <class E, class... A>
Exit status_of(A&&... a) {
  try {
    throw E(std::forward<A>(a)...);
  } catch (const Error& e) {
    return e.status();
  } catch (...) {
    ADD_FAILURE() << "not a jamdem::Error";
  }
  return Exit::Done;
}

}  // namespace

TEST(Errors, EveryKindIsAnErrorWithItsStatus) {
  EXPECT_EQ(status_of<InputError>("bad key"), Exit::BadInput);
  EXPECT_EQ(status_of<CheckpointError>("cannot resume"), Exit::BadInput);
  EXPECT_EQ(status_of<CheckpointWriteError>("disk full"), Exit::Failed);
  EXPECT_EQ(status_of<RunFailure>("phi_max passed"), Exit::Failed);
  EXPECT_EQ(status_of<GuardStop>(GuardFailure{"overlap", 7, 3, "", "overlap at step 7"}), Exit::Failed);
  EXPECT_EQ(status_of<h5::Error>("HDF5: cannot write"), Exit::Failed);
  EXPECT_EQ(status_of<AtomicWriteError>("cannot write x", 28), Exit::Failed);
}

TEST(Errors, TheTableIsTheReadmes) {
  EXPECT_EQ(code(Exit::Done), 0);
  EXPECT_EQ(code(Exit::Finding), 1);
  EXPECT_EQ(code(Exit::BadInput), 2);
  EXPECT_EQ(code(Exit::Failed), 3);
  EXPECT_EQ(code(Exit::Incomplete), 4);
  EXPECT_EQ(code(Exit::NoPlot), 5);
  // the README's table lists exactly these statuses
  std::ifstream in(std::string(JAMDEM_SOURCE_DIR) + "/README.md");
  std::stringstream ss;
  ss << in.rdbuf();
  const std::string readme = ss.str();
  for (int c = 0; c <= 5; ++c)
    EXPECT_NE(readme.find("| " + std::to_string(c) + " | "), std::string::npos) << "status " << c;
  EXPECT_EQ(readme.find("| 6 | "), std::string::npos);
}

TEST(Errors, MessagesQuoteInputWithoutControlCharacters) {
  // ESC, BEL, NUL, DEL, the C1 CSI (U+009B) and bytes that are not UTF-8 are written out;
  // newlines, tabs and UTF-8 text (a path in another script) stay as they are.
  EXPECT_EQ(printable(std::string("a\x1b[31mb\x07"
                                  "c\0d\x7f",
                                  12)),
            "a\\x1b[31mb\\x07c\\x00d\\x7f");
  EXPECT_EQ(printable("x\xc2\x9by"), "x\\xc2\\x9by");
  EXPECT_EQ(printable("\xff\xfe\xc0\xaf\xed\xa0\x80"), "\\xff\\xfe\\xc0\\xaf\\xed\\xa0\\x80");  // overlong, surrogate
  EXPECT_EQ(printable("line 1\n\tline 2"), "line 1\n\tline 2");
  EXPECT_EQ(printable("caf\xc3\xa9 \xe6\x97\xa5\xe6\x9c\xac \xf0\x9f\x98\x80 \xc2\xa0"),
            "caf\xc3\xa9 \xe6\x97\xa5\xe6\x9c\xac \xf0\x9f\x98\x80 \xc2\xa0");
  EXPECT_EQ(printable("cut \xe6\x97"), "cut \\xe6\\x97");  // a sequence cut short
  // every error carries it
  const InputError e("scene: bad \x1b]0;title\x07");
  EXPECT_STREQ(e.what(), "scene: bad \\x1b]0;title\\x07");
}
