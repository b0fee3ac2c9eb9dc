// The value types of the run config's field table (run_config_fields.cc):
// how each is read from JSON with its range, checked, written back and shown
// in `posecompass run --help`. Internal to the pipeline module.
#pragma once

#include <cstdint>
#include <filesystem>
#include <limits>
#include <map>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <string_view>
#include <type_traits>
#include <vector>

#include "posecompass/align/align_renders.h"
#include "posecompass/candidates/candidates.h"
#include "posecompass/io/dataset.h"
#include "posecompass/observability/observability.h"
#include "posecompass/ranking/selection.h"
#include "posecompass/reconstruct/views.h"
#include "posecompass/regressor/common/regressor_options.h"

namespace posecompass::config_value {

using Json = nlohmann::json;

// Where a value comes from: the config file or the flag (empty for a config
// built in code), and the field's key. Messages start "<where>: <key>".
struct Where {
  std::string_view where;
  std::string_view key;
};

// The ranges of the table. A number in [min, max], min excluded when
// open_min; the ends left unset are the type's.
template <typename T>
struct Interval {
  T min = std::numeric_limits<T>::lowest();
  T max = std::numeric_limits<T>::max();
  bool open_min = false;

  bool Admits(T value) const { return (open_min ? value > min : value >= min) && value <= max; }
};
template <typename T>
Interval<T> AtLeast(T min) {
  return {min, std::numeric_limits<T>::max(), false};
}
template <typename T>
Interval<T> Between(T min, T max) {
  return {min, max, false};
}
inline Interval<double> Positive() { return {0.0, std::numeric_limits<double>::max(), true}; }
// A non-empty list of numbers, each in (low, high].
struct EachIn {
  double low;
  double high;
};
// A non-empty list.
struct NonEmpty {};
// Any value of the field's type (numbers: any the type holds; floats: finite).
struct AnyValue {};

// The rule of a field given `Rule`: AnyValue on a number is its type's whole interval.
template <typename T>
struct NumberOf {
  using type = T;
};
template <typename T>
struct NumberOf<std::optional<T>> {
  using type = T;
};
template <typename T, typename Rule>
auto EffectiveRule(const Rule& rule) {
  using Number = typename NumberOf<T>::type;
  if constexpr (std::is_same_v<Rule, AnyValue> && std::is_arithmetic_v<Number> &&
                !std::is_same_v<Number, bool>) {
    return Interval<Number>{};
  } else {
    return rule;
  }
}

// Read(value, at, rule, &out): sets out from a non-null JSON value; throws
// InputError naming `at` for a wrong type, an unknown name or a value out of
// range. Admit(value, at, rule): the same range check on a value held.
void Read(const Json& value, const Where& at, const Interval<int>& rule, int* out);
void Read(const Json& value, const Where& at, const Interval<uint64_t>& rule, uint64_t* out);
void Read(const Json& value, const Where& at, const Interval<double>& rule, double* out);
void Read(const Json& value,
          const Where& at,
          const Interval<double>& rule,
          std::optional<double>* out);
void Read(const Json& value, const Where& at, const EachIn& rule, std::vector<double>* out);
void Read(const Json& value, const Where& at, const NonEmpty& rule, std::vector<Strategy>* out);
void Read(const Json& value, const Where& at, AnyValue, bool* out);
void Read(const Json& value, const Where& at, AnyValue, std::filesystem::path* out);
void Read(const Json& value,
          const Where& at,
          AnyValue,
          std::map<std::string, std::filesystem::path>* out);
void Read(const Json& value, const Where& at, AnyValue, DatasetFormat* out);
void Read(const Json& value, const Where& at, AnyValue, CandidatePreset* out);
void Read(const Json& value, const Where& at, AnyValue, AlignMethod* out);
void Read(const Json& value, const Where& at, AnyValue, ObservabilityVariant* out);
void Read(const Json& value, const Where& at, AnyValue, RegressorKind* out);
void Read(const Json& value, const Where& at, AnyValue, CoordinateSource* out);
void Read(const Json& value, const Where& at, AnyValue, AdaptMode* out);
void Read(const Json& value, const Where& at, AnyValue, PoseChoice* out);
void Read(const Json& value, const Where& at, AnyValue, InitMode* out);

void Admit(int value, const Where& at, const Interval<int>& rule);
void Admit(uint64_t value, const Where& at, const Interval<uint64_t>& rule);
void Admit(double value, const Where& at, const Interval<double>& rule);
void Admit(const std::optional<double>& value, const Where& at, const Interval<double>& rule);
void Admit(const std::vector<double>& values, const Where& at, const EachIn& rule);
void Admit(const std::vector<Strategy>& values, const Where& at, const NonEmpty& rule);
template <typename T>
void Admit(const T&, const Where&, AnyValue) {}

// ToJson(value): what the writer and the stage settings hold.
template <typename T>
Json ToJson(const T& value) {
  return value;
}
Json ToJson(const std::optional<double>& value);
Json ToJson(const std::filesystem::path& value);
Json ToJson(const std::vector<Strategy>& value);
Json ToJson(const std::map<std::string, std::filesystem::path>& value);
Json ToJson(DatasetFormat value);
Json ToJson(CandidatePreset value);
Json ToJson(AlignMethod value);
Json ToJson(ObservabilityVariant value);
Json ToJson(RegressorKind value);
Json ToJson(InitMode value);
Json ToJson(CoordinateSource value);
Json ToJson(AdaptMode value);
Json ToJson(PoseChoice value);

// TypeName(static_cast<const T*>(nullptr), rule): what --help shows after the
// flag: "INT >= 1", "FLOAT > 0", "BOOL", "PATH", "{network,patch-index}", ...
std::string TypeName(const int*, const Interval<int>& rule);
std::string TypeName(const uint64_t*, const Interval<uint64_t>& rule);
std::string TypeName(const double*, const Interval<double>& rule);
std::string TypeName(const std::optional<double>*, const Interval<double>& rule);
std::string TypeName(const std::vector<double>*, const EachIn& rule);
std::string TypeName(const std::vector<Strategy>*, const NonEmpty& rule);
std::string TypeName(const bool*, AnyValue);
std::string TypeName(const std::filesystem::path*, AnyValue);
std::string TypeName(const std::map<std::string, std::filesystem::path>*, AnyValue);
std::string TypeName(const DatasetFormat*, AnyValue);
std::string TypeName(const CandidatePreset*, AnyValue);
std::string TypeName(const AlignMethod*, AnyValue);
std::string TypeName(const ObservabilityVariant*, AnyValue);
std::string TypeName(const RegressorKind*, AnyValue);
std::string TypeName(const CoordinateSource*, AnyValue);
std::string TypeName(const AdaptMode*, AnyValue);
std::string TypeName(const PoseChoice*, AnyValue);
std::string TypeName(const InitMode*, AnyValue);

}  // namespace posecompass::config_value
