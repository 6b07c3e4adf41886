// Logging goes to stderr through spdlog, so stdout carries only a command's result (JSON).
#pragma once

#include <spdlog/spdlog.h>

namespace atu {

// verbosity: -1 quiet (warnings and errors), 0 normal (info), 1 debug, 2 trace.
void init_logging(int verbosity);

}  // namespace atu
