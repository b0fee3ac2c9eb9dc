// Summary statistics of plain samples.
#pragma once

#include <vector>

namespace posecompass {

// Median (mean of the two middle values for an even count). Empty input: NaN.
double Median(std::vector<double> values);

// Spearman's rank correlation of paired samples: the Pearson correlation of
// their ranks, ties given their mean rank. NaN for fewer than two pairs, sizes
// that differ, or a constant sample.
double SpearmanCorrelation(const std::vector<double>& a, const std::vector<double>& b);

}  // namespace posecompass
