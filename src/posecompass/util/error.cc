#include "posecompass/util/error.h"

#include <cstdio>
#include <cstdlib>
#include <string_view>

namespace posecompass {

void ExitWithInternalError(const char* file, int line, const std::string& message) {
  // The path from src/ on (posecompass/<module>/<file>), not the build machine's.
  std::string_view path(file);
  const size_t src = path.rfind("src/");
  if (src != std::string_view::npos) path.remove_prefix(src + 4);
  std::fflush(nullptr);
  std::fprintf(stderr,
               "internal error: %s (%.*s:%d)\n",
               message.c_str(),
               static_cast<int>(path.size()),
               path.data(),
               line);
  std::fflush(nullptr);
  // _Exit: no static destructors while other threads (TBB) may still run.
  std::_Exit(kInternalErrorExitStatus);
}

}  // namespace posecompass
