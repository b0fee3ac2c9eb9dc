// The names of the initialisations (a file of its own: the run config's
// field table reads them without the rest of the module).
#include <string_view>

#include "posecompass/reconstruct/views.h"
#include "posecompass/util/error.h"

namespace posecompass {

InitMode ParseInitMode(std::string_view name, std::string_view where) {
  if (name == "auto") return InitMode::kAuto;
  if (name == "points") return InitMode::kPoints;
  if (name == "depth") return InitMode::kDepth;
  if (name == "random") return InitMode::kRandom;
  ThrowInputError("{}: unknown initialisation '{}' (auto, points, depth, random)", where, name);
}

std::string_view InitModeName(InitMode mode) {
  switch (mode) {
    case InitMode::kAuto:
      return "auto";
    case InitMode::kPoints:
      return "points";
    case InitMode::kDepth:
      return "depth";
    case InitMode::kRandom:
      return "random";
  }
  return "auto";
}

}  // namespace posecompass
