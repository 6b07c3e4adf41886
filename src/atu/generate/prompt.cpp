#include "atu/generate/prompt.h"

#include "atu/core/error.h"

namespace atu::generate {

std::string full_prompt(const std::string& action) {
  const size_t first = action.find_first_not_of(" \t\r\n");
  if (first == std::string::npos) fail(ErrorCode::kBadValue, "prompt", "", "the action text is empty");
  const size_t last = action.find_last_not_of(" \t\r\n.");
  std::string a = action.substr(first, last - first + 1);
  return "An award winning documentary about a person " + a + ".\n" +
         "Energetically " + a + ".\n"
         "Dynamic movement.\n"
         "Light grey person.\n"
         "Realistic movement. Realistic motion. Realistic human body.\n"
         "Wide angle shot showcasing the man, dynamic movement, this video is incredibly detailed and high "
         "resolution, the uniform light is impressive, a masterpiece.\n"
         "Clear illumination. Bright light. No dark light.\n"
         "Fixed camera. No zoom in.";
}

}  // namespace atu::generate
