#include "posecompass/top/top.h"

namespace fixture {
int Top() { return Part() + 1; }
}  // namespace fixture
