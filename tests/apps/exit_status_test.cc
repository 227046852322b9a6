#include "apps/exit_status.h"

#include <new>
#include <stdexcept>

#include <gtest/gtest.h>

#include "core/error.h"

namespace rivermetry {
namespace {

template <typename E>
ExitStatus StatusOf(const E& e) {
  return ExitStatusFor(std::make_exception_ptr(e));
}

TEST(ExitStatus, InputErrorExitsOne) {
  const ExitStatus s = StatusOf(InputError("gcps.csv:3: column 'Z': 'x' is not a number"));
  EXPECT_EQ(s.code, 1);
  EXPECT_EQ(s.message, "input error: gcps.csv:3: column 'Z': 'x' is not a number");
}

TEST(ExitStatus, ProcessingErrorExitsTwo) {
  const ExitStatus s = StatusOf(ProcessingError("COLMAP registered no image"));
  EXPECT_EQ(s.code, 2);
  EXPECT_EQ(s.message, "processing error: COLMAP registered no image");
  EXPECT_EQ(StatusOf(std::bad_alloc()).code, 2);
  EXPECT_EQ(StatusOf(std::bad_alloc()).message, "processing error: out of memory");
  EXPECT_EQ(StatusOf(std::runtime_error("x")).code, 2);
}

TEST(ExitStatus, FailedInternalCheckExitsThreeAndSaysItIsABug) {
  ExitStatus s;
  try {
    RM_CHECK(1 + 1 == 3);
  } catch (...) {
    s = ExitStatusFor(std::current_exception());
  }
  EXPECT_EQ(s.code, 3);
  EXPECT_NE(s.message.find("internal error (a bug in rivermetry"), std::string::npos) << s.message;
  EXPECT_NE(s.message.find("internal check failed: 1 + 1 == 3"), std::string::npos) << s.message;
  EXPECT_EQ(ExitStatusFor(std::make_exception_ptr(42)).code, 3);
}

}  // namespace
}  // namespace rivermetry
