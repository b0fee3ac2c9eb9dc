// Summary statistics of plain samples.
#pragma once

#include <vector>

namespace posecompass {

// Median (mean of the two middle values for an even count). Empty input: NaN.
double Median(std::vector<double> values);

}  // namespace posecompass
