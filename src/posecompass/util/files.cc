#include "posecompass/util/files.h"

#include <unistd.h>

#include <atomic>
#include <cstdio>
#include <fstream>
#include <sstream>
#include <system_error>

#include "posecompass/util/error.h"

namespace posecompass {

std::string ReadTextFile(const std::filesystem::path& path) {
  std::error_code ec;
  PC_CHECK_INPUT(std::filesystem::exists(path, ec), "{}: no such file", path.string());
  PC_CHECK_INPUT(
      !std::filesystem::is_directory(path, ec), "{}: is a folder, expected a file", path.string());
  std::ifstream in(path, std::ios::binary);
  PC_CHECK_INPUT(in.good(), "{}: cannot open for reading", path.string());
  std::ostringstream buffer;
  buffer << in.rdbuf();
  PC_CHECK_INPUT(!in.bad(), "{}: read error", path.string());
  return buffer.str();
}

std::vector<std::string_view> SplitLines(std::string_view text) {
  std::vector<std::string_view> lines;
  size_t start = 0;
  while (start < text.size()) {
    size_t end = text.find('\n', start);
    if (end == std::string_view::npos) end = text.size();
    std::string_view line = text.substr(start, end - start);
    if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
    lines.push_back(line);
    start = end + 1;
  }
  return lines;
}

std::vector<std::string_view> SplitFields(std::string_view text, char separator) {
  std::vector<std::string_view> fields;
  size_t start = 0;
  while (true) {
    const size_t end = text.find(separator, start);
    if (end == std::string_view::npos) {
      fields.push_back(text.substr(start));
      return fields;
    }
    fields.push_back(text.substr(start, end - start));
    start = end + 1;
  }
}

namespace {
bool IsBlank(char c) { return c == ' ' || c == '\t' || c == '\r' || c == '\n'; }
}  // namespace

std::vector<std::string_view> SplitWhitespace(std::string_view text) {
  std::vector<std::string_view> fields;
  size_t i = 0;
  while (i < text.size()) {
    while (i < text.size() && IsBlank(text[i])) ++i;
    size_t j = i;
    while (j < text.size() && !IsBlank(text[j])) ++j;
    if (j > i) fields.push_back(text.substr(i, j - i));
    i = j;
  }
  return fields;
}

namespace {
std::filesystem::path MakeTempPath(const std::filesystem::path& path) {
  static std::atomic<int> counter{0};
  std::filesystem::path temp = path;
  temp += ".tmp." + std::to_string(::getpid()) + "." + std::to_string(counter++);
  return temp;
}
}  // namespace

AtomicFile::AtomicFile(std::filesystem::path path)
    : path_(std::move(path)), temp_path_(MakeTempPath(path_)) {
  const auto parent = path_.parent_path();
  std::error_code ec;
  PC_CHECK_INPUT(parent.empty() || std::filesystem::is_directory(parent, ec),
                 "{}: folder {} does not exist",
                 path_.string(),
                 parent.string());
}

AtomicFile::~AtomicFile() {
  if (!committed_) {
    std::error_code ec;
    std::filesystem::remove(temp_path_, ec);
  }
}

void AtomicFile::Commit() {
  std::error_code ec;
  std::filesystem::rename(temp_path_, path_, ec);
  PC_CHECK_INPUT(!ec, "{}: cannot write ({})", path_.string(), ec.message());
  committed_ = true;
}

void WriteFileAtomic(const std::filesystem::path& path, std::string_view contents) {
  AtomicFile file(path);
  {
    std::ofstream out(file.temp_path(), std::ios::binary | std::ios::trunc);
    PC_CHECK_INPUT(out.good(), "{}: cannot open for writing", path.string());
    out.write(contents.data(), static_cast<std::streamsize>(contents.size()));
    out.flush();
    PC_CHECK_INPUT(out.good(), "{}: write failed (disk full?)", path.string());
  }
  file.Commit();
}

void CreateDirectories(const std::filesystem::path& path) {
  std::error_code ec;
  std::filesystem::create_directories(path, ec);
  PC_CHECK_INPUT(!ec && std::filesystem::is_directory(path),
                 "{}: cannot create folder ({})",
                 path.string(),
                 ec.message());
}

}  // namespace posecompass
