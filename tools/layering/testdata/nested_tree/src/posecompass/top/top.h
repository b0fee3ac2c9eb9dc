// Fixture for layering_test: a module whose folder holds a nested module
// (part/, the module top_part).
#pragma once

#include "posecompass/top/part/part.h"

namespace fixture {
int Top();
}  // namespace fixture
