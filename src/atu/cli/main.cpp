// The atu executable: `atu <command> ...`. Every failure a user can cause ends in one line on
// stderr naming the stage, the file and what was expected, and a non-zero exit status.
#include <ATen/Parallel.h>

#include <cstdio>
#include <nlohmann/json.hpp>

#include "atu/cli/command.h"
#include "atu/core/atomic_file.h"
#include "atu/core/runtime.h"
#include "atu/core/error.h"
#include "atu/core/log.h"
#include "atu/core/machine.h"
#include "atu/core/parallel.h"
#include "atu/core/version.h"

namespace atu::cli {

void emit_json(const std::string& text, const std::string& path) {
  if (path.empty() || path == "-") {
    std::fwrite(text.data(), 1, text.size(), stdout);
    std::fputc('\n', stdout);
  } else {
    write_file_atomic(path, text + "\n", "json output");
  }
}

nlohmann::json machine_json() {
  const MachineDescription machine = describe_machine();
  return {{"cpu", machine.cpu}, {"blas", machine.blas}, {"blas_kernels", machine.blas_kernels}, {"threads", num_threads()}};
}

void add_switch(CLI::App* sub, const std::string& name, bool& value, const std::string& what) {
  const char* const default_on = value ? " (on by default)" : " (off by default)";
  CLI::Option* on = sub->add_flag_callback("--" + name, [&value] { value = true; }, what + default_on);
  CLI::Option* off = sub->add_flag_callback("--no-" + name, [&value] { value = false; },
                                            "Turn --" + name + " off" + (value ? "" : " (the default)"));
  on->excludes(off);
}

void add_off_flag(CLI::App* sub, const std::string& name, bool& value, const std::string& what) {
  sub->add_flag_callback("--no-" + name, [&value] { value = false; }, what);
}

}  // namespace atu::cli

int main(int argc, char** argv) {
  using namespace atu;
  CLI::App app{"atu: animate a static humanoid mesh from a text prompt.\n"
               "Every command prints --help; results go to files or stdout, logs to stderr.",
               "atu"};
  // The machine too: the same version computes other numbers on another CPU (core/machine.h).
  // Read only when asked, not on every command's start.
  app.set_version_flag("--version", [] {
    return build_name() + "\nmachine: " + to_string(describe_machine());
  });
  app.require_subcommand(1);
  int verbose = 0;
  bool quiet = false;
  int threads = 0;
  app.add_flag("-v,--verbose", verbose, "More log output (repeat for trace)");
  app.add_flag("-q,--quiet", quiet, "Only warnings and errors on stderr");
  app.add_option("--threads", threads, "CPU threads (default: all cores, or ATU_NUM_THREADS)")->check(CLI::Range(1, 1024));

  cli::Commands commands;
  cli::add_render_command(app, commands);
  cli::add_mesh_commands(app, commands);
  cli::add_body_commands(app, commands);
  cli::add_motion_commands(app, commands);
  cli::add_generate_command(app, commands);
  cli::add_video_commands(app, commands);
  cli::add_prior_commands(app, commands);
  cli::add_register_command(app, commands);
  cli::add_landmarks_commands(app, commands);
  cli::add_bench_commands(app, commands);
  cli::add_track_commands(app, commands);
  cli::add_animate_command(app, commands);
  cli::add_demo_command(app, commands);

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  }

  init_logging(quiet ? -1 : verbose);
  if (threads > 0) set_num_threads(threads);
  configure_runtime();
  at::set_num_threads(num_threads());

  try {
    for (const auto& command : commands) {
      if (command.app->parsed()) {
        command.run();
        return 0;
      }
    }
    std::fprintf(stderr, "atu: error: no command given (see atu --help)\n");
    return 2;
  } catch (const Error& e) {
    std::fprintf(stderr, "atu: error: %s\n", e.what());
    return 1;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "atu: internal error: %s\n", e.what());
    return 3;
  }
}
