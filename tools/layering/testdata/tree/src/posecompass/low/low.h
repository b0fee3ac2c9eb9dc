// Fixture for layering_test: the bottom module.
#pragma once

namespace fixture {
int Low();
}  // namespace fixture
