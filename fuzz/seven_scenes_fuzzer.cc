// 7-Scenes (DESIGN §3): every input is read both as a frame-XXXXXX.pose.txt
// and as a TrainSplit.txt / TestSplit.txt.
#include "fuzz/fuzz_target.h"
#include "posecompass/io/readers.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string_view text = posecompass::fuzz::Bytes(data, size);
  posecompass::fuzz::ExpectOnlyInputError(
      [&] { posecompass::internal::ParseSevenScenesPose(text, "frame-000000.pose.txt"); });
  posecompass::fuzz::ExpectOnlyInputError([&] {
    posecompass::internal::ForEachSevenScenesSequence(
        text, "TrainSplit.txt", [](const std::string& folder, const std::string&) {
          posecompass::fuzz::Check(folder.starts_with("seq-"));
        });
  });
  return 0;
}
