#include "posecompass/top/part/part.h"

namespace fixture {
int Part() { return 1; }
}  // namespace fixture
