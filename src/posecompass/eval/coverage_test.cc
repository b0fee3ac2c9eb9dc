#include "posecompass/eval/coverage.h"

#include <fmt/format.h>
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <limits>

#include "posecompass/io/dataset.h"
#include "posecompass/util/error.h"

namespace posecompass {
namespace {

namespace fs = std::filesystem;

Pose At(double x, double y, double yaw_deg) {
  Pose pose;
  pose.translation = Eigen::Vector3d(x, y, 0.0);
  pose.rotation =
      Eigen::Quaterniond(Eigen::AngleAxisd(yaw_deg * M_PI / 180.0, Eigen::Vector3d::UnitZ()));
  return pose;
}

TEST(Coverage, DistanceIsCentrePlusPointThreeMetresPerRadian) {
  // 0.3 m apart and turned 90 deg: 0.3 + 0.3 * pi / 2.
  EXPECT_NEAR(CoverageDistance(At(0, 0, 0), At(0.3, 0, 90)), 0.3 + 0.15 * M_PI, 1e-12);
  EXPECT_NEAR(CoverageDistance(At(1, 2, 30), At(1, 2, 30)), 0.0, 1e-7);
}

TEST(Coverage, NearestTradesCentreAgainstRotation) {
  // Reference 0 is 10 cm away and turned 30 deg (d_m = 0.1 + 0.3 * pi / 6 =
  // 0.2571); reference 1 is 20 cm away, same heading (0.2): 1 is nearer
  // under d_m although its centre is further.
  const std::vector<Pose> references = {At(0.1, 0, 30), At(0, 0.2, 0), At(5, 5, 0)};
  const std::vector<NearestPose> nearest = NearestPoses({At(0, 0, 0)}, references);
  ASSERT_EQ(nearest.size(), 1u);
  EXPECT_EQ(nearest[0].index, 1u);
  EXPECT_NEAR(nearest[0].distance_m, 0.2, 1e-12);
  EXPECT_NEAR(nearest[0].centre_m, 0.2, 1e-12);
  EXPECT_NEAR(nearest[0].rotation_deg, 0.0, 1e-6);
  // Heading 40 deg: 0.1 + 0.3 * (10 deg) = 0.1524 against 0.2 + 0.3 * (40
  // deg) = 0.4094: reference 0.
  EXPECT_EQ(NearestPoses({At(0, 0, 40)}, references)[0].index, 0u);
  EXPECT_NEAR(NearestPoses({At(0, 0, 40)}, references)[0].rotation_deg, 10.0, 1e-9);
}

TEST(Coverage, TiesGoToTheLowerIndex) {
  const std::vector<NearestPose> nearest =
      NearestPoses({At(0, 0, 0)}, {At(1, 0, 0), At(-1, 0, 0), At(0, 1, 0)});
  EXPECT_EQ(nearest[0].index, 0u);
}

TEST(Coverage, MatchesBruteForceOverManyPoses) {
  std::vector<Pose> queries, references;
  for (int i = 0; i < 40; ++i) queries.push_back(At(0.05 * i, 0.3 * std::sin(i), 7.0 * i));
  for (int j = 0; j < 60; ++j) references.push_back(At(0.04 * j, 0.2 * std::cos(j), 11.0 * j));
  const std::vector<NearestPose> nearest = NearestPoses(queries, references);
  for (size_t q = 0; q < queries.size(); ++q) {
    double best = std::numeric_limits<double>::infinity();
    size_t index = 0;
    for (size_t r = 0; r < references.size(); ++r) {
      const double d = CoverageDistance(queries[q], references[r]);
      if (d < best) best = d, index = r;
    }
    EXPECT_EQ(nearest[q].index, index) << q;
    EXPECT_NEAR(nearest[q].distance_m, best, 1e-12) << q;
  }
}

TEST(Coverage, QuantilesInterpolateBetweenOrderStatistics) {
  // Sorted 1..11: position 0.1 * 10 = 1 -> 2; 0.9 * 10 = 9 -> 10.
  const Spread spread = SpreadOf({11, 3, 1, 2, 5, 4, 7, 6, 9, 8, 10});
  EXPECT_DOUBLE_EQ(spread.p10, 2.0);
  EXPECT_DOUBLE_EQ(spread.median, 6.0);
  EXPECT_DOUBLE_EQ(spread.p90, 10.0);
  // {0, 10}: position 0.1 -> 1.0.
  EXPECT_DOUBLE_EQ(Quantile({10, 0}, 0.1), 1.0);
  EXPECT_TRUE(std::isnan(Quantile({}, 0.5)));
}

TEST(Coverage, SummaryOfAHandMadeSplit) {
  // Nearest centres 0.1, 0.2, 0.4 m, headings all equal.
  const CoverageSummary summary = TestToTrainCoverage({At(0.1, 0, 0), At(1.2, 0, 0), At(0, 2.4, 0)},
                                                      {At(0, 0, 0), At(1, 0, 0), At(0, 2, 0)});
  EXPECT_EQ(summary.frames[1].index, 1u);
  EXPECT_NEAR(summary.distance_m.median, 0.2, 1e-9);
  EXPECT_NEAR(summary.centre_cm.median, 20.0, 1e-7);
  EXPECT_NEAR(summary.centre_cm.p10, 12.0, 1e-7);  // 10 + 0.2 * (20 - 10)
  EXPECT_NEAR(summary.centre_cm.p90, 36.0, 1e-7);  // 20 + 0.8 * (40 - 20)
  const auto json = summary.ToJson();
  EXPECT_EQ(json["test_frames"], 3);
  EXPECT_NEAR(json["d_m"]["median"].get<double>(), 0.2, 1e-9);
  EXPECT_NE(summary.Report().find("median d_m 0.200 (20.0 cm, 0.0 deg)"), std::string::npos)
      << summary.Report();
  EXPECT_THROW(TestToTrainCoverage({}, {At(0, 0, 0)}), InputError);
  EXPECT_THROW(TestToTrainCoverage({At(0, 0, 0)}, {}), InputError);
}

TEST(Coverage, CentreFigureIsTheNearestCentreOnItsOwn) {
  // The d_m-nearest pose is 20 cm away with the same heading (d_m 0.2); the
  // nearest centre, 10 cm away, is turned 90 deg (d_m 0.571).
  const CoverageSummary summary =
      TestToTrainCoverage({At(0, 0, 0)}, {At(0.1, 0, 90), At(0, 0.2, 0)});
  EXPECT_EQ(summary.frames[0].index, 1u);
  EXPECT_NEAR(summary.frames[0].centre_m, 0.2, 1e-12);
  EXPECT_NEAR(summary.nearest_centre_m[0], 0.1, 1e-12);
  EXPECT_NEAR(summary.distance_m.median, 0.2, 1e-12);
  EXPECT_NEAR(summary.centre_cm.median, 10.0, 1e-9);
  EXPECT_NEAR(summary.rotation_deg.median, 0.0, 1e-6);
}

TEST(Coverage, SevenScenesHeadsOfficialSplit) {
  const fs::path heads = fs::path(POSECOMPASS_SHARED_DATA) / "7scenes" / "heads";
  if (!fs::exists(heads)) GTEST_SKIP() << "shared data absent: " << heads;
  const auto train = ReadDataset(heads).Poses();
  const auto test = ReadDataset(heads, {DatasetFormat::kAuto, Split::kTest}).Poses();
  const CoverageSummary summary = TestToTrainCoverage(test, train);
  // The figures DESIGN §5 quotes, to their printed precision.
  EXPECT_EQ(fmt::format("{:.3f}", summary.distance_m.median), "0.204");
  EXPECT_EQ(fmt::format("{:.1f}", summary.centre_cm.median), "9.7");
  EXPECT_EQ(fmt::format("{:.1f}", summary.rotation_deg.median), "16.7");
}

TEST(ErrorBins, HandMadeFramesFallIntoTheFixedBins) {
  const std::vector<double> distance = {0.05, 0.1, 0.15, 0.25, 0.29, 0.31, 0.7, 2.0};
  const std::vector<double> translation = {1, 2, 4, 5, 7, 9, 20, 40};
  const std::vector<double> rotation = {0.1, 0.2, 0.4, 0.5, 0.7, 0.9, 2, 4};
  const std::vector<ErrorBin> bins = BinErrorsByDistance(distance, translation, rotation);
  ASSERT_EQ(bins.size(), 5u);
  EXPECT_EQ(bins[0].count, 1u);  // [0, 0.1): 0.05
  EXPECT_EQ(bins[1].count, 2u);  // [0.1, 0.2): 0.1 (the lower edge is inside), 0.15
  EXPECT_DOUBLE_EQ(bins[1].median_translation_cm, 3.0);
  EXPECT_DOUBLE_EQ(bins[1].median_rotation_deg, 0.3);
  EXPECT_EQ(bins[2].count, 2u);  // [0.2, 0.3)
  EXPECT_DOUBLE_EQ(bins[2].median_translation_cm, 6.0);
  EXPECT_EQ(bins[3].count, 1u);  // [0.3, 0.5)
  EXPECT_EQ(bins[4].count, 2u);  // >= 0.5
  EXPECT_DOUBLE_EQ(bins[4].median_translation_cm, 30.0);
  EXPECT_TRUE(std::isinf(bins[4].high_m));
  const auto json = ErrorBinsJson(bins);
  EXPECT_TRUE(json[4]["high_m"].is_null());
  EXPECT_EQ(json[3]["count"], 1);
  EXPECT_NE(ErrorBinsReport(bins).find("d_m >= 0.50"), std::string::npos);
}

TEST(ErrorBins, EmptyBinsHaveNoMedianAndBadInputIsAnError) {
  const std::vector<ErrorBin> bins = BinErrorsByDistance({0.05}, {1.0}, {1.0});
  EXPECT_EQ(bins[2].count, 0u);
  EXPECT_TRUE(std::isnan(bins[2].median_translation_cm));
  EXPECT_TRUE(ErrorBinsJson(bins)[2]["median_translation_cm"].is_null());
  EXPECT_NE(ErrorBinsReport(bins).find("no frames"), std::string::npos);
  EXPECT_THROW(BinErrorsByDistance({0.1, 0.2}, {1.0}, {1.0, 2.0}), InputError);
  EXPECT_THROW(BinErrorsByDistance({std::nan("")}, {1.0}, {1.0}), InputError);
  // Custom edges: below the first edge goes to the first bin.
  const std::vector<ErrorBin> custom = BinErrorsByDistance({0.0, 1.5}, {1, 2}, {1, 2}, {1.0, 2.0});
  ASSERT_EQ(custom.size(), 1u);
  EXPECT_EQ(custom[0].count, 2u);
}

// Poses in units of 0.5 m with that scale: the metric coverage, in metres; an
// assumed scale reports it in scene units.
TEST(Coverage, SceneUnitsUseTheMetresPerRadianInUnits) {
  const std::vector<Pose> train = {At(0.1, 0, 30), At(0, 0.2, 0), At(5, 5, 0)};
  const std::vector<Pose> test = {At(0, 0, 0), At(0.1, 0.05, 20)};
  const auto doubled = [](std::vector<Pose> poses) {
    for (Pose& pose : poses) pose.translation *= 2.0;
    return poses;
  };
  const CoverageSummary metric = TestToTrainCoverage(test, train);
  SceneScale half;
  half.metres_per_unit = 0.5;
  half.source = ScaleSource::kStated;
  const CoverageSummary stated = TestToTrainCoverage(doubled(test), doubled(train), half);
  for (size_t i = 0; i < test.size(); ++i) {
    EXPECT_EQ(stated.frames[i].index, metric.frames[i].index);
    EXPECT_NEAR(stated.frames[i].distance_m, metric.frames[i].distance_m, 1e-12);
    EXPECT_NEAR(stated.nearest_centre_m[i], metric.nearest_centre_m[i], 1e-12);
  }
  EXPECT_EQ(stated.ToJson().size(), metric.ToJson().size());  // the metric fields
  EXPECT_TRUE(stated.ToJson().contains("d_m"));
  EXPECT_NEAR(stated.distance_m.median, metric.distance_m.median, 1e-12);
  EXPECT_EQ(metric.ToJson()["metres_per_radian"], kCoverageMetresPerRadian);
  half.source = ScaleSource::kAssumed;
  half.extent = 2.0;
  const CoverageSummary assumed = TestToTrainCoverage(doubled(test), doubled(train), half);
  const auto json = assumed.ToJson();
  EXPECT_EQ(json["units"], "scene");
  EXPECT_NEAR(json["units_per_radian"].get<double>(), 0.6, 1e-12);
  EXPECT_NEAR(json["d_units"]["median"].get<double>(), 2.0 * metric.distance_m.median, 1e-12);
  EXPECT_NEAR(json["d_fraction"]["median"].get<double>(), metric.distance_m.median, 1e-12);  // / 2
  EXPECT_FALSE(json.contains("d_m"));
  EXPECT_FALSE(json.contains("centre_cm"));
  EXPECT_NE(assumed.Report().find("units"), std::string::npos);
  // The bins: the metre edges at the assumed scale, written in units.
  const auto bins = ErrorBinsJson(BinErrorsByDistance({0.05, 0.25}, {1.0, 2.0}, {0.5, 0.5}), half);
  EXPECT_NEAR(bins[0]["high_units"].get<double>(), 0.2, 1e-12);
  EXPECT_NEAR(bins[0]["median_translation_units"].get<double>(), 0.02, 1e-12);
  EXPECT_FALSE(bins[0].contains("median_translation_cm"));
}

}  // namespace
}  // namespace posecompass
