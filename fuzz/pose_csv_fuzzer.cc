// The native pose CSV (DESIGN §3): what it reads must survive the writer and
// read back to the same names, poses and extra columns.
#include "fuzz/fuzz_target.h"
#include "posecompass/io/pose_table.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using posecompass::fuzz::Check;
  posecompass::fuzz::ExpectOnlyInputError([&] {
    const posecompass::PoseTable table =
        posecompass::ParsePoseTable(posecompass::fuzz::Bytes(data, size), "fuzz.csv");
    Check(table.poses.size() == table.size() && table.extras.size() == table.size());
    const posecompass::PoseTable again = posecompass::fuzz::ExpectNoError([&] {
      return posecompass::ParsePoseTable(posecompass::FormatPoseTable(table), "again.csv");
    });
    Check(again.names == table.names && again.extra_columns == table.extra_columns &&
          again.extras == table.extras);
    for (size_t i = 0; i < table.size(); ++i) {
      Check(again.poses[i].translation == table.poses[i].translation);
      Check(again.poses[i].rotation.angularDistance(table.poses[i].rotation) < 1e-6);
    }
  });
  return 0;
}
