#include "core/error.h"

#include <string>

#include <gtest/gtest.h>

namespace rivermetry {
namespace {

int CheckedHalf(int even) {
  RM_CHECK(even % 2 == 0);
  return even / 2;
}

TEST(RmCheck, PassingCheckDoesNothing) { EXPECT_EQ(CheckedHalf(4), 2); }

TEST(RmCheck, FailingCheckThrowsInternalErrorNamingTheConditionAndLocation) {
  try {
    CheckedHalf(3);
    FAIL() << "RM_CHECK did not throw";
  } catch (const InternalError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("internal check failed: even % 2 == 0"), std::string::npos) << what;
    EXPECT_NE(what.find("error_test.cc:"), std::string::npos) << what;
  }
}

TEST(RmCheck, InternalErrorIsStillAProcessingErrorForExistingCatchSites) {
  EXPECT_THROW(CheckedHalf(3), ProcessingError);
  EXPECT_THROW(CheckedHalf(3), std::runtime_error);
}

TEST(RmCheck, OptionChecksAndThrowHelpersKeepTheirTypes) {
  const int size = -3;
  EXPECT_THROW(RM_CHECK_OPTION(size > 0, "template_size_px", size), InputError);
  try {
    ThrowProcessing("solver diverged after {} iterations", 50);
  } catch (const InternalError&) {
    FAIL() << "a ProcessingError is not an InternalError";
  } catch (const ProcessingError& e) {
    EXPECT_STREQ(e.what(), "solver diverged after 50 iterations");
  }
}

}  // namespace
}  // namespace rivermetry
