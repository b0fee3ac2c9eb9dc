#include "posecompass/pipeline/stage_runner.h"

#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <filesystem>
#include <map>
#include <thread>

#include "posecompass/util/error.h"
#include "posecompass/util/files.h"
#include "posecompass/util/temp_folder.h"

namespace posecompass {
namespace {

namespace fs = std::filesystem;

class StageRunnerTest : public ::testing::Test {
 protected:
  void SetUp() override { WriteFileAtomic(work_ / "input.txt", "3"); }

  // Three stages: "copy" doubles the input file's text, "folder" writes a folder
  // from it, "join" reads both; each counts its runs in runs_.
  std::vector<Stage> Stages(int factor = 2) {
    std::vector<Stage> stages(3);
    stages[0].name = "copy";
    stages[0].settings = {{"factor", factor}};
    stages[0].inputs = {work_ / "input.txt"};
    stages[0].outputs = {"copy.txt"};
    stages[0].run = [this, factor](const StageContext& context) {
      ++runs_["copy"];
      const int value = std::stoi(ReadTextFile(work_ / "input.txt"));
      WriteFileAtomic(context.Output("copy.txt"), std::to_string(value * factor));
    };
    stages[1].name = "folder";
    stages[1].inputs = {work_ / "copy.txt"};
    stages[1].outputs = {"parts"};
    stages[1].run = [this](const StageContext& context) {
      ++runs_["folder"];
      const std::string text = ReadTextFile(context.Work("copy.txt"));
      WriteFileAtomic(context.Output("parts/a.txt"), text);
      WriteFileAtomic(context.Output("parts/b.txt"), text + text);
    };
    stages[2].name = "join";
    stages[2].inputs = {work_ / "copy.txt", work_ / "parts"};
    stages[2].outputs = {"join.txt"};
    stages[2].run = [this](const StageContext& context) {
      ++runs_["join"];
      WriteFileAtomic(context.Output("join.txt"), ReadTextFile(context.Work("parts/b.txt")) + "!");
    };
    return stages;
  }

  TempFolder temp_{"stage_runner"};
  fs::path work_ = temp_.path();
  std::map<std::string, int> runs_;
};

TEST_F(StageRunnerTest, FirstRunRunsEverythingAndWritesTheManifest) {
  const PipelineSummary summary = RunStages(work_, Stages());
  EXPECT_EQ(summary.Ran(), 3u);
  EXPECT_EQ(ReadTextFile(work_ / "join.txt"), "66!");
  const auto manifest = ReadManifest(work_);
  ASSERT_TRUE(manifest["stages"].contains("join"));
  EXPECT_TRUE(manifest["stages"]["copy"]["done"].get<bool>());
  EXPECT_EQ(manifest["stages"]["copy"]["settings"]["factor"], 2);
  EXPECT_EQ(manifest["stages"]["folder"]["outputs"][0], "parts");
  EXPECT_EQ(manifest["stages"]["join"]["inputs"].size(), 2u);
  EXPECT_FALSE(fs::exists(work_ / ".staging"));
}

TEST_F(StageRunnerTest, RerunSkipsUnchangedStages) {
  RunStages(work_, Stages());
  const PipelineSummary summary = RunStages(work_, Stages());
  EXPECT_EQ(summary.Ran(), 0u);
  EXPECT_EQ(summary.Skipped(), 3u);
  EXPECT_EQ(runs_["copy"], 1);
  EXPECT_EQ(runs_["join"], 1);
  EXPECT_EQ(summary.Find("join")->reason, "up to date");
}

TEST_F(StageRunnerTest, ChangedSettingRerunsThatStageAndWhatDependsOnIt) {
  RunStages(work_, Stages(2));
  const PipelineSummary summary = RunStages(work_, Stages(5));
  EXPECT_EQ(summary.Find("copy")->outcome, StageOutcome::kRan);
  EXPECT_EQ(summary.Find("copy")->reason, "settings changed");
  EXPECT_EQ(summary.Find("folder")->reason, "inputs changed");
  EXPECT_EQ(ReadTextFile(work_ / "join.txt"), "1515!");
  EXPECT_EQ(ReadTextFile(work_ / "parts" / "a.txt"), "15");
}

TEST_F(StageRunnerTest, SameBytesFromARerunStageKeepLaterStagesSkipped) {
  RunStages(work_, Stages());
  WriteFileAtomic(work_ / "input.txt", "3");  // rewritten, same content
  fs::remove(work_ / "copy.txt");             // forces "copy" to run again
  const PipelineSummary summary = RunStages(work_, Stages());
  EXPECT_EQ(summary.Find("copy")->outcome, StageOutcome::kRan);
  EXPECT_EQ(summary.Find("folder")->outcome, StageOutcome::kSkipped);
  EXPECT_EQ(summary.Find("join")->outcome, StageOutcome::kSkipped);
}

TEST_F(StageRunnerTest, ChangedInputFileRerunsFromThere) {
  RunStages(work_, Stages());
  WriteFileAtomic(work_ / "input.txt", "4");
  const PipelineSummary summary = RunStages(work_, Stages());
  EXPECT_EQ(summary.Ran(), 3u);
  EXPECT_EQ(summary.Find("copy")->reason, "inputs changed");
  EXPECT_EQ(ReadTextFile(work_ / "join.txt"), "88!");
}

TEST_F(StageRunnerTest, FromStageForcesItAndEveryLaterStage) {
  RunStages(work_, Stages());
  PipelineOptions options;
  options.from_stage = "folder";
  const PipelineSummary summary = RunStages(work_, Stages(), options);
  EXPECT_EQ(summary.Find("copy")->outcome, StageOutcome::kSkipped);
  EXPECT_EQ(summary.Find("folder")->outcome, StageOutcome::kRan);
  EXPECT_EQ(summary.Find("join")->outcome, StageOutcome::kRan);
  EXPECT_EQ(summary.Find("join")->reason, "forced by --from");
  EXPECT_EQ(runs_["copy"], 1);
  EXPECT_EQ(runs_["folder"], 2);
  EXPECT_EQ(ReadTextFile(work_ / "parts" / "b.txt"), "66");  // the replaced folder is whole

  options.from_stage = "nope";
  try {
    RunStages(work_, Stages(), options);
    FAIL() << "an unknown stage must be rejected";
  } catch (const InputError& error) {
    EXPECT_NE(std::string(error.what()).find("copy, folder, join"), std::string::npos);
  }
}

TEST_F(StageRunnerTest, MissingOutputRerunsTheStage) {
  RunStages(work_, Stages());
  fs::remove_all(work_ / "parts");
  const PipelineSummary summary = RunStages(work_, Stages());
  EXPECT_EQ(summary.Find("folder")->reason, "output parts missing");
  EXPECT_TRUE(fs::exists(work_ / "parts" / "a.txt"));
}

TEST_F(StageRunnerTest, FailingStageKeepsFinishedWorkAndIsRetried) {
  RunStages(work_, Stages());
  std::vector<Stage> stages = Stages(7);
  stages[1].run = [](const StageContext& context) {
    WriteFileAtomic(context.Output("parts/a.txt"), "half");
    ThrowInputError("broken stage");
  };
  EXPECT_THROW(RunStages(work_, stages), InputError);
  EXPECT_EQ(ReadTextFile(work_ / "parts" / "a.txt"), "6");  // the old output is untouched
  EXPECT_FALSE(ReadManifest(work_)["stages"]["folder"]["done"].get<bool>());
  EXPECT_FALSE(fs::exists(work_ / ".staging" / "folder"));
  const PipelineSummary summary = RunStages(work_, Stages(7));
  EXPECT_EQ(summary.Find("copy")->outcome, StageOutcome::kSkipped);
  EXPECT_EQ(summary.Find("folder")->reason, "interrupted or failed before");
  EXPECT_EQ(ReadTextFile(work_ / "join.txt"), "2121!");
}

TEST_F(StageRunnerTest, AlwaysRunStageRunsEachTime) {
  std::vector<Stage> stages = Stages();
  stages[0].always_run = true;
  RunStages(work_, stages);
  const PipelineSummary summary = RunStages(work_, stages);
  EXPECT_EQ(summary.Find("copy")->outcome, StageOutcome::kRan);
  EXPECT_EQ(summary.Find("folder")->outcome, StageOutcome::kSkipped);
}

TEST_F(StageRunnerTest, StageThatSkipsAnOutputIsAnInternalError) {
  std::vector<Stage> stages = Stages();
  stages[1].run = [](const StageContext&) {};
  EXPECT_EXIT(RunStages(work_, stages),
              ::testing::ExitedWithCode(kInternalErrorExitStatus),
              "internal error: stage folder did not write its output parts");
}

TEST_F(StageRunnerTest, DuplicateNamesAreRejected) {
  std::vector<Stage> stages = Stages();
  stages[2].name = "copy";
  EXPECT_THROW(RunStages(work_, stages), InputError);
}

// Runs the tool in a child process; returns its pid.
pid_t StartTool(const fs::path& work, bool hang) {
  const pid_t pid = fork();
  if (pid == 0) {
    const std::string tool = POSECOMPASS_STAGE_RUNNER_TOOL;
    const std::string folder = work.string();
    if (hang) {
      execl(tool.c_str(), tool.c_str(), folder.c_str(), "--hang", static_cast<char*>(nullptr));
    } else {
      execl(tool.c_str(), tool.c_str(), folder.c_str(), static_cast<char*>(nullptr));
    }
    _exit(127);
  }
  return pid;
}

int WaitForExit(pid_t pid) {
  int status = 0;
  waitpid(pid, &status, 0);
  return status;
}

TEST_F(StageRunnerTest, KilledRunResumesWithoutRedoingFinishedStages) {
  const fs::path work = work_ / "work";
  const pid_t pid = StartTool(work, /*hang=*/true);
  ASSERT_GT(pid, 0);
  // Wait (up to a minute) until the slow stage is half way, then kill it hard.
  for (int i = 0; i < 6000 && !fs::exists(work / "slow.started"); ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  ASSERT_TRUE(fs::exists(work / "slow.started")) << "the tool never reached the slow stage";
  ASSERT_EQ(kill(pid, SIGKILL), 0);
  const int killed = WaitForExit(pid);
  ASSERT_TRUE(WIFSIGNALED(killed));

  EXPECT_TRUE(ReadManifest(work)["stages"]["first"]["done"].get<bool>());
  EXPECT_FALSE(ReadManifest(work)["stages"].contains("slow"));
  EXPECT_FALSE(fs::exists(work / "slow"));  // nothing half-written in place
  EXPECT_TRUE(fs::exists(work / ".staging" / "slow" / "slow" / "part1.txt"));

  const int finished = WaitForExit(StartTool(work, /*hang=*/false));
  ASSERT_TRUE(WIFEXITED(finished));
  ASSERT_EQ(WEXITSTATUS(finished), 0);
  EXPECT_EQ(ReadTextFile(work / "first.log"), "ran\n");  // "first" ran once only
  EXPECT_EQ(ReadTextFile(work / "last.txt"), "part 0\npart 1\npart 2\npart 3\n");
  const auto manifest = ReadManifest(work);
  for (const char* stage : {"first", "slow", "last"}) {
    EXPECT_TRUE(manifest["stages"][stage]["done"].get<bool>()) << stage;
  }
  EXPECT_FALSE(fs::exists(work / ".staging"));
}

}  // namespace
}  // namespace posecompass
