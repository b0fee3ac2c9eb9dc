// Small map-relative models shared by the tests of this module, of the CLI
// and of the experiment stages (regressor_map_relative_test, cli_test,
// experiment_test): each passes its own sizes, so that a test keeps its values.
#pragma once

#include "posecompass/regressor/map_relative/map_regressor.h"

namespace posecompass {

// A pose head of one encoder layer with two attention heads, reading a
// `cols` x `rows` cell grid with tokens `width` wide.
inline MapHeadOptions SmallMapHead(int cols, int rows, int width) {
  MapHeadOptions options;
  options.cols = cols;
  options.rows = rows;
  options.width = width;
  options.layers = 1;
  options.heads = 2;
  return options;
}

// A scene-coordinate network of `width` channels reading `camera`'s images
// (their size is its input size).
inline SceneCoordinateOptions SmallCoordinateNetwork(const Intrinsics& camera, int width) {
  SceneCoordinateOptions options;
  options.input_width = camera.width;
  options.input_height = camera.height;
  options.width = width;
  return options;
}

}  // namespace posecompass
