// Fixture for layering_test: an edge up to the enclosing module (no target
// lists this file except in the test that expects it to be rejected).
#include "posecompass/top/top.h"

namespace fixture {
int PartUp() { return Top(); }
}  // namespace fixture
