#include "posecompass/low/low.h"

namespace fixture {
int Low() { return 1; }
}  // namespace fixture
