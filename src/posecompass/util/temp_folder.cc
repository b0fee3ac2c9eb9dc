#include "posecompass/util/temp_folder.h"

#include <fmt/format.h>
#include <unistd.h>

#include <atomic>
#include <string>
#include <system_error>

#include "posecompass/util/files.h"

namespace posecompass {

TempFolder::TempFolder(std::string_view label) {
  static std::atomic<int> counter{0};
  path_ = std::filesystem::temp_directory_path() /
          fmt::format("posecompass_{}_{}_{}", label, ::getpid(), counter++);
  std::error_code ec;
  std::filesystem::remove_all(path_, ec);  // left by a killed process with the same pid
  CreateDirectories(path_);
}

TempFolder::~TempFolder() {
  std::error_code ec;
  std::filesystem::remove_all(path_, ec);
}

}  // namespace posecompass
