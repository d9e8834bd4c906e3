#include "umf/retarget/kinematics.h"

#include <algorithm>
#include <cmath>

#include <glm/geometric.hpp>
#include <glm/gtc/matrix_access.hpp>
#include <glm/gtx/quaternion.hpp>
#include <glm/mat3x3.hpp>

namespace umf {
namespace {

// Orthonormal frame whose columns are (a, a x b, a x (a x b)) normalised;
// frames from rest and observed vector pairs give the rotation between them.
glm::mat3 frame_from(const glm::vec3& a, const glm::vec3& b) {
  glm::vec3 x = glm::normalize(a);
  glm::vec3 z = glm::cross(x, b);
  float n = glm::length(z);
  if (n < 1e-8f) z = glm::cross(x, std::abs(x.y) < 0.9f ? glm::vec3(0, 1, 0) : glm::vec3(1, 0, 0));
  z = glm::normalize(z);
  glm::vec3 y = glm::cross(z, x);
  return glm::mat3(x, y, z);
}

glm::quat rotation_between_frames(const glm::vec3& rest_a, const glm::vec3& rest_b, const glm::vec3& obs_a,
                                  const glm::vec3& obs_b) {
  glm::mat3 r = frame_from(rest_a, rest_b);
  glm::mat3 o = frame_from(obs_a, obs_b);
  return glm::normalize(glm::quat_cast(o * glm::transpose(r)));
}

// Shortest rotation taking direction a onto direction b.
glm::quat swing(const glm::vec3& a, const glm::vec3& b) {
  glm::vec3 an = glm::normalize(a), bn = glm::normalize(b);
  float d = glm::dot(an, bn);
  if (d < -0.999999f) {
    glm::vec3 axis = glm::cross(an, glm::vec3(1, 0, 0));
    if (glm::length(axis) < 1e-6f) axis = glm::cross(an, glm::vec3(0, 1, 0));
    return glm::angleAxis(glm::pi<float>(), glm::normalize(axis));
  }
  return glm::rotation(an, bn);
}

bool usable(const glm::vec3& v) { return glm::length(v) > 1e-7f; }

// Hinge axes in rest coordinates: knees bend about +X, elbows about -Y (left)
// and +Y (right), so the bend normal cross(upper, lower) points along them.
glm::vec3 rest_hinge_axis(int upper_joint) {
  switch (upper_joint) {
    case kLeftHip:
    case kRightHip:
      return {1, 0, 0};
    case kLeftShoulder:
      return {0, -1, 0};
    case kRightShoulder:
      return {0, 1, 0};
    default:
      return {0, 0, 0};
  }
}

}  // namespace

std::array<glm::quat, kNumJoints> global_rotations(const JointRotations& local) {
  std::array<glm::quat, kNumJoints> g{};
  const auto& parents = smpl_parents();
  for (int j = 0; j < kNumJoints; ++j) g[j] = parents[j] < 0 ? local[j] : g[parents[j]] * local[j];
  return g;
}

JointPositions forward_kinematics(const Skeleton& skeleton, const glm::vec3& root, const JointRotations& local) {
  JointPositions p{};
  auto g = global_rotations(local);
  const auto& parents = smpl_parents();
  p[0] = root;
  for (int j = 1; j < kNumJoints; ++j) p[j] = p[parents[j]] + g[parents[j]] * skeleton.offsets[j];
  return p;
}

JointMotion forward_kinematics(const RotationMotion& motion) {
  JointMotion out;
  out.fps = motion.fps;
  out.frames.reserve(motion.rotations.size());
  for (int t = 0; t < motion.num_frames(); ++t)
    out.frames.push_back(forward_kinematics(motion.skeleton, motion.root_positions[t], motion.rotations[t]));
  return out;
}

std::array<float, 6> rotation_to_6d(const glm::quat& q) {
  glm::mat3 m = glm::mat3_cast(q);  // column-major: m[c] is column c
  return {m[0][0], m[0][1], m[0][2], m[1][0], m[1][1], m[1][2]};
}

glm::quat rotation_from_6d(const float* six) {
  glm::vec3 a(six[0], six[1], six[2]), b(six[3], six[4], six[5]);
  glm::vec3 c0 = glm::normalize(a);
  glm::vec3 c1 = b - glm::dot(c0, b) * c0;
  c1 = glm::normalize(c1);
  glm::vec3 c2 = glm::cross(c0, c1);
  return glm::normalize(glm::quat_cast(glm::mat3(c0, c1, c2)));
}

Skeleton estimate_skeleton(const JointMotion& motion) {
  Skeleton s = smpl_reference_skeleton();
  if (motion.frames.empty()) return s;
  const auto& parents = smpl_parents();
  std::vector<float> lengths(motion.frames.size());
  for (int j = 1; j < kNumJoints; ++j) {
    for (size_t t = 0; t < motion.frames.size(); ++t)
      lengths[t] = glm::length(motion.frames[t][j] - motion.frames[t][parents[j]]);
    std::nth_element(lengths.begin(), lengths.begin() + lengths.size() / 2, lengths.end());
    float median = lengths[lengths.size() / 2];
    s.offsets[j] = glm::normalize(s.offsets[j]) * median;
  }
  s.offsets[0] = {0, 0, 0};
  auto rest = s.rest_positions();
  s.offsets[0].y = 0.02f - std::min(rest[kLeftFoot].y, rest[kRightFoot].y);
  return s;
}

JointRotations rotations_from_positions(const JointPositions& p, const Skeleton& skeleton) {
  const auto& o = skeleton.offsets;
  const auto& parents = smpl_parents();
  std::array<glm::quat, kNumJoints> global{};
  for (auto& q : global) q = glm::quat(1, 0, 0, 0);

  // Pelvis: from the hip line and the spine.
  global[kPelvis] = rotation_between_frames(o[kLeftHip] - o[kRightHip], o[kSpine1], p[kLeftHip] - p[kRightHip],
                                            p[kSpine1] - p[kPelvis]);

  for (int j = 1; j < kNumJoints; ++j) {
    const glm::quat parent = global[parents[j]];
    if (j == kSpine3) {
      // Chest: from the collar line and the neck.
      glm::vec3 obs_across = p[kLeftCollar] - p[kRightCollar], obs_up = p[kNeck] - p[kSpine3];
      if (usable(obs_across) && usable(obs_up)) {
        global[j] = rotation_between_frames(o[kLeftCollar] - o[kRightCollar], o[kNeck], obs_across, obs_up);
        continue;
      }
    }
    // The single child whose direction this joint's rotation sets.
    int child = -1;
    for (int c = j + 1; c < kNumJoints; ++c)
      if (parents[c] == j) {
        child = c;
        break;
      }
    if (child < 0 || j == kSpine3) {
      global[j] = parent;  // leaf: rotation not observable from positions
      continue;
    }
    glm::vec3 observed = p[child] - p[j];
    glm::vec3 rest_world = parent * o[child];
    if (!usable(observed) || !usable(rest_world)) {
      global[j] = parent;
      continue;
    }
    glm::quat swung = glm::normalize(swing(rest_world, observed) * parent);
    glm::vec3 hinge = rest_hinge_axis(j);
    if (usable(hinge)) {
      // Twist of hip and shoulder from the bend plane of the next joint.
      // knee -> ankle and elbow -> wrist sit 3 and 2 indices past their parent
      int grandchild = (j == kLeftHip || j == kRightHip) ? child + 3 : child + 2;
      glm::vec3 lower = p[grandchild] - p[child];
      glm::vec3 bend = glm::cross(observed, lower);
      float sin_bend = usable(lower) ? glm::length(bend) / (glm::length(observed) * glm::length(lower)) : 0.0f;
      float w = std::clamp((sin_bend - 0.05f) / 0.25f, 0.0f, 1.0f);
      if (w > 0.0f) {
        glm::quat hinged = rotation_between_frames(o[child], hinge, observed, bend);
        if (glm::dot(hinged, swung) < 0.0f) hinged = -hinged;
        swung = glm::normalize(glm::slerp(swung, hinged, w));
      }
    }
    global[j] = swung;
  }

  JointRotations local{};
  local[0] = global[0];
  for (int j = 1; j < kNumJoints; ++j) local[j] = glm::normalize(glm::inverse(global[parents[j]]) * global[j]);
  return local;
}

RotationMotion rotations_from_positions(const JointMotion& motion, const Skeleton& skeleton) {
  RotationMotion out;
  out.fps = motion.fps;
  out.skeleton = skeleton;
  out.root_positions.reserve(motion.frames.size());
  out.rotations.reserve(motion.frames.size());
  for (const auto& frame : motion.frames) {
    out.root_positions.push_back(frame[kPelvis]);
    JointRotations r = rotations_from_positions(frame, skeleton);
    if (!out.rotations.empty()) {
      const auto& prev = out.rotations.back();
      for (int j = 0; j < kNumJoints; ++j)
        if (glm::dot(r[j], prev[j]) < 0.0f) r[j] = -r[j];
    }
    out.rotations.push_back(r);
  }
  return out;
}

glm::vec3 facing_direction(const JointPositions& p) {
  glm::vec3 across = (p[kFacingJoints[0]] - p[kFacingJoints[1]]) + (p[kFacingJoints[2]] - p[kFacingJoints[3]]);
  glm::vec3 forward = glm::cross(glm::vec3(0, 1, 0), across);
  forward.y = 0.0f;
  float n = glm::length(forward);
  return n > 1e-8f ? forward / n : glm::vec3(0, 0, 1);
}

glm::quat facing_to_z(const JointPositions& p) {
  glm::vec3 f = facing_direction(p);
  float angle = std::atan2(f.x, f.z);  // heading measured from +Z towards +X
  return glm::angleAxis(-angle, glm::vec3(0, 1, 0));
}

}  // namespace umf
