# The C++ half of bench_overhead.py: the same calls, timed in C++.
pc_add_program(overhead_bench SOURCES overhead_bench.cc
  DEPS posecompass_io posecompass_ranking posecompass_render posecompass_scene posecompass_util)
set_target_properties(overhead_bench PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bench)
