#include "umf/retarget/body_capsules.h"

#include <algorithm>
#include <array>

#include <glm/geometric.hpp>

namespace umf {
namespace {
// Indexed by the joint a bone ends at; entry 0 is the pelvis sphere.
constexpr std::array<float, kNumJoints> kBoneRadius = {
    0.11f, 0.09f, 0.09f, 0.11f, 0.065f, 0.065f, 0.11f, 0.05f, 0.05f, 0.11f, 0.04f,
    0.04f, 0.05f, 0.06f, 0.06f, 0.09f,  0.05f,  0.05f, 0.045f, 0.045f, 0.035f, 0.035f};
}  // namespace

float bone_radius(int joint) { return kBoneRadius.at(static_cast<size_t>(joint)); }

SegmentClosest closest_points(const glm::vec3& p0, const glm::vec3& p1, const glm::vec3& q0, const glm::vec3& q1) {
  glm::vec3 d1 = p1 - p0, d2 = q1 - q0, r = p0 - q0;
  float a = glm::dot(d1, d1), e = glm::dot(d2, d2), f = glm::dot(d2, r);
  float s = 0.0f, t = 0.0f;
  if (a < 1e-10f && e >= 1e-10f) {
    t = std::clamp(f / e, 0.0f, 1.0f);
  } else if (a >= 1e-10f) {
    float c = glm::dot(d1, r);
    if (e < 1e-10f) {
      s = std::clamp(-c / a, 0.0f, 1.0f);
    } else {
      float b = glm::dot(d1, d2), denom = a * e - b * b;
      s = denom > 1e-10f ? std::clamp((b * f - c * e) / denom, 0.0f, 1.0f) : 0.0f;
      t = (b * s + f) / e;
      if (t < 0.0f) {
        t = 0.0f;
        s = std::clamp(-c / a, 0.0f, 1.0f);
      } else if (t > 1.0f) {
        t = 1.0f;
        s = std::clamp((b - c) / a, 0.0f, 1.0f);
      }
    }
  }
  SegmentClosest out{p0 + s * d1, q0 + t * d2};
  out.distance = glm::length(out.on_p - out.on_q);
  return out;
}

double capsule_overlap(const JointPositions& a, const JointPositions& b) {
  // Quick rejection: bodies whose pelvises are 2.5 m apart cannot touch.
  if (glm::length(a[kPelvis] - b[kPelvis]) > 2.5f) return 0.0;
  const auto& parents = smpl_parents();
  double deepest = 0.0;
  for (int i = 0; i < kNumJoints; ++i) {
    glm::vec3 a0 = i == 0 ? a[0] : a[parents[i]];
    for (int j = 0; j < kNumJoints; ++j) {
      glm::vec3 b0 = j == 0 ? b[0] : b[parents[j]];
      float d = closest_points(a0, a[i], b0, b[j]).distance;
      deepest = std::max(deepest, static_cast<double>(kBoneRadius[i] + kBoneRadius[j] - d));
    }
  }
  return deepest;
}

}  // namespace umf
