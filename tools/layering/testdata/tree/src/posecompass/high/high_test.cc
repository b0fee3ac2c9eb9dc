#include "posecompass/high/high.h"
// A comment is not an edge: #include "posecompass/other/other.h"
#include <vector>

#include "posecompass/low/low.h"

int main() { return fixture::High() == fixture::Low() + 1 ? 0 : 1; }
