#include "posecompass/cli/command_registry.h"

int main(int argc, char** argv) { return posecompass::RunCli(argc, argv); }
