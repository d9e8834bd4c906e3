#include "umf/eval/pair_spacing.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "umf/core/error.h"

namespace umf {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

double median(std::vector<double> v) {
  if (v.empty()) return kNaN;
  const size_t mid = v.size() / 2;
  std::nth_element(v.begin(), v.begin() + static_cast<long>(mid), v.end());
  const double upper = v[mid];
  if (v.size() % 2 == 1) return upper;
  return 0.5 * (upper + *std::max_element(v.begin(), v.begin() + static_cast<long>(mid)));
}

}  // namespace

PairCloseness pair_closeness(const JointMotion& a, const JointMotion& b) {
  if (a.frames.empty() || a.frames.size() != b.frames.size())
    throw InvalidArgument("pair closeness needs two motions of the same, non-zero length (" +
                          std::to_string(a.frames.size()) + " and " + std::to_string(b.frames.size()) + " frames)");
  PairCloseness c{std::numeric_limits<double>::infinity(), std::numeric_limits<double>::infinity()};
  for (size_t t = 0; t < a.frames.size(); ++t) {
    const glm::vec3 d = a.frames[t][kPelvis] - b.frames[t][kPelvis];
    c.closest_pelvises_m = std::min(c.closest_pelvises_m, std::hypot(double(d.x), double(d.z)));
    for (Joint wa : {kLeftWrist, kRightWrist})
      for (Joint wb : {kLeftWrist, kRightWrist})
        c.closest_wrists_m = std::min(c.closest_wrists_m, double(glm::length(a.frames[t][wa] - b.frames[t][wb])));
  }
  return c;
}

PairSpacing pair_spacing(const std::vector<PairCloseness>& scenes, const std::vector<bool>& touching) {
  if (scenes.empty() || scenes.size() != touching.size())
    throw InvalidArgument("pair spacing needs one touching flag per scene (" + std::to_string(scenes.size()) +
                          " scenes, " + std::to_string(touching.size()) + " flags)");
  std::vector<double> all, touching_pelvises;
  int meet_touching = 0, meet_other = 0, other = 0;
  for (size_t i = 0; i < scenes.size(); ++i) {
    const bool meet = scenes[i].closest_wrists_m < kHandsMeetM;
    all.push_back(scenes[i].closest_pelvises_m);
    if (touching[i]) {
      touching_pelvises.push_back(scenes[i].closest_pelvises_m);
      meet_touching += meet;
    } else {
      ++other;
      meet_other += meet;
    }
  }
  const double n_touching = static_cast<double>(touching_pelvises.size());
  return {median(all), median(touching_pelvises), n_touching > 0 ? meet_touching / n_touching : kNaN,
          other > 0 ? static_cast<double>(meet_other) / other : kNaN};
}

}  // namespace umf
