// The median of a set of values (the mean of the two middle ones for an even count), in
// O(n) by partial sorting; shared by the per-frame and per-window medians of the fit layer.
#pragma once

#include <algorithm>
#include <vector>

namespace atu {

// values: non-empty (the caller decides what an empty set means); taken by value, reordered.
inline double median(std::vector<double> values) {
  const size_t mid = values.size() / 2;
  std::nth_element(values.begin(), values.begin() + mid, values.end());
  const double upper = values[mid];
  if (values.size() % 2 == 1) return upper;
  return 0.5 * (upper + *std::max_element(values.begin(), values.begin() + mid));
}

}  // namespace atu
