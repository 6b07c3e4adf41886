// Where atu keeps what it installs or computes once: models from npm (setup.sh puts them in
// data_dir()), compiled body models and caches (cache_dir()).
#pragma once

#include <filesystem>

namespace atu {

// $ATU_DATA_DIR, else $XDG_DATA_HOME/atu, else ~/.local/share/atu.
std::filesystem::path data_dir();
// $ATU_CACHE_DIR, else $XDG_CACHE_HOME/atu, else ~/.cache/atu.
std::filesystem::path cache_dir();

}  // namespace atu
