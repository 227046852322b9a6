#include "apps/pipeline.h"

#include <gtest/gtest.h>

#include "core/file_util.h"
#include "tests/test_util.h"

namespace rivermetry {
namespace {

struct Counter {
  int a = 0, b = 0, c = 0;
};

Pipeline Make(const std::string& dir, const std::string& input, Counter* n, Json opt_b, bool fail_c = false) {
  Pipeline p(dir);
  p.AddStage({"a", {}, {input}, Json{{"x", 1}}, [n](StageContext& c) {
                ++n->a;
                WriteFileAtomic(JoinPath(c.dir, "a.txt"), "A");
                c.summary["value"] = 1;
              }});
  p.AddStage({"b", {"a"}, {}, opt_b, [n](StageContext& c) { ++n->b; }});
  p.AddStage({"c", {"b"}, {}, Json::object(), [n, fail_c](StageContext& c) {
                if (fail_c) throw ProcessingError("interrupted");
                ++n->c;
              }});
  return p;
}

TEST(Pipeline, SkipsUnchangedRerunsChangedStageAndDownstreamOnly) {
  const std::string dir = testing::TempDir("pipeline");
  const std::string input = dir + "/input.txt";
  WriteFileAtomic(input, "v1");
  Counter n;
  auto r1 = Make(dir, input, &n, Json{{"k", 1}}).Run({});
  EXPECT_EQ(n.a + n.b + n.c, 3);
  EXPECT_FALSE(r1[0].skipped);
  // unchanged: everything skipped
  auto r2 = Make(dir, input, &n, Json{{"k", 1}}).Run({});
  EXPECT_EQ(n.a + n.b + n.c, 3);
  EXPECT_TRUE(r2[0].skipped && r2[1].skipped && r2[2].skipped);
  EXPECT_EQ(r2[0].summary["value"], 1);
  // change b's options: b and c re-run, a skipped
  Make(dir, input, &n, Json{{"k", 2}}).Run({});
  EXPECT_EQ(n.a, 1);
  EXPECT_EQ(n.b, 2);
  EXPECT_EQ(n.c, 2);
  // change the input file content: all re-run
  WriteFileAtomic(input, "v2");
  Make(dir, input, &n, Json{{"k", 2}}).Run({});
  EXPECT_EQ(n.a, 2);
  EXPECT_EQ(n.c, 3);
  // re-run one stage alone
  PipelineRunOptions only;
  only.only = {"b"};
  only.force = true;
  Make(dir, input, &n, Json{{"k", 2}}).Run(only);
  EXPECT_EQ(n.a, 2);
  EXPECT_EQ(n.b, 4);
  EXPECT_EQ(n.c, 3);
  // b has new outputs: the next full run re-runs c (which used b's old ones) and nothing else
  auto r3 = Make(dir, input, &n, Json{{"k", 2}}).Run({});
  EXPECT_EQ(n.a, 2);
  EXPECT_EQ(n.b, 4);
  EXPECT_EQ(n.c, 4);
  EXPECT_TRUE(r3[0].skipped && r3[1].skipped);
  EXPECT_FALSE(r3[2].skipped);
  // and then everything is up to date again
  auto r4 = Make(dir, input, &n, Json{{"k", 2}}).Run({});
  EXPECT_TRUE(r4[0].skipped && r4[1].skipped && r4[2].skipped);
}

TEST(Pipeline, InterruptedRunResumesAtTheFailedStage) {
  const std::string dir = testing::TempDir("pipeline_resume");
  const std::string input = dir + "/input.txt";
  WriteFileAtomic(input, "v1");
  Counter n;
  EXPECT_THROW(Make(dir, input, &n, Json{{"k", 1}}, true).Run({}), ProcessingError);
  EXPECT_EQ(n.a, 1);
  EXPECT_EQ(n.b, 1);
  EXPECT_FALSE(FileExists(dir + "/c/stage.json"));
  Make(dir, input, &n, Json{{"k", 1}}).Run({});
  EXPECT_EQ(n.a, 1);
  EXPECT_EQ(n.b, 1);
  EXPECT_EQ(n.c, 1);
}

TEST(Pipeline, UnknownStageAndMissingInputAreInputErrors) {
  const std::string dir = testing::TempDir("pipeline_bad");
  Counter n;
  PipelineRunOptions only;
  only.only = {"zzz"};
  EXPECT_THROW(Make(dir, dir + "/nope.txt", &n, Json::object()).Run({}), InputError);
  WriteFileAtomic(dir + "/in.txt", "x");
  EXPECT_THROW(Make(dir, dir + "/in.txt", &n, Json::object()).Run(only), InputError);
}

}  // namespace
}  // namespace rivermetry
