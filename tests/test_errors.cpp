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
