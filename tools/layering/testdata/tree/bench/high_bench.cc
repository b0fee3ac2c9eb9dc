#include "posecompass/high/high.h"

int main() { return fixture::High(); }
