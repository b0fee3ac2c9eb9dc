// A scratch folder for tests and benchmarks, and a scoped working folder.
#pragma once

#include <filesystem>
#include <string_view>

namespace posecompass {

// A fresh, empty folder under the system temp folder, named
// posecompass_<label>_<pid>_<counter> so that processes running side by side
// (ctest -j) never share one; removed with its contents on destruction.
class TempFolder {
 public:
  explicit TempFolder(std::string_view label);
  ~TempFolder();
  TempFolder(const TempFolder&) = delete;
  TempFolder& operator=(const TempFolder&) = delete;

  const std::filesystem::path& path() const { return path_; }
  // path() / relative.
  std::filesystem::path operator/(const std::filesystem::path& relative) const {
    return path_ / relative;
  }

 private:
  std::filesystem::path path_;
};

// Makes `folder` the working folder for its lifetime, then goes back to the
// one before (tests of how relative paths are read from anywhere).
class WorkingFolder {
 public:
  explicit WorkingFolder(const std::filesystem::path& folder)
      : previous_(std::filesystem::current_path()) {
    std::filesystem::current_path(folder);
  }
  ~WorkingFolder() { std::filesystem::current_path(previous_); }
  WorkingFolder(const WorkingFolder&) = delete;
  WorkingFolder& operator=(const WorkingFolder&) = delete;

 private:
  std::filesystem::path previous_;
};

}  // namespace posecompass
