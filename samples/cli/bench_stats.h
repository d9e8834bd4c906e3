// Statistics the benches print: their figures are medians, which a shared,
// noisy machine moves least.
#pragma once

#include <algorithm>
#include <vector>

namespace umf::cli {

// The median (the mean of the middle two for an even count); 0 for none.
inline double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  if (v.empty()) return 0.0;
  return v.size() % 2 ? v[v.size() / 2] : 0.5 * (v[v.size() / 2 - 1] + v[v.size() / 2]);
}

}  // namespace umf::cli
