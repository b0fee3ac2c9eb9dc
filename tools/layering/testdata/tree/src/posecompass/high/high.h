// Fixture for layering_test: a module on top of low (the edge that
// undeclared_targets.json leaves out of the DEPS of posecompass_high).
#pragma once

#include "posecompass/low/low.h"

namespace fixture {
int High();
}  // namespace fixture
