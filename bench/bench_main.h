// The main of the Google Benchmark programs: BENCHMARK_MAIN() with the errors
// of bench_errors.h (one line `<program>: error: <what>`, exit status 1).
//
//   PC_BENCHMARK_MAIN()  // in place of BENCHMARK_MAIN()
#pragma once

#include <benchmark/benchmark.h>

#include "bench_errors.h"

namespace posecompass {

// Reads the flags, runs `before` (if set; e.g. to register benchmarks), then
// the benchmarks.
inline int RunBenchmarks(int argc, char** argv, void (*before)() = nullptr) {
  return RunReportingErrors(argc, argv, [before](int count, char** values) {
    benchmark::Initialize(&count, values);
    if (benchmark::ReportUnrecognizedArguments(count, values)) return 1;
    if (before != nullptr) before();
    benchmark::RunSpecifiedBenchmarks();
    benchmark::Shutdown();
    return 0;
  });
}

}  // namespace posecompass

#define PC_BENCHMARK_MAIN() \
  int main(int argc, char** argv) { return posecompass::RunBenchmarks(argc, argv); }
