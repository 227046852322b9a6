#include "apps/pipeline.h"

#include <sys/file.h>
#include <sys/wait.h>
#include <fcntl.h>
#include <unistd.h>

#include <csignal>
#include <cstdio>
#include <string>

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

// The message of a refused lock (empty when the lock was taken).
std::string LockRefusal(const std::string& dir) {
  try {
    OutputFolderLock again(dir);
    return "";
  } catch (const ProcessingError& e) {
    return e.what();
  }
}

TEST(OutputFolderLock, SecondLockOnTheSameFolderIsRefusedUntilTheHolderIsGone) {
  const std::string dir = testing::TempDir("lock");
  {
    OutputFolderLock held(dir);
    EXPECT_EQ(ReadFileToString(held.path()), std::to_string(::getpid()) + "\n");
    // flock(2) locks belong to the open file description: a second open in this process conflicts.
    const std::string refusal = LockRefusal(dir);
    EXPECT_NE(refusal.find("output folder " + dir + " is in use by another rivermetry run (pid " +
                           std::to_string(::getpid())),
              std::string::npos)
        << refusal;
    // So does a Pipeline (it takes the lock in its constructor), and the refusal leaves the holder's pid.
    EXPECT_THROW(Pipeline p(dir), ProcessingError);
    EXPECT_EQ(ReadFileToString(held.path()), std::to_string(::getpid()) + "\n");
    // A moved lock stays held.
    OutputFolderLock moved(std::move(held));
    EXPECT_NE(LockRefusal(dir), "");
  }
  EXPECT_EQ(LockRefusal(dir), "");  // released with its holder
  { Pipeline p(dir); }             // and a pipeline takes it again
  EXPECT_EQ(LockRefusal(dir), "");
}

TEST(OutputFolderLock, AnotherProcessIsRefusedAndAKilledHolderLeavesNoStaleLock) {
  const std::string dir = testing::TempDir("lock_fork");
  int ready[2];
  ASSERT_EQ(::pipe(ready), 0);
  const std::string lock_path = dir + "/.rivermetry.lock";
  const pid_t child = ::fork();
  ASSERT_GE(child, 0);
  if (child == 0) {  // another run holding the lock the same way (system calls only after fork), until killed
    ::close(ready[0]);
    const int fd = ::open(lock_path.c_str(), O_RDWR | O_CREAT, 0644);
    if (fd < 0 || ::flock(fd, LOCK_EX | LOCK_NB) != 0) ::_exit(1);
    char pid[32];
    const int len = std::snprintf(pid, sizeof(pid), "%d\n", int(::getpid()));
    if (::ftruncate(fd, 0) != 0 || ::write(fd, pid, size_t(len)) != len) ::_exit(2);
    const char c = 'x';
    if (::write(ready[1], &c, 1) != 1) ::_exit(3);
    for (;;) ::pause();
  }
  ::close(ready[1]);
  char c = 0;
  ASSERT_EQ(::read(ready[0], &c, 1), 1) << "the child could not take the lock";
  ::close(ready[0]);
  const std::string refusal = LockRefusal(dir);
  EXPECT_NE(refusal.find("(pid " + std::to_string(child) + "; lock " + dir + "/.rivermetry.lock)"), std::string::npos)
      << refusal;
  ::kill(child, SIGKILL);  // a killed run: the kernel releases its lock
  int status = 0;
  ASSERT_EQ(::waitpid(child, &status, 0), child);
  EXPECT_TRUE(WIFSIGNALED(status));
  EXPECT_EQ(LockRefusal(dir), "");
  Counter n;
  WriteFileAtomic(dir + "/input.txt", "v1");
  Make(dir, dir + "/input.txt", &n, Json{{"k", 1}}).Run({});
  EXPECT_EQ(n.a + n.b + n.c, 3);
}

}  // namespace
}  // namespace rivermetry
