// The benchmark programs' errors: bad input (a missing or malformed data file,
// a bad flag value) ends the program with one line on stderr,
// `<program>: error: <what>`, and exit status 1, as the CLI does, instead of
// std::terminate. Google Benchmark programs get it through bench_main.h; a
// plain program's main is
//
//   int main(int argc, char** argv) { return posecompass::RunReportingErrors(argc, argv, Main); }
#pragma once

#include <cstdio>
#include <exception>
#include <filesystem>
#include <string>

namespace posecompass {

// argv[0] without its folder ("render_bench").
inline std::string ProgramName(char** argv) {
  if (argv == nullptr || argv[0] == nullptr) return "benchmark";
  return std::filesystem::path(argv[0]).filename().string();
}

// body(argc, argv), or 1 after one error line when it throws.
template <class Body>
int RunReportingErrors(int argc, char** argv, Body&& body) {
  try {
    return body(argc, argv);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "%s: error: %s\n", ProgramName(argv).c_str(), e.what());
    return 1;
  }
}

}  // namespace posecompass
