// Fixture for layering_test: the nested module top_part.
#pragma once

namespace fixture {
int Part();
}  // namespace fixture
