// The text the video model gets: the user's action inside the paper's prompt template
// (appendix "Full Prompt"), which asks for dynamic motion, a realistic body, a fixed camera
// and bright, uniform light, to avoid static videos, morphing, zooms and dark frames.
#pragma once

#include <string>

namespace atu::generate {

// The action as the user wrote it ("dancing K-pop"), trimmed; throws atu::Error (kBadValue)
// for an empty action.
std::string full_prompt(const std::string& action);

}  // namespace atu::generate
