// Runs the real atu executable: exit codes, one-line errors, outputs on disk.
#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <thread>

#include <nlohmann/json.hpp>

#include "atu/core/atomic_file.h"
#include "atu/core/error.h"
#include "atu/core/testing.h"
#include "atu/io/image_io.h"
#include "atu/io/npy.h"
#include "atu/io/video_io.h"
#include "atu/vision/model_files.h"

namespace atu {
namespace {
namespace fs = std::filesystem;

struct CommandResult {
  int status = -1;
  std::string out;
  std::string err;
};

// environment: assignments put before the command ("NAME=value ..."), or "".
CommandResult run_atu(const std::string& args, const fs::path& dir, const std::string& environment = "") {
  const fs::path out = dir / "stdout.txt", err = dir / "stderr.txt";
  const std::string command = environment + (environment.empty() ? "" : " ") + std::string(ATU_EXECUTABLE) + " " + args +
                              " >" + out.string() + " 2>" + err.string();
  CommandResult r;
  const int raw = std::system(command.c_str());
  r.status = WIFEXITED(raw) ? WEXITSTATUS(raw) : -1;
  r.out = read_file(out, "test");
  r.err = read_file(err, "test");
  fs::remove(out);
  fs::remove(err);
  return r;
}

// Lines of stderr that report an error (the log may print progress lines before it).
int count_error_lines(const std::string& text) {
  int errors = 0;
  size_t start = 0;
  while (start < text.size()) {
    const size_t end = text.find('\n', start);
    const std::string line = text.substr(start, end == std::string::npos ? std::string::npos : end - start);
    if (line.find("error") != std::string::npos) ++errors;
    if (end == std::string::npos) break;
    start = end + 1;
  }
  return errors;
}

// The last non-empty line of stderr.
std::string last_line(const std::string& text) {
  std::string t = text;
  while (!t.empty() && t.back() == '\n') t.pop_back();
  const size_t at = t.rfind('\n');
  return at == std::string::npos ? t : t.substr(at + 1);
}

// OPENBLAS_CORETYPE, read by OpenBLAS as atu loads, pins the kernels a run reports (and sums
// with): the way to reproduce another machine's BLAS (core/machine.h). Prescott's run on every
// x86-64 CPU.
TEST(Cli, VersionNamesTheBlasKernelsThatEnvironmentPins) {
#if defined(__x86_64__)
  const auto dir = testing::fresh_temp_dir("cli_machine");
  const CommandResult plain = run_atu("--version", dir);
  ASSERT_EQ(plain.status, 0);
  if (plain.out.find("OpenBLAS kernels") == std::string::npos) GTEST_SKIP() << "the BLAS is not OpenBLAS: " << plain.out;
  const CommandResult pinned = run_atu("--version", dir, "OPENBLAS_CORETYPE=Prescott");
  ASSERT_EQ(pinned.status, 0);
  EXPECT_NE(pinned.out.find("; OpenBLAS kernels Prescott\n"), std::string::npos) << pinned.out;
#else
  GTEST_SKIP() << "OpenBLAS's Prescott kernels are x86-64's";
#endif
}

TEST(Cli, HelpAndVersion) {
  const auto dir = testing::fresh_temp_dir("cli_help");
  const CommandResult help = run_atu("--help", dir);
  EXPECT_EQ(help.status, 0);
  EXPECT_NE(help.out.find("render"), std::string::npos);
  const CommandResult version = run_atu("--version", dir);
  EXPECT_EQ(version.status, 0);
  EXPECT_EQ(version.out.rfind("atu ", 0), 0u) << version.out;
  EXPECT_NE(version.out.find("\nmachine: "), std::string::npos) << version.out;
  for (const char* sub : {"render", "mesh", "mesh info", "demo", "body", "body export", "body info", "body import-makehuman"}) {
    const CommandResult r = run_atu(std::string(sub) + " --help", dir);
    EXPECT_EQ(r.status, 0) << sub;
    EXPECT_NE(r.out.find("Usage"), std::string::npos) << sub;
  }
  EXPECT_NE(run_atu("no-such-command", dir).status, 0);
  EXPECT_NE(run_atu("", dir).status, 0);
}

// An on/off setting shows both its flags, each with its own line and its default in words
// (CLI11's own "--x,--no-x{false}" read as "off by default"), and refuses both at once.
TEST(Cli, OnOffSwitchesNameTheirDefaultAndRefuseBothAtOnce) {
  const auto dir = testing::fresh_temp_dir("cli_switches");
  for (const char* sub : {"track", "animate", "bench tracking"}) {
    const CommandResult r = run_atu(std::string(sub) + " --help", dir);
    ASSERT_EQ(r.status, 0) << sub;
    EXPECT_EQ(r.out.find("{false}"), std::string::npos) << sub << ":\n" << r.out;
    EXPECT_NE(r.out.find("--no-world-leg-depth"), std::string::npos) << sub;
    EXPECT_NE(r.out.find("heading (on by default)"), std::string::npos) << sub << ": --world-leg-depth is on";
    EXPECT_NE(r.out.find("ARAP (off by default)"), std::string::npos) << sub << ": --offsets is off";
    EXPECT_NE(r.out.find("mirrored (twice the landmark model's time) (off by default)"), std::string::npos)
        << sub << ": --landmark-mirror is off";
  }
  const CommandResult both = run_atu("bench tracking --offsets --no-offsets --print-sequences", dir);
  EXPECT_NE(both.status, 0);
  EXPECT_NE(both.err.find("excludes"), std::string::npos) << both.err;
}

TEST(Cli, RenderWritesTheConditioningFrameInBothOrientations) {
  const fs::path mesh = testing::assimp_models_dir() / "Collada/human.zae";
  ATU_REQUIRE_FILE(mesh);
  const auto dir = testing::fresh_temp_dir("cli_render");
  const CommandResult portrait = run_atu("render " + mesh.string() + " -o " + (dir / "p.png").string() + " --camera-out " +
                                   (dir / "cam.json").string() + " --supersample 2",
                               dir);
  ASSERT_EQ(portrait.status, 0) << portrait.err;
  EXPECT_NE(portrait.err.find("up axis"), std::string::npos) << "the up-axis choice is printed";
  const Image p = io::read_image(dir / "p.png");
  EXPECT_EQ(p.width, 768);
  EXPECT_EQ(p.height, 1280);
  EXPECT_EQ(p.at(0, 0)[0], 255);
  EXPECT_LT(p.at(384, 640)[0], 250) << "the body covers the image centre";

  const CommandResult landscape = run_atu("render " + mesh.string() + " -o " + (dir / "l.jpg").string() +
                                    " --width 640 --height 384 --azimuth 90 --supersample 1",
                                dir);
  ASSERT_EQ(landscape.status, 0) << landscape.err;
  EXPECT_EQ(io::read_image(dir / "l.jpg").width, 640);

  // Reusing the camera file reproduces the first render exactly.
  const CommandResult again = run_atu("render " + mesh.string() + " -o " + (dir / "again.png").string() + " --camera " +
                                (dir / "cam.json").string() + " --supersample 2",
                            dir);
  ASSERT_EQ(again.status, 0) << again.err;
  EXPECT_EQ(io::read_image(dir / "again.png").pixels, p.pixels);
}

TEST(Cli, MeshInfoPrintsJson) {
  const fs::path mesh = testing::assimp_models_dir() / "BLEND/HUMAN.blend";
  ATU_REQUIRE_FILE(mesh);
  const auto dir = testing::fresh_temp_dir("cli_info");
  const CommandResult r = run_atu("mesh info " + mesh.string(), dir);
  ASSERT_EQ(r.status, 0) << r.err;
  const nlohmann::json info = nlohmann::json::parse(r.out);
  EXPECT_GT(info["faces"].get<int>(), 1000);
  EXPECT_EQ(info["up_axis"], "+z");
  EXPECT_TRUE(info.contains("watertight"));
  EXPECT_TRUE(info.contains("components"));
  EXPECT_EQ(info["bounding_box"]["size"].size(), 3u);
}

TEST(Cli, BadInputEndsInOneLineNamingTheFile) {
  const auto dir = testing::fresh_temp_dir("cli_bad");
  write_file_atomic(dir / "garbage.obj", "v 1 2\nf x y z\n\x01\x02", "test");
  write_file_atomic(dir / "unknown.abc123", "x", "test");
  const std::string cases[] = {
      "render " + (dir / "missing.obj").string() + " -o " + (dir / "a.png").string(),
      "render " + (dir / "garbage.obj").string() + " -o " + (dir / "a.png").string(),
      "render " + (dir / "unknown.abc123").string() + " -o " + (dir / "a.png").string(),
      "mesh info " + (dir / "missing.obj").string(),
  };
  for (const std::string& args : cases) {
    const CommandResult r = run_atu(args, dir);
    EXPECT_NE(r.status, 0) << args;
    EXPECT_EQ(count_error_lines(r.err), 1) << r.err;
    EXPECT_EQ(last_line(r.err).rfind("atu: error: ", 0), 0u) << r.err;
    EXPECT_FALSE(fs::exists(dir / "a.png"));
  }
  const fs::path mesh = testing::assimp_models_dir() / "Collada/human.zae";
  if (fs::exists(mesh)) {
    const CommandResult bad_ext = run_atu("render " + mesh.string() + " -o " + (dir / "a.tiff").string(), dir);
    EXPECT_NE(bad_ext.status, 0);
    EXPECT_NE(bad_ext.err.find("a.tiff"), std::string::npos);
    fs::create_directories(dir / "folder.png");
    const CommandResult folder = run_atu("render " + mesh.string() + " -o " + (dir / "folder.png").string() + " --supersample 1", dir);
    EXPECT_NE(folder.status, 0);
    EXPECT_EQ(count_error_lines(folder.err), 1) << folder.err;
    EXPECT_NE(last_line(folder.err).find("folder.png"), std::string::npos) << folder.err;
  }
}

TEST(Cli, BodyInfoAndExport) {
  const auto dir = testing::fresh_temp_dir("cli_body");
  const CommandResult info = run_atu("body info --model default", dir);
  ASSERT_EQ(info.status, 0) << info.err;
  const nlohmann::json j = nlohmann::json::parse(info.out);
  EXPECT_EQ(j["joints"], 24);
  EXPECT_EQ(j["shape_dimensions"], 10);
  EXPECT_EQ(j["blazepose_landmarks_mapped"], 33);
  EXPECT_EQ(j["smpl_joint_map"]["left_elbow"], "left_elbow");
  for (const char* pose : {"rest", "tpose", "apose", "bent"}) {
    const fs::path out = dir / (std::string(pose) + ".ply");
    const CommandResult r = run_atu(std::string("body export --model default --beta 1,-0.5 --pose ") + pose + " -o " + out.string(), dir);
    ASSERT_EQ(r.status, 0) << r.err;
    EXPECT_GT(fs::file_size(out), 100000u);
  }
  const CommandResult bad = run_atu("body info --model smpl:" + (dir / "missing.npz").string(), dir);
  EXPECT_NE(bad.status, 0);
  EXPECT_NE(last_line(bad.err).find("missing.npz"), std::string::npos) << bad.err;
  EXPECT_NE(run_atu("body export --model default --pose kneel -o " + (dir / "x.ply").string(), dir).status, 0);
  EXPECT_NE(run_atu("body export --model default --beta a,b -o " + (dir / "x.ply").string(), dir).status, 0);
  const CommandResult no_assets = run_atu("body import-makehuman " + (dir / "nope").string() + " -o " + (dir / "m.npz").string(), dir);
  EXPECT_NE(no_assets.status, 0);
  EXPECT_FALSE(fs::exists(dir / "m.npz"));
}

// Runs a shell command line; stdout and stderr as run_atu.
CommandResult run_shell(const std::string& line, const fs::path& dir) {
  const fs::path out = dir / "stdout.txt", err = dir / "stderr.txt";
  CommandResult r;
  const int raw = std::system(("bash -c \"" + line + "\" >" + out.string() + " 2>" + err.string()).c_str());
  r.status = WIFEXITED(raw) ? WEXITSTATUS(raw) : -1;
  r.out = read_file(out, "test");
  r.err = read_file(err, "test");
  return r;
}

// Where the executable itself looks (ATU_MODELS_DIR, ATU_DATA_DIR, XDG_DATA_HOME, ~/.local/share).
bool have_pipeline_models() {
  try {
    vision::landmark_model_path("full");  // each throws kNotFound when its file is missing
    vision::detector_model_path();
    return true;
  } catch (const Error&) {
    return false;
  }
}

// Small sizes and few iterations: the whole pipeline in seconds.
const char* kQuick = " --width 192 --height 320 --duration 0.4 --work-width 96 --work-height 160 --views 8";

// One quick demo run per test process (the tests below read its outputs).
struct DemoRun {
  fs::path dir;
  CommandResult result;
};
const DemoRun& quick_demo() {
  static const DemoRun run = [] {
    DemoRun r;
    r.dir = testing::fresh_temp_dir("cli_demo");
    r.result = run_atu("demo -o " + (r.dir / "out").string() + kQuick + " --iterations 20", r.dir);
    return r;
  }();
  return run;
}

fs::path gltf_check_modules() {
  const char* data = std::getenv("ATU_DATA_DIR");
  const char* home = std::getenv("HOME");
  const fs::path root = data && *data ? fs::path(data) : fs::path(home ? home : "") / ".local" / "share" / "atu";
  return root / "node" / "gltf-check-1" / "node_modules";
}

TEST(Cli, PromptPrintsTheFullPromptAndRefusesAnEmptyAction) {
  const auto dir = testing::fresh_temp_dir("cli_prompt");
  const CommandResult r = run_atu("prompt 'dancing K-pop'", dir);
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_NE(r.out.find("dancing K-pop"), std::string::npos) << r.out;
  EXPECT_GT(r.out.size(), 100u) << "the template, not only the action";
  EXPECT_NE(run_atu("prompt '  '", dir).status, 0);
}

TEST(Cli, DemoRunsTheWholePipelineAndPrintsTheTrackingError) {
  const DemoRun& demo = quick_demo();
  const CommandResult& r = demo.result;
  if (r.status != 0 && r.err.find("setup.sh") != std::string::npos) GTEST_SKIP() << "BlazePose models not installed";
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_NE(r.out.find("MPJPE"), std::string::npos) << r.out;
  // It says which pose prior it used: setup.sh's for the default body, or none.
  EXPECT_NE(r.err.find("pose prior: "), std::string::npos) << r.err;
  for (const char* f : {"first_frame.png", "prompt.txt", "animation.glb", "animation_skinned.glb", "motion.npz", "motion.bvh",
                        "preview.mp4", "evaluation.json", "summary.json"}) {
    EXPECT_TRUE(fs::exists(demo.dir / "out" / f)) << f;
  }
  EXPECT_EQ(io::read_image(demo.dir / "out" / "first_frame.png").width, 192);
  EXPECT_NE(read_file(demo.dir / "out" / "prompt.txt", "test").find("boxing"), std::string::npos);
}

TEST(Cli, ExportsLoadInThreeJsAndPassTheKhronosValidator) {
  if (!fs::exists(gltf_check_modules() / "three") || std::system("command -v node >/dev/null 2>&1") != 0) {
    GTEST_SKIP() << "node or the glTF checkers (setup.sh) are not installed";
  }
  const DemoRun& demo = quick_demo();
  if (demo.result.status != 0) GTEST_SKIP() << "the demo did not run: " << demo.result.err;
  const fs::path script = fs::path(ATU_SOURCE_DIR) / "tools" / "check_gltf.mjs";
  for (const char* file : {"animation.glb", "animation_skinned.glb"}) {
    const CommandResult r = run_shell("node " + script.string() + " " + gltf_check_modules().string() + " " +
                                          (demo.dir / "out" / file).string(), demo.dir);
    ASSERT_EQ(r.status, 0) << file << ": " << r.out << r.err;
    const nlohmann::json j = nlohmann::json::parse(r.out);
    EXPECT_EQ(j["validatorErrors"], 0) << file << ": " << r.out;
    EXPECT_EQ(j["validatorWarnings"], 0) << file << ": " << r.out;
    EXPECT_EQ(j["animations"], 1) << file;
    EXPECT_NEAR(j["duration"].get<double>(), 11 / 30.0, 1e-4) << file;  // 12 frames at 30 fps
    EXPECT_EQ(j["vertices"], 14788) << file;
    if (std::string(file) == "animation.glb") {
      EXPECT_EQ(j["morphTargets"], 12);
    } else {
      EXPECT_TRUE(j["skinned"].get<bool>());
      EXPECT_EQ(j["tracks"], 26);  // body translation and rotation, 24 joint rotations
    }
  }
}

TEST(Cli, ExportsImportInHeadlessBlender) {
  if (std::system("command -v blender >/dev/null 2>&1") != 0) GTEST_SKIP() << "blender is not installed";
  const DemoRun& demo = quick_demo();
  if (demo.result.status != 0) GTEST_SKIP() << "the demo did not run: " << demo.result.err;
  const fs::path script = fs::path(ATU_SOURCE_DIR) / "tools" / "blender_import_check.py";
  for (const char* file : {"animation.glb", "animation_skinned.glb"}) {
    const CommandResult r = run_shell("blender -b --factory-startup --python " + script.string() + " -- " +
                                          (demo.dir / "out" / file).string(), demo.dir);
    ASSERT_EQ(r.status, 0) << file << ": " << r.err;
    const size_t at = r.out.find("ATU_BLENDER ");
    ASSERT_NE(at, std::string::npos) << r.out;
    const nlohmann::json j = nlohmann::json::parse(r.out.substr(at + 12, r.out.find('\n', at) - at - 12));
    EXPECT_EQ(j["vertices"], 14788) << file;
    EXPECT_GE(j["actions"], 1) << file;
    if (std::string(file) == "animation.glb") {
      EXPECT_GE(j["shape_keys"], 12);
    } else {
      EXPECT_EQ(j["bones"], 24);
    }
  }
}

std::vector<float> npz_values(const fs::path& path, const std::string& key) {
  return io::read_npz(path).at(key).values<float>();
}

TEST(Cli, AnimateKilledDuringTrackingResumesToTheSameResult) {
  if (!have_pipeline_models()) GTEST_SKIP() << "BlazePose models not installed";
  const auto dir = testing::fresh_temp_dir("cli_resume");
  const std::string mesh = (dir / "body.ply").string();
  ASSERT_EQ(run_atu("body export --model default -o " + mesh, dir).status, 0);
  const std::string args = "animate " + mesh + " --prompt boxing" + kQuick +
                           " --iterations 120 --checkpoint-every 10 --converge-window 0 --no-preview --no-skinned -o ";
  // Killed with SIGKILL (no chance to clean up) once tracking has a checkpoint. The wait has
  // no tight deadline: under CI load the stages before tracking take minutes; it ends early
  // when the process exits on its own.
  const fs::path work = dir / "killed";
  // Built before fork: the child of a threaded process may only call async-signal-safe functions.
  const std::string command = "exec " + std::string(ATU_EXECUTABLE) + " " + args + work.string() + " >/dev/null 2>&1";
  const pid_t pid = ::fork();
  ASSERT_GE(pid, 0);
  if (pid == 0) {
    ::execl("/bin/sh", "sh", "-c", command.c_str(), static_cast<char*>(nullptr));
    ::_exit(127);
  }
  bool checkpointed = false;
  bool exited = false;
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::minutes(15);
  while (!checkpointed && !exited && std::chrono::steady_clock::now() < deadline) {
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
    checkpointed = fs::exists(work / "tracking" / "checkpoint.pt");
    int status = 0;
    exited = ::waitpid(pid, &status, WNOHANG) == pid;
  }
  if (!exited) {
    ::kill(pid, SIGKILL);
    int status = 0;
    ::waitpid(pid, &status, 0);
  }
  ASSERT_FALSE(exited && !checkpointed) << "atu animate exited before writing a checkpoint";
  ASSERT_TRUE(checkpointed) << "no checkpoint appeared";
  ASSERT_FALSE(fs::exists(work / "tracking" / "tracking.npz")) << "tracking finished before the kill: make it longer";
  const nlohmann::json manifest = nlohmann::json::parse(read_file(work / "manifest.json", "test"));
  EXPECT_TRUE(manifest["stages"].contains("video"));
  EXPECT_FALSE(manifest["stages"].contains("tracking"));

  // The same command resumes from the checkpoint...
  const CommandResult resumed = run_atu(args + work.string(), dir);
  ASSERT_EQ(resumed.status, 0) << resumed.err;
  EXPECT_NE(resumed.out.find("resumed at"), std::string::npos) << resumed.out;
  EXPECT_EQ(resumed.out.find("video          ran"), std::string::npos) << "earlier stages must be skipped: " << resumed.out;
  fs::copy_file(work / "tracking" / "tracking.npz", dir / "resumed.npz");
  fs::copy_file(work / "motion.npz", dir / "resumed_motion.npz");
  // ...and ends where an uninterrupted tracking of the same video ends.
  const CommandResult fresh = run_atu(args + work.string() + " --from tracking", dir);
  ASSERT_EQ(fresh.status, 0) << fresh.err;
  EXPECT_EQ(fresh.out.find("resumed at"), std::string::npos) << fresh.out;
  for (const char* key : {"pose", "translation", "mesh_vertices"}) {
    const std::vector<float> a = npz_values(dir / "resumed.npz", key);
    const std::vector<float> b = npz_values(work / "tracking" / "tracking.npz", key);
    ASSERT_EQ(a.size(), b.size()) << key;
    float worst = 0;
    for (size_t i = 0; i < a.size(); ++i) worst = std::max(worst, std::abs(a[i] - b[i]));
    EXPECT_LT(worst, 1e-5f) << key;
  }
  EXPECT_EQ(io::read_npz(dir / "resumed_motion.npz").at("poses").values<float>(),
            io::read_npz(work / "motion.npz").at("poses").values<float>());
  EXPECT_TRUE(fs::exists(work / "animation.glb"));
  EXPECT_FALSE(fs::exists(work / "animation_skinned.glb")) << "--no-skinned";
  EXPECT_FALSE(fs::exists(work / "preview.mp4")) << "--no-preview";
}

TEST(Cli, AnimateOnAFullDiskFailsCleanlyAndKeepsEarlierStages) {
  if (!have_pipeline_models()) GTEST_SKIP() << "BlazePose models not installed";
  const auto dir = testing::fresh_temp_dir("cli_disk_full");
  const std::string mesh = (dir / "body.ply").string();
  ASSERT_EQ(run_atu("body export --model default -o " + mesh, dir).status, 0);
  const fs::path work = dir / "work";
  // Files above 2.4 MB cannot be written (ulimit -f; SIGXFSZ ignored, so writes fail with
  // EFBIG as on a full disk): the 2.7 MB animation.glb is the first such file.
  const CommandResult r = run_shell("ulimit -f 2400; trap '' XFSZ; exec " + std::string(ATU_EXECUTABLE) + " animate " + mesh +
                                        " --prompt boxing" + kQuick + " --iterations 10 -o " + work.string(),
                                    dir);
  EXPECT_EQ(r.status, 1) << r.err;
  EXPECT_NE(last_line(r.err).find("atu: error: glTF export"), std::string::npos) << r.err;
  EXPECT_NE(last_line(r.err).find("disk full"), std::string::npos) << r.err;
  const nlohmann::json manifest = nlohmann::json::parse(read_file(work / "manifest.json", "test"));
  for (const char* stage : {"prepare", "registration", "video", "tracking"}) EXPECT_TRUE(manifest["stages"].contains(stage)) << stage;
  EXPECT_FALSE(manifest["stages"].contains("export"));
  EXPECT_FALSE(fs::exists(work / "animation.glb"));
  EXPECT_NO_THROW(io::read_npz(work / "tracking" / "tracking.npz"));
  for (const auto& entry : fs::recursive_directory_iterator(work)) {
    EXPECT_EQ(entry.path().filename().string().find(".tmp"), std::string::npos) << "left behind: " << entry.path();
  }
}

TEST(Cli, LandmarksOnAPhotoAndAVideoMarkFramesWithoutAPerson) {
  const fs::path photo = testing::opencv_data_dir() / "messi5.jpg";
  ATU_REQUIRE_FILE(photo);
  const auto dir = testing::fresh_temp_dir("cli_landmarks");
  const CommandResult r = run_atu("landmarks " + photo.string() + " -o " + (dir / "l.json").string() + " --overlay " +
                                      (dir / "l.png").string(),
                                  dir);
  if (r.status != 0 && r.err.find("setup.sh") != std::string::npos) GTEST_SKIP() << "BlazePose models not installed";
  ASSERT_EQ(r.status, 0) << r.err;
  const nlohmann::json j = nlohmann::json::parse(read_file(dir / "l.json", "test"));
  ASSERT_EQ(j["frames"].size(), 1u);
  EXPECT_TRUE(j["frames"][0]["found"].get<bool>());
  EXPECT_EQ(j["frames"][0]["landmarks"].size(), 33u);
  EXPECT_EQ(io::read_image(dir / "l.png").width, io::read_image(photo).width);

  // A video: the photo, then black frames (no person), then the photo again.
  const Image messi = io::read_image(photo);
  Image black(messi.width, messi.height, 3);
  {
    io::VideoWriter writer(dir / "clip.mp4", messi.width, messi.height, 10.0);
    for (int i = 0; i < 6; ++i) writer.write(i == 2 || i == 3 ? black : messi);
    writer.close();
  }
  const CommandResult v = run_atu("landmarks " + (dir / "clip.mp4").string() + " --model lite -o " +
                                      (dir / "v.json").string() + " --overlay " + (dir / "v.mp4").string(),
                                  dir);
  ASSERT_EQ(v.status, 0) << v.err;
  const nlohmann::json vj = nlohmann::json::parse(read_file(dir / "v.json", "test"));
  ASSERT_EQ(vj["frames"].size(), 6u);
  for (int i = 0; i < 6; ++i) EXPECT_EQ(vj["frames"][i]["found"].get<bool>(), i != 2 && i != 3) << i;
  EXPECT_EQ(vj["frames_with_person"], 4);
  EXPECT_EQ(io::read_video(dir / "v.mp4").frames.size(), 6u);
  // The mirrored second reading marks the same frames, and lands beside the plain reading.
  const CommandResult m = run_atu("landmarks " + (dir / "clip.mp4").string() + " --model lite --mirror -o " +
                                      (dir / "m.json").string(),
                                  dir);
  ASSERT_EQ(m.status, 0) << m.err;
  const nlohmann::json mj = nlohmann::json::parse(read_file(dir / "m.json", "test"));
  ASSERT_EQ(mj["frames"].size(), 6u);
  for (int i = 0; i < 6; ++i) EXPECT_EQ(mj["frames"][i]["found"].get<bool>(), i != 2 && i != 3) << i;
  const nlohmann::json& plain_nose = vj["frames"][0]["landmarks"][0];
  const nlohmann::json& mirrored_nose = mj["frames"][0]["landmarks"][0];
  EXPECT_LT(std::hypot(plain_nose["x"].get<double>() - mirrored_nose["x"].get<double>(),
                       plain_nose["y"].get<double>() - mirrored_nose["y"].get<double>()),
            10.0);

  // Missing model: the message says how to install it; no output is left behind.
  const std::string env = "ATU_MODELS_DIR=" + (dir / "no-models").string() + " ";
  const int raw = std::system((env + ATU_EXECUTABLE + " landmarks " + photo.string() + " -o " + (dir / "n.json").string() +
                               " 2>" + (dir / "err.txt").string())
                                  .c_str());
  EXPECT_NE(WEXITSTATUS(raw), 0);
  EXPECT_NE(read_file(dir / "err.txt", "test").find("setup.sh"), std::string::npos);
  EXPECT_FALSE(fs::exists(dir / "n.json"));
}

}  // namespace
}  // namespace atu

namespace atu {
namespace {

TEST(Cli, MotionRetargetExportAndGenerate) {
  const fs::path bvh = testing::assimp_models_dir() / "BVH" / "01_01.bvh";
  ATU_REQUIRE_FILE(bvh);
  const auto dir = testing::fresh_temp_dir("cli_motion");
  const fs::path motion = dir / "motion.npz";
  const CommandResult r = run_atu("motion retarget " + bvh.string() + " --model default --fps 30 --duration 2 -o " +
                                      motion.string() + " --report " + (dir / "report.json").string(),
                                  dir);
  ASSERT_EQ(r.status, 0) << r.err;
  const nlohmann::json report = nlohmann::json::parse(read_file(dir / "report.json", "test"));
  EXPECT_EQ(report["frames"], 60);
  EXPECT_EQ(report["mapping"]["left_shoulder"], "LeftArm");
  const CommandResult info = run_atu("motion info " + motion.string(), dir);
  ASSERT_EQ(info.status, 0) << info.err;
  EXPECT_EQ(nlohmann::json::parse(info.out)["frames"], 60);
  const CommandResult exported = run_atu("motion export-bvh " + motion.string() + " -o " + (dir / "back.bvh").string(), dir);
  ASSERT_EQ(exported.status, 0) << exported.err;
  const CommandResult back_info = run_atu("motion info " + (dir / "back.bvh").string(), dir);
  EXPECT_EQ(nlohmann::json::parse(back_info.out)["frames"], 60);

  const fs::path video = dir / "video.mp4";
  const CommandResult g = run_atu("generate --backend mocap --mesh default --motion " + motion.string() +
                                      " --duration 1 --width 192 --height 320 -o " + video.string() + " --gt " +
                                      (dir / "gt.npz").string(),
                                  dir);
  ASSERT_EQ(g.status, 0) << g.err;
  const io::Video v = io::read_video(video);
  EXPECT_EQ(v.frames.size(), 30u);
  EXPECT_EQ(v.frames[0].width, 192);
  EXPECT_TRUE(fs::exists(dir / "gt.npz"));

  // Bad input: a truncated BVH, names that match nothing, NaN, zero frames, a plain mesh.
  const std::string text = read_file(bvh, "test");
  write_file_atomic(dir / "truncated.bvh", text.substr(0, text.size() / 2), "test");
  write_file_atomic(dir / "names.bvh",
                    "HIERARCHY\nROOT A\n{\n OFFSET 0 0 0\n CHANNELS 3 Zrotation Xrotation Yrotation\n End Site\n {\n  OFFSET 0 1 0\n }\n}\n"
                    "MOTION\nFrames: 1\nFrame Time: 0.01\n0 0 0\n",
                    "test");
  write_file_atomic(dir / "nan.bvh",
                    "HIERARCHY\nROOT A\n{\n OFFSET 0 0 0\n CHANNELS 3 Zrotation Xrotation Yrotation\n End Site\n {\n  OFFSET 0 1 0\n }\n}\n"
                    "MOTION\nFrames: 1\nFrame Time: 0.01\n0 nan 0\n",
                    "test");
  write_file_atomic(dir / "empty.bvh",
                    "HIERARCHY\nROOT A\n{\n OFFSET 0 0 0\n CHANNELS 3 Zrotation Xrotation Yrotation\n End Site\n {\n  OFFSET 0 1 0\n }\n}\n"
                    "MOTION\nFrames: 0\nFrame Time: 0.01\n",
                    "test");
  for (const char* name : {"truncated.bvh", "names.bvh", "nan.bvh", "empty.bvh"}) {
    const CommandResult bad = run_atu("motion retarget " + (dir / name).string() + " -o " + (dir / "x.npz").string(), dir);
    EXPECT_NE(bad.status, 0) << name;
    EXPECT_EQ(count_error_lines(bad.err), 1) << bad.err;
    EXPECT_NE(last_line(bad.err).find(name), std::string::npos) << bad.err;
    EXPECT_FALSE(fs::exists(dir / "x.npz"));
  }
  const fs::path mesh = testing::assimp_models_dir() / "Collada/human.zae";
  const CommandResult not_body = run_atu("generate --mesh " + mesh.string() + " --motion " + bvh.string() + " -o " + (dir / "y.mp4").string(), dir);
  EXPECT_NE(not_body.status, 0);
  EXPECT_NE(last_line(not_body.err).find("registration"), std::string::npos) << not_body.err;
  EXPECT_FALSE(fs::exists(dir / "y.mp4"));
}

TEST(Cli, PriorTrainAndEvalOnHeldOutFrames) {
  const fs::path bvh = testing::assimp_models_dir() / "BVH" / "01_01.bvh";
  ATU_REQUIRE_FILE(bvh);
  const auto dir = testing::fresh_temp_dir("cli_prior");
  const CommandResult t = run_atu("prior train --bvh " + bvh.string() + " --steps 50 --neurons 64 -o " +
                                      (dir / "prior.npz").string() + " --json " + (dir / "train.json").string(),
                                  dir);
  ASSERT_EQ(t.status, 0) << t.err;
  EXPECT_NE(t.err.find("held out"), std::string::npos);
  const CommandResult e = run_atu("prior eval " + (dir / "prior.npz").string() + " --bvh " + bvh.string(), dir);
  ASSERT_EQ(e.status, 0) << e.err;
  const nlohmann::json eval = nlohmann::json::parse(e.out);
  const nlohmann::json train = nlohmann::json::parse(read_file(dir / "train.json", "test"));
  EXPECT_EQ(eval["frames"], train["heldout"]["frames"]);  // only the held-out tail
  EXPECT_NEAR(eval["reconstruction_error_deg"].get<double>(), train["heldout"]["reconstruction_error_deg"].get<double>(), 1e-3);
}

}  // namespace
}  // namespace atu

namespace atu {
namespace {

TEST(Cli, RegisterFitsAndBindsARealMeshAndRejectsABox) {
  const fs::path mesh = testing::assimp_models_dir() / "Collada/human.zae";
  ATU_REQUIRE_FILE(mesh);
  const auto dir = testing::fresh_temp_dir("cli_register");
  const CommandResult r = run_atu("register " + mesh.string() + " --model default -o " + (dir / "out").string(), dir);
  if (r.status != 0 && r.err.find("setup.sh") != std::string::npos) GTEST_SKIP() << "BlazePose models not installed";
  ASSERT_EQ(r.status, 0) << r.err;
  const nlohmann::json j = nlohmann::json::parse(read_file(dir / "out" / "registration.json", "test"));
  EXPECT_EQ(j["views_with_person"], 16);
  EXPECT_LT(j["joint_error_vs_triangulated_m"].get<double>(), 0.06);
  EXPECT_LT(j["surface_error_m"].get<double>(), 0.03);
  EXPECT_LT(j["binding"]["max_reconstruction_error"].get<double>(), 1e-5);
  for (const char* file : {"registration.npz", "binding.npz", "body.ply", "overlay.png"}) {
    EXPECT_TRUE(fs::exists(dir / "out" / file)) << file;
  }
  // A box is not a person.
  write_file_atomic(dir / "box.obj",
                    "v -1 -1 -1\nv 1 -1 -1\nv 1 1 -1\nv -1 1 -1\nv -1 -1 1\nv 1 -1 1\nv 1 1 1\nv -1 1 1\n"
                    "f 1 3 2\nf 1 4 3\nf 5 6 7\nf 5 7 8\nf 1 2 6\nf 1 6 5\nf 2 3 7\nf 2 7 6\nf 3 4 8\nf 3 8 7\nf 4 1 5\nf 4 5 8\n",
                    "test");
  const CommandResult box = run_atu("register " + (dir / "box.obj").string() + " -o " + (dir / "box").string(), dir);
  EXPECT_NE(box.status, 0);
  EXPECT_NE(last_line(box.err).find("no humanoid found in"), std::string::npos) << box.err;
  EXPECT_FALSE(fs::exists(dir / "box" / "registration.json"));
}

}  // namespace
}  // namespace atu

namespace atu {
namespace {

TEST(Cli, TrackRefusesBadArgumentsByName) {
  const auto dir = testing::fresh_temp_dir("cli_track");
  write_file_atomic(dir / "file.txt", "not a folder", "test");
  write_file_atomic(dir / "tri.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n", "test");
  const std::string mesh = (dir / "tri.obj").string();
  CommandResult r = run_atu("track --mesh " + mesh + " --video v.mp4 --registration reg -o " + (dir / "file.txt").string(), dir);
  EXPECT_NE(r.status, 0);
  EXPECT_NE(last_line(r.err).find("not a folder"), std::string::npos) << r.err;
  r = run_atu("track --mesh " + mesh + " --video v.mp4 --registration " + (dir / "none").string() + " -o " + (dir / "out").string(), dir);
  EXPECT_NE(r.status, 0);
  EXPECT_NE(last_line(r.err).find("registration.npz"), std::string::npos) << r.err;
  r = run_atu("bench tracking --sequences " + (dir / "file.txt").string(), dir);
  EXPECT_NE(r.status, 0);
  EXPECT_NE(last_line(r.err).find("not JSON"), std::string::npos) << r.err;
  r = run_atu("track --mesh " + mesh + " --video v.mp4 --registration reg -o out --silhouette-scale 2", dir);
  EXPECT_NE(r.status, 0);
  EXPECT_NE(r.err.find("--silhouette-scale"), std::string::npos) << r.err;
}

TEST(Cli, BenchTrackingRunsATinySequenceAndSavesItsTracks) {
  if (!have_pipeline_models()) GTEST_SKIP() << "BlazePose models not installed";
  if (!fs::exists(testing::assimp_models_dir() / "BVH" / "01_01.bvh")) GTEST_SKIP() << "assimp-testmodels not installed";
  const auto dir = testing::fresh_temp_dir("cli_bench_tracking");
  write_file_atomic(dir / "seq.json",
                    R"({"sequences": [{"name": "tiny", "clip": "debian:01_01.bvh", "start_s": 1.0, "shape_seed": 3}]})", "test");
  // A small prior for the default body, given by model name as for a two-model set.
  const std::string prior = (dir / "prior.npz").string();
  const CommandResult t = run_atu("prior train --bvh " + (testing::assimp_models_dir() / "BVH" / "01_01.bvh").string() +
                                      " --steps 20 --neurons 32 -o " + prior, dir);
  ASSERT_EQ(t.status, 0) << t.err;
  const std::string bench = "bench tracking --sequences " + (dir / "seq.json").string() + " --max-frames 4 --iterations 3 "
                            "--width 96 --height 160 ";
  const CommandResult misspelt = run_atu(bench + "--prior makehumen=" + prior, dir);
  EXPECT_NE(misspelt.status, 0);
  EXPECT_NE(last_line(misspelt.err).find("'makehumen', which is no body model and no sequence uses"), std::string::npos)
      << misspelt.err;
  // A start too late for the sequence's 5 s (the clip is 22.9 s long) is refused up front; a cut
  // to 4 frames needs only those.
  write_file_atomic(dir / "late.json",
                    R"({"sequences": [{"name": "late", "clip": "debian:01_01.bvh", "start_s": 20.0}]})", "test");
  const std::string late_bench = "bench tracking --sequences " + (dir / "late.json").string() + " --methods atu ";
  const CommandResult late = run_atu(late_bench, dir);
  EXPECT_NE(late.status, 0);
  EXPECT_NE(last_line(late.err).find("sequence late: the clip holds 2.92 s after its start_s 20.00 s, the sequence asks "
                                     "for 5.00 s"), std::string::npos)
      << late.err;
  const CommandResult late_cut = run_atu(late_bench + "--max-frames 4 --iterations 3 --width 96 --height 160", dir);
  EXPECT_EQ(late_cut.status, 0) << late_cut.err;
  // A prior trained on another machine is said: the numbers then match no machine's own.
  io::NpzArchive elsewhere = io::read_npz(prior);
  ASSERT_TRUE(elsewhere.count("atu_meta_machine"));
  elsewhere["atu_meta_machine"] = io::make_text("another CPU; OpenBLAS kernels Haswell");
  io::write_npz(dir / "elsewhere.npz", elsewhere);
  const CommandResult moved = run_atu(late_bench + "--prior " + (dir / "elsewhere.npz").string(), dir);
  EXPECT_NE(moved.status, 0);  // the late start, after the priors are read
  EXPECT_NE(moved.err.find("was trained on another machine (another CPU; OpenBLAS kernels Haswell)"), std::string::npos)
      << moved.err;
  // A real model this set does not use (one flag set for several sequence files) is only said.
  const CommandResult r = run_atu(bench + "--prior default=" + prior + " --prior makehuman=" + prior + " --methods atu --methods no_shading --json " +
                                      (dir / "b.json").string() + " --save-tracks " + (dir / "tracks").string(), dir);
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_EQ(r.err.find("trained on another machine"), std::string::npos) << r.err;  // trained here
  const nlohmann::json j = nlohmann::json::parse(read_file(dir / "b.json", "test"));
  EXPECT_EQ(j["priors"]["default"], prior);
  EXPECT_FALSE(j["priors"].contains("makehuman"));
  // The iteration counts: the per-frame methods' own, whatever --iterations says.
  EXPECT_EQ(j["iterations"]["atu"], 3);
  EXPECT_EQ(j["iterations"]["per_frame"], 12800);
  EXPECT_EQ(j["iterations"]["atu_refine"], 3);  // the per-frame refinement: as many as --iterations
  EXPECT_NE(r.err.find("the prior given for model 'makehuman' is not used"), std::string::npos) << r.err;
  // That prior trained on the sequence's 5 s (frames 30..179 of the clip's first 80%): said.
  EXPECT_EQ(j["sequences"][0]["prior_frames_seen"], 150);
  EXPECT_NE(r.err.find("trained on 150 of the frames"), std::string::npos) << r.err;
  // One trained with the sequences held out has seen none of them.
  const CommandResult held = run_atu("--threads 1 prior train --bvh " + (testing::assimp_models_dir() / "BVH" / "01_01.bvh").string() +
                                         " --hold-out " + (dir / "seq.json").string() + " --steps 5 --neurons 32 -o " +
                                         (dir / "held.npz").string() + " --json " + (dir / "held.json").string(), dir);
  ASSERT_EQ(held.status, 0) << held.err;
  const nlohmann::json held_json = nlohmann::json::parse(read_file(dir / "held.json", "test"));
  EXPECT_EQ(held_json["clips"][0]["excluded_frames"], 150);
  EXPECT_EQ(held_json["threads"], 1);  // the sums' order, which setup.sh checks its installed prior by
  // The file records the windows: its evaluation holds them out as its training did.
  const CommandResult held_eval = run_atu("prior eval " + (dir / "held.npz").string() + " --bvh " +
                                              (testing::assimp_models_dir() / "BVH" / "01_01.bvh").string(), dir);
  ASSERT_EQ(held_eval.status, 0) << held_eval.err;
  EXPECT_EQ(nlohmann::json::parse(held_eval.out)["frames"], held_json["heldout"]["frames"]);
  for (const char* method : {"atu", "no_shading"}) {
    const nlohmann::json& m = j["methods"][method];
    EXPECT_TRUE(std::isfinite(m["mpjpe"].get<double>())) << method;
    // The depth and image-plane parts of the joint error are each at most the whole.
    EXPECT_LE(m["depth_error"].get<double>(), m["mpjpe"].get<double>() + 1e-9) << method;
    EXPECT_LE(m["image_plane_error"].get<double>(), m["mpjpe"].get<double>() + 1e-9) << method;
    EXPECT_GT(m["image_plane_error"].get<double>() + m["depth_error"].get<double>(), 0.0) << method;
    // What the divergence guard did, per sequence.
    for (const char* key : {"frames_poorly_fit", "restarts", "refits"}) {
      EXPECT_GE(m["per_sequence"][0][key].get<int>(), 0) << method << " " << key;
    }
    // How long the fit returned ran, and whether it stopped early.
    EXPECT_GE(m["per_sequence"][0]["iterations"].get<int>(), 3) << method;
    EXPECT_TRUE(m["per_sequence"][0]["converged"].is_boolean()) << method;
    // The refinement's 3, kept or not.
    EXPECT_EQ(m["per_sequence"][0]["refine_iterations"].get<int>() + m["per_sequence"][0]["refine_iterations_rejected"].get<int>(),
              3) << method;
  }
  const io::NpzArchive saved = io::read_npz(dir / "tracks" / "tiny_atu.npz");
  EXPECT_EQ(saved.at("joints").shape, (std::vector<int64_t>{4, 24, 3}));
  EXPECT_EQ(saved.at("gt_joints").shape, (std::vector<int64_t>{4, 24, 3}));
  EXPECT_EQ(saved.at("cam_from_world").shape, (std::vector<int64_t>{3, 3}));
  // The image landmarks, for tools/landmark_errors.py: the truth's and the track's projected, and
  // the targets the 2D term pulled towards (pixels and confidence).
  EXPECT_EQ(saved.at("gt_landmarks_px").shape, (std::vector<int64_t>{4, 33, 2}));
  EXPECT_EQ(saved.at("body_landmarks_px").shape, (std::vector<int64_t>{4, 33, 2}));
  EXPECT_EQ(saved.at("landmark_targets").shape, (std::vector<int64_t>{4, 33, 3}));
  EXPECT_TRUE(fs::exists(dir / "tracks" / "tiny_no_shading.npz"));
}

}  // namespace
}  // namespace atu
