// The names of the f_gs variants: apart from observability.cc, so that code
// that only reads settings (the run config, the sanitized readers of fuzz/)
// needs no renderer.
#include <string>
#include <string_view>
#include <vector>

#include "posecompass/observability/observability.h"
#include "posecompass/util/error.h"

namespace posecompass {

namespace {
constexpr ObservabilityVariant kVariants[] = {
    ObservabilityVariant::kPaper, ObservabilityVariant::kNoRatio, ObservabilityVariant::kCoverage};
}  // namespace

std::string_view ObservabilityVariantName(ObservabilityVariant variant) {
  switch (variant) {
    case ObservabilityVariant::kPaper:
      return "paper";
    case ObservabilityVariant::kNoRatio:
      return "no-ratio";
    case ObservabilityVariant::kCoverage:
      return "coverage";
  }
  return "paper";
}

ObservabilityVariant ParseObservabilityVariant(std::string_view name, std::string_view where) {
  for (const ObservabilityVariant variant : kVariants) {
    if (ObservabilityVariantName(variant) == name) return variant;
  }
  ThrowInputError("{}{}unknown f_gs variant '{}' (expected paper, no-ratio or coverage)",
                  where,
                  where.empty() ? "" : ": ",
                  name);
}

std::vector<std::string> ObservabilityVariantNames() {
  std::vector<std::string> names;
  for (const ObservabilityVariant variant : kVariants) {
    names.emplace_back(ObservabilityVariantName(variant));
  }
  return names;
}

}  // namespace posecompass
