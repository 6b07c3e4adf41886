// Each subcommand registers its options on the CLI11 app and returns the function that runs
// it; main() parses, sets up logging and threads, then runs the chosen one.
#pragma once

#include <CLI/CLI.hpp>
#include <nlohmann/json_fwd.hpp>

#include <functional>
#include <memory>
#include <string>
#include <vector>

namespace atu::body {
class PosePrior;
}

namespace atu::fit {
struct TrackerOptions;
struct ObservationOptions;
}

namespace atu::cli {

struct Command {
  CLI::App* app;
  std::function<void()> run;
};

using Commands = std::vector<Command>;

void add_render_command(CLI::App& app, Commands& commands);
void add_mesh_commands(CLI::App& app, Commands& commands);
void add_demo_command(CLI::App& app, Commands& commands);
void add_body_commands(CLI::App& app, Commands& commands);
void add_landmarks_commands(CLI::App& app, Commands& commands);
void add_bench_commands(CLI::App& app, Commands& commands);
void add_motion_commands(CLI::App& app, Commands& commands);
void add_generate_command(CLI::App& app, Commands& commands);
void add_video_commands(CLI::App& app, Commands& commands);
void add_prior_commands(CLI::App& app, Commands& commands);
void add_register_command(CLI::App& app, Commands& commands);
void add_track_commands(CLI::App& app, Commands& commands);  // after add_bench_commands
void add_animate_command(CLI::App& app, Commands& commands);

// The tracker's and the video observations' options every command that tracks exposes
// (track_command.cpp).
void add_tracker_options(CLI::App* sub, fit::TrackerOptions& options);
void add_observation_options(CLI::App* sub, fit::ObservationOptions& options);

// The --prior of a command that fits a body: "none" -> "" (no prior); "" -> the prior
// setup.sh installed for the model (body::installed_pose_prior), logged, else ""; a path
// stays as it is.
std::string resolve_prior_option(const std::string& option, const std::string& model_spec);

// The prior resolve_prior_option names, loaded; null when it names none.
std::unique_ptr<body::PosePrior> load_prior_option(const std::string& option, const std::string& model_spec);

// An on/off setting as two flags, --name and --no-name, each on its own help line, the default
// named in words. CLI11's "--name,!--no-name" prints "{false}" after the pair, which reads as
// the default where the default is on. The two exclude each other. value keeps its default
// unless one is given, and must outlive the parse.
void add_switch(CLI::App* sub, const std::string& name, bool& value, const std::string& what);

// A setting on by default that only --no-name turns off (prints no "{false}" either).
void add_off_flag(CLI::App* sub, const std::string& name, bool& value, const std::string& what);

// Prints JSON to stdout, or writes it atomically when path is not empty.
void emit_json(const std::string& text, const std::string& path);

// The machine a result was computed on (core/machine.h) and the threads it used, for the records
// of results that differ between machines: {"cpu", "blas", "blas_kernels", "threads"}.
nlohmann::json machine_json();

}  // namespace atu::cli
