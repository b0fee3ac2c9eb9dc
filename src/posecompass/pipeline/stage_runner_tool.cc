// A three-stage pipeline for the interruption test of stage_runner_test.cc:
//   stage_runner_tool WORK [--hang]
// "first" writes first.txt (and appends a line to WORK/first.log each time it
// runs), "slow" writes the folder slow/ file by file (with --hang it stops half
// way, touches WORK/slow.started and sleeps until killed), "last" writes last.txt
// from slow/.
#include <fstream>
#include <iostream>
#include <string>
#include <thread>

#include "posecompass/pipeline/stage_runner.h"
#include "posecompass/util/files.h"

namespace {

using posecompass::Stage;
using posecompass::StageContext;

void AppendLine(const std::filesystem::path& path, const std::string& line) {
  std::ofstream out(path, std::ios::app);
  out << line << "\n";
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2) {
    std::cerr << "usage: stage_runner_tool WORK [--hang]\n";
    return 2;
  }
  const std::filesystem::path work = argv[1];
  const bool hang = argc > 2 && std::string(argv[2]) == "--hang";
  std::vector<Stage> stages(3);
  stages[0].name = "first";
  stages[0].settings = {{"text", "hello"}};
  stages[0].outputs = {"first.txt"};
  stages[0].run = [](const StageContext& context) {
    AppendLine(context.Work("first.log"), "ran");
    posecompass::WriteFileAtomic(context.Output("first.txt"), "hello\n");
  };
  stages[1].name = "slow";
  stages[1].inputs = {work / "first.txt"};
  stages[1].outputs = {"slow"};
  stages[1].run = [hang](const StageContext& context) {
    for (int i = 0; i < 4; ++i) {
      posecompass::WriteFileAtomic(context.Output("slow/part" + std::to_string(i) + ".txt"),
                                   "part " + std::to_string(i) + "\n");
      if (hang && i == 1) {
        posecompass::WriteFileAtomic(context.Work("slow.started"), "");
        std::this_thread::sleep_for(std::chrono::hours(1));
      }
    }
  };
  stages[2].name = "last";
  stages[2].inputs = {work / "slow"};
  stages[2].outputs = {"last.txt"};
  stages[2].run = [](const StageContext& context) {
    std::string text;
    for (int i = 0; i < 4; ++i) {
      text += posecompass::ReadTextFile(context.Work("slow/part" + std::to_string(i) + ".txt"));
    }
    posecompass::WriteFileAtomic(context.Output("last.txt"), text);
  };
  try {
    const auto summary = posecompass::RunStages(work, stages);
    std::cout << "ran " << summary.Ran() << " skipped " << summary.Skipped() << "\n";
  } catch (const std::exception& error) {
    std::cerr << error.what() << "\n";
    return 1;
  }
  return 0;
}
