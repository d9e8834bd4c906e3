#include "umf/retarget/skeleton.h"

#include <glm/geometric.hpp>

namespace umf {

const std::array<std::string, kNumJoints>& smpl_joint_names() {
  static const std::array<std::string, kNumJoints> names = {
      "pelvis",     "left_hip",      "right_hip",      "spine1",     "left_knee",   "right_knee",
      "spine2",     "left_ankle",    "right_ankle",    "spine3",     "left_foot",   "right_foot",
      "neck",       "left_collar",   "right_collar",   "head",       "left_shoulder", "right_shoulder",
      "left_elbow", "right_elbow",   "left_wrist",     "right_wrist"};
  return names;
}

const std::array<int, kNumJoints>& smpl_parents() {
  static const std::array<int, kNumJoints> parents = {-1, 0, 0, 0, 1, 2, 3, 4, 5, 6, 7,
                                                      8,  9, 9, 9, 12, 13, 14, 16, 17, 18, 19};
  return parents;
}

const std::vector<std::vector<int>>& smpl_chains() {
  static const std::vector<std::vector<int>> chains = {
      {0, 2, 5, 8, 11}, {0, 1, 4, 7, 10}, {0, 3, 6, 9, 12, 15}, {9, 14, 17, 19, 21}, {9, 13, 16, 18, 20}};
  return chains;
}

const std::array<int, kNumJoints>& smpl_mirror_joints() {
  static const std::array<int, kNumJoints> mirror = {0,  2,  1,  3,  5,  4,  6,  8,  7,  9,  11,
                                                     10, 12, 14, 13, 15, 17, 16, 19, 18, 21, 20};
  return mirror;
}

float Skeleton::bone_length(int j) const { return j == 0 ? 0.0f : glm::length(offsets[j]); }

std::array<glm::vec3, kNumJoints> Skeleton::rest_positions() const {
  std::array<glm::vec3, kNumJoints> p{};
  const auto& parents = smpl_parents();
  for (int j = 0; j < kNumJoints; ++j) p[j] = parents[j] < 0 ? offsets[j] : p[parents[j]] + offsets[j];
  return p;
}

float Skeleton::rest_height() const {
  auto p = rest_positions();
  return p[kHead].y;
}

// Offsets of an SMPL-like neutral body, symmetrised so that mirroring maps the
// skeleton onto itself. Left side is +X.
Skeleton smpl_reference_skeleton() {
  Skeleton s;
  auto& o = s.offsets;
  o[kPelvis] = {0.0f, 0.0f, 0.0f};  // set below so the feet touch the ground
  o[kLeftHip] = {0.060f, -0.086f, -0.003f};
  o[kSpine1] = {0.0f, 0.124f, -0.038f};
  o[kLeftKnee] = {0.043f, -0.385f, 0.002f};
  o[kSpine2] = {0.0f, 0.138f, 0.028f};
  o[kLeftAnkle] = {-0.017f, -0.424f, -0.036f};
  o[kSpine3] = {0.0f, 0.056f, 0.002f};
  o[kLeftFoot] = {0.038f, -0.061f, 0.126f};
  o[kNeck] = {0.0f, 0.212f, -0.033f};
  o[kLeftCollar] = {0.078f, 0.113f, -0.021f};
  o[kHead] = {0.0f, 0.089f, 0.050f};
  o[kLeftShoulder] = {0.118f, 0.047f, -0.013f};
  o[kLeftElbow] = {0.258f, -0.013f, -0.027f};
  o[kLeftWrist] = {0.268f, 0.008f, -0.006f};
  const auto& mirror = smpl_mirror_joints();
  const auto& names = smpl_joint_names();
  for (int j = 0; j < kNumJoints; ++j)
    if (names[j].rfind("left_", 0) == 0) o[mirror[j]] = {-o[j].x, o[j].y, o[j].z};
  // Foot joint sits 2 cm above the ground in the rest pose.
  auto rest = s.rest_positions();
  o[kPelvis].y = 0.02f - rest[kLeftFoot].y;
  return s;
}

Skeleton make_skeleton(const BodyProportions& b) {
  Skeleton s = smpl_reference_skeleton();
  auto& o = s.offsets;
  for (int j : {kLeftKnee, kRightKnee, kLeftAnkle, kRightAnkle}) o[j] *= b.leg;
  for (int j : {kSpine1, kSpine2, kSpine3, kNeck, kHead}) o[j] *= b.torso;
  for (int j : {kLeftElbow, kRightElbow, kLeftWrist, kRightWrist}) o[j] *= b.arm;
  for (int j : {kLeftCollar, kRightCollar, kLeftShoulder, kRightShoulder}) o[j].x *= b.shoulder_width;
  for (int j : {kLeftHip, kRightHip}) o[j].x *= b.hip_width;
  for (int j = 1; j < kNumJoints; ++j) o[j] *= b.height;
  o[kPelvis] = {0.0f, 0.0f, 0.0f};
  auto rest = s.rest_positions();
  o[kPelvis].y = 0.02f * b.height - rest[kLeftFoot].y;
  return s;
}

}  // namespace umf
