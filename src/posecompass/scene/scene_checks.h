// Checks shared by the scene readers: finite values, consistent array sizes,
// warnings. Internal to the scene module.
#pragma once

#include <cstdint>
#include <string>
#include <string_view>

#include "posecompass/scene/gaussians.h"
#include "posecompass/scene/scene_io.h"

namespace posecompass::scene_internal {

// The PLY property name of value `k` (0-based) of the SH block of one channel:
// k = 0 is f_dc_<channel>, k >= 1 is f_rest_<channel * (K - 1) + k - 1>.
std::string ShPropertyName(int channel, int k, int coefficients);

// Checks every Gaussian: NaN anywhere, Inf anywhere but the opacity logit, and a
// rotation of zero length are invalid. Without options.drop_invalid the first
// invalid Gaussian throws InputError "<name>: <noun> <i>: <property> is nan";
// with it, invalid Gaussians are removed (order kept) and counted in
// summary->dropped. Fills summary->gaussians.
void CheckValues(GaussianScene* scene,
                 std::string_view name,
                 std::string_view noun,
                 const SceneReadOptions& options,
                 SceneReadSummary* summary);

// Throws InputError naming `what` if the arrays do not all hold scene.size() Gaussians.
void CheckShape(const GaussianScene& scene, std::string_view what);

// Logit of an opacity stored as byte b (opacity b / 255): log(b / (255 - b)),
// so 0 and 255 give -inf and +inf (opacity 0 and 1 exactly).
float OpacityLogitFromByte(uint8_t b);

// Records a warning in the summary (when given) and logs it.
void AddWarning(SceneReadSummary* summary, std::string message);

}  // namespace posecompass::scene_internal
