#include "posecompass/cli/command_registry.h"

#include <spdlog/sinks/stdout_color_sinks.h>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <cstdlib>
#include <exception>

#include "posecompass/util/error.h"

namespace posecompass {

std::vector<CommandEntry>& CommandRegistry() {
  static std::vector<CommandEntry> registry;
  return registry;
}

CommandRegistrar::CommandRegistrar(std::string name, CommandSetup setup) {
  CommandRegistry().push_back({std::move(name), std::move(setup)});
}

namespace {
void SetUpLogging(const std::string& level) {
  static bool done = false;
  if (!done) {
    auto logger = spdlog::stderr_color_mt("posecompass");
    spdlog::set_default_logger(logger);
    spdlog::set_pattern("[%H:%M:%S] %^%l%$ %v");
    done = true;
  }
  spdlog::set_level(spdlog::level::from_str(level));
}
}  // namespace

int RunCli(int argc, const char* const* argv) {
  CLI::App app{
      "PoseCompass: choose, render and learn from the synthetic views that help an "
      "absolute pose regressor most."};
  app.require_subcommand(1);
  std::string log_level = "info";
  app.add_option("--log-level", log_level, "trace, debug, info, warn, error or off")
      ->check(CLI::IsMember({"trace", "debug", "info", "warn", "error", "off"}));
  auto commands = CommandRegistry();
  std::sort(commands.begin(), commands.end(), [](const CommandEntry& a, const CommandEntry& b) {
    return a.name < b.name;
  });
  for (const CommandEntry& entry : commands) entry.setup(app);
  app.parse_complete_callback([&log_level] { SetUpLogging(log_level); });
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    if (e.get_exit_code() == 0) return app.exit(e);
    // An unknown flag is the likelier mistake than the missing one it hides.
    for (const CLI::App* command : app.get_subcommands()) {
      const auto extras = command->remaining();
      if (!extras.empty()) {
        std::fprintf(stderr,
                     "posecompass %s: error: unknown argument '%s' (see --help)\n",
                     command->get_name().c_str(),
                     extras.front().c_str());
        return 2;
      }
    }
    if (!app.remaining().empty()) {
      std::fprintf(stderr,
                   "posecompass: error: unknown command '%s' (see --help)\n",
                   app.remaining().front().c_str());
      return 2;
    }
    std::fprintf(stderr, "posecompass: error: %s (see --help)\n", e.what());
    return 2;
  } catch (const InputError& e) {
    std::fprintf(stderr, "posecompass: error: %s\n", e.what());
    return 1;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "posecompass: error: %s\n", e.what());
    return 1;
  }
  return 0;
}

int RunCli(const std::vector<std::string>& args) {
  std::vector<const char*> argv;
  argv.reserve(args.size());
  for (const std::string& arg : args) argv.push_back(arg.c_str());
  return RunCli(static_cast<int>(argv.size()), argv.data());
}

}  // namespace posecompass
