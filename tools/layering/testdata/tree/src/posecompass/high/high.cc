#include "posecompass/high/high.h"

namespace fixture {
int High() { return Low() + 1; }
}  // namespace fixture
