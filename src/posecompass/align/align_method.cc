// The names of the alignment methods: the one place they live (align_renders.h
// declares them). Apart from the rest of the module, so the run config's
// readers link it without libtorch.
#include <string>
#include <string_view>
#include <vector>

#include "posecompass/align/align_renders.h"
#include "posecompass/util/error.h"

namespace posecompass {

std::string_view AlignMethodName(AlignMethod method) {
  switch (method) {
    case AlignMethod::kNone:
      return "none";
    case AlignMethod::kReinhard:
      return "reinhard";
    case AlignMethod::kHistogram:
      return "histogram";
    case AlignMethod::kLearned:
      return "learned";
    case AlignMethod::kModel:
      return "model";
  }
  return "none";
}

namespace {
constexpr AlignMethod kAlignMethods[] = {AlignMethod::kNone,
                                         AlignMethod::kReinhard,
                                         AlignMethod::kHistogram,
                                         AlignMethod::kLearned,
                                         AlignMethod::kModel};
}  // namespace

AlignMethod ParseAlignMethod(std::string_view name, std::string_view where) {
  for (const AlignMethod method : kAlignMethods) {
    if (AlignMethodName(method) == name) return method;
  }
  ThrowInputError(
      "{}{}unknown alignment method '{}' (expected none, reinhard, histogram, learned or model)",
      where,
      where.empty() ? "" : ": ",
      name);
}

std::vector<std::string> AlignMethodNames() {
  std::vector<std::string> names;
  for (const AlignMethod method : kAlignMethods) names.emplace_back(AlignMethodName(method));
  return names;
}

}  // namespace posecompass
