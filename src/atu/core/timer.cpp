#include "atu/core/timer.h"

#include <fmt/format.h>

#include <algorithm>
#include <vector>

namespace atu {

std::string TimingTable::report() const {
  std::vector<std::pair<std::string, Entry>> rows(entries_.begin(), entries_.end());
  std::sort(rows.begin(), rows.end(), [](const auto& a, const auto& b) { return a.second.seconds > b.second.seconds; });
  double total = 0.0;
  for (const auto& row : rows) total += row.second.seconds;
  std::string text;
  for (const auto& [name, entry] : rows) {
    text += fmt::format("  {:<28} {:9.3f} s {:5.1f}%  {:7d} calls\n", name, entry.seconds,
                        total > 0 ? 100.0 * entry.seconds / total : 0.0, entry.calls);
  }
  return text;
}

}  // namespace atu
