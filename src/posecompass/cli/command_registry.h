// Subcommands of the `posecompass` binary register themselves here: each
// *_command.cc defines one with PC_REGISTER_COMMAND, so adding a command needs no
// edit elsewhere.
#pragma once

#include <CLI/CLI.hpp>
#include <functional>
#include <string>
#include <vector>

namespace posecompass {

// Adds a subcommand (with its flags and callback) to the application.
using CommandSetup = std::function<void(CLI::App& app)>;

struct CommandEntry {
  std::string name;
  CommandSetup setup;
};

std::vector<CommandEntry>& CommandRegistry();

struct CommandRegistrar {
  CommandRegistrar(std::string name, CommandSetup setup);
};

// Runs the CLI: parses argv, runs the chosen command; returns the exit code.
// Input errors become one line on stderr and exit code 1; usage errors exit 2.
int RunCli(int argc, const char* const* argv);
int RunCli(const std::vector<std::string>& args);

}  // namespace posecompass

#define PC_REGISTER_COMMAND(name, setup) \
  static const ::posecompass::CommandRegistrar pc_command_registrar_##setup(name, setup)
