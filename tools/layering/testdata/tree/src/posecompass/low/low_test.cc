#include "posecompass/low/low.h"

int main() { return fixture::Low() == 1 ? 0 : 1; }
