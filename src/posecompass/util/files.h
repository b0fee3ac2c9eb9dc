// File helpers: whole-file reads with clear errors, and atomic writes.
#pragma once

#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

namespace posecompass {

// Reads a whole file; throws InputError naming the path if it is missing or unreadable.
std::string ReadTextFile(const std::filesystem::path& path);

// Splits text into lines (without the newline; a trailing '\r' is dropped).
std::vector<std::string_view> SplitLines(std::string_view text);

// Splits on `separator`, keeping empty fields.
std::vector<std::string_view> SplitFields(std::string_view text, char separator);

// Splits on runs of spaces, tabs and line breaks, dropping empty fields.
std::vector<std::string_view> SplitWhitespace(std::string_view text);

// Writes a file atomically: the bytes go to a temporary file beside the target,
// which is renamed over it on Commit(). If the object is destroyed without
// Commit() (an exception on the way), the temporary is removed and the target is
// left as it was: no half-written output.
class AtomicFile {
 public:
  explicit AtomicFile(std::filesystem::path path);
  ~AtomicFile();
  AtomicFile(const AtomicFile&) = delete;
  AtomicFile& operator=(const AtomicFile&) = delete;

  // Path of the temporary file to write to (for writers that need a path).
  const std::filesystem::path& temp_path() const { return temp_path_; }
  // Renames the temporary over the target; throws InputError on failure.
  void Commit();

 private:
  std::filesystem::path path_;
  std::filesystem::path temp_path_;
  bool committed_ = false;
};

// Writes `contents` to `path` atomically.
void WriteFileAtomic(const std::filesystem::path& path, std::string_view contents);

// Creates a folder (and parents); throws InputError naming it on failure.
void CreateDirectories(const std::filesystem::path& path);

}  // namespace posecompass
