// The config of `posecompass run` (docs/pipeline.md), read as the command
// reads it: ReadRunConfigJson on a file (the input, written to a temporary
// folder), then ParseRunConfig. A parsed config must be written by
// RunConfigJson as JSON that ParseRunConfig reads back to the same JSON.
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <string>

#include "fuzz/fuzz_target.h"
#include "posecompass/pipeline/run_config.h"

namespace {

// run.json in a folder of this process's own (parallel fuzzers do not share
// it), removed at exit. In memory (/dev/shm) where there is one: rewriting a
// file on a disk file system costs milliseconds a run.
class ConfigFile {
 public:
  ConfigFile() {
    std::error_code ec;
    const std::filesystem::path shm = "/dev/shm";
    const std::filesystem::path base =
        std::filesystem::is_directory(shm, ec) ? shm : std::filesystem::temp_directory_path();
    folder_ = base / ("posecompass_run_config_fuzzer." + std::to_string(::getpid()));
    std::filesystem::create_directories(folder_);
  }
  ~ConfigFile() {
    std::error_code ec;
    std::filesystem::remove_all(folder_, ec);
  }
  std::filesystem::path Write(std::string_view bytes) const {
    const std::filesystem::path path = folder_ / "run.json";
    std::ofstream out(path, std::ios::binary | std::ios::trunc);
    out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
    posecompass::fuzz::Check(out.good());
    return path;
  }

 private:
  std::filesystem::path folder_;
};

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static const ConfigFile config_file;
  const std::filesystem::path path = config_file.Write(posecompass::fuzz::Bytes(data, size));
  posecompass::fuzz::ExpectOnlyInputError([&] {
    const posecompass::RunConfig config =
        posecompass::ParseRunConfig(posecompass::ReadRunConfigJson(path), path.string());
    const nlohmann::json written = posecompass::RunConfigJson(config);
    const posecompass::RunConfig again = posecompass::fuzz::ExpectNoError(
        [&] { return posecompass::ParseRunConfig(written, "written"); });
    posecompass::fuzz::Check(posecompass::RunConfigJson(again) == written);
  });
  return 0;
}
