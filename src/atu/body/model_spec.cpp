#include "atu/body/model_spec.h"

#include "atu/body/default_body.h"
#include "atu/body/makehuman.h"
#include "atu/core/error.h"
#include "atu/core/paths.h"

namespace atu::body {

std::filesystem::path default_makehuman_model_path() { return data_dir() / "models" / "makehuman-cmu_mb.npz"; }

bool is_body_model_spec(const std::string& spec) {
  return spec == "default" || spec == "makehuman" || spec.rfind("makehuman:", 0) == 0 || spec.rfind("smpl:", 0) == 0 ||
         std::filesystem::path(spec).extension() == ".npz";
}

BodyModelData load_body_model(const std::string& spec) {
  const std::string stage = "body model";
  if (spec == "default") return default_body();
  const size_t colon = spec.find(':');
  const std::string kind = colon == std::string::npos ? spec : spec.substr(0, colon);
  const std::string path = colon == std::string::npos ? "" : spec.substr(colon + 1);
  if (kind == "makehuman") {
    if (path.empty()) {
      const std::filesystem::path compiled = default_makehuman_model_path();
      if (!std::filesystem::exists(compiled)) {
        fail(ErrorCode::kNotFound, stage, compiled.string(),
             "no compiled MakeHuman model; get the CC0 MakeHuman assets (see README) and run "
             "`atu body import-makehuman DIR -o {}`, or pass makehuman:DIR",
             compiled.string());
      }
      return load_body_npz(compiled);
    }
    if (std::filesystem::is_directory(path)) return makehuman_body_cached(path);
    return load_body_npz(path);
  }
  if (kind == "smpl") {
    if (path.empty()) fail(ErrorCode::kBadValue, stage, spec, "smpl needs a file: smpl:FILE.npz");
    return load_body_npz(path);
  }
  if (std::filesystem::path(spec).extension() == ".npz") return load_body_npz(spec);
  fail(ErrorCode::kBadValue, stage, spec, "unknown body model (use default, makehuman[:DIR], smpl:FILE.npz or a .npz path)");
}

}  // namespace atu::body
