// The SMPL 22-joint skeleton the whole project speaks: joint order, parents,
// kinematic chains, foot and facing joints, and a rest pose.
//
// Coordinates: Y up, metres, the body faces +Z in its rest pose, so the
// person's left is +X.
#pragma once

#include <array>
#include <string>
#include <vector>

#include <glm/vec3.hpp>

namespace umf {

constexpr int kNumJoints = 22;

enum Joint : int {
  kPelvis = 0, kLeftHip, kRightHip, kSpine1, kLeftKnee, kRightKnee, kSpine2,
  kLeftAnkle, kRightAnkle, kSpine3, kLeftFoot, kRightFoot, kNeck,
  kLeftCollar, kRightCollar, kHead, kLeftShoulder, kRightShoulder,
  kLeftElbow, kRightElbow, kLeftWrist, kRightWrist
};

// Joint names in SMPL order.
const std::array<std::string, kNumJoints>& smpl_joint_names();
// Parent of each joint, -1 for the pelvis.
const std::array<int, kNumJoints>& smpl_parents();
// HumanML3D kinematic chains: right leg, left leg, spine, right arm, left arm.
const std::vector<std::vector<int>>& smpl_chains();
// Index of the mirror-image joint (left <-> right, centre joints map to themselves).
const std::array<int, kNumJoints>& smpl_mirror_joints();

// Foot joints used for contacts: {ankle, foot} on each side.
constexpr std::array<int, 2> kLeftFootJoints = {kLeftAnkle, kLeftFoot};
constexpr std::array<int, 2> kRightFootJoints = {kRightAnkle, kRightFoot};
// Facing is taken from r_hip, l_hip, r_shoulder, l_shoulder.
constexpr std::array<int, 4> kFacingJoints = {kRightHip, kLeftHip, kRightShoulder, kLeftShoulder};

// A skeleton: rest offsets of every joint from its parent (the pelvis entry is
// its rest position above the ground). Joint order and parents are SMPL's.
struct Skeleton {
  std::array<glm::vec3, kNumJoints> offsets{};

  // Length of the bone ending at joint j (0 for the pelvis).
  float bone_length(int j) const;
  // Rest-pose global joint positions.
  std::array<glm::vec3, kNumJoints> rest_positions() const;
  // Pelvis-to-ground height and head-joint height in the rest pose.
  float rest_height() const;
};

// Body proportions for varying a skeleton; 1 means the reference body.
struct BodyProportions {
  float height = 1.0f;     // uniform scale
  float leg = 1.0f;        // thigh and shin
  float torso = 1.0f;      // spine and neck
  float arm = 1.0f;        // upper and lower arm
  float shoulder_width = 1.0f;
  float hip_width = 1.0f;
};

// The reference SMPL-like body (about 1.70 m tall, T-pose, left/right symmetric).
Skeleton smpl_reference_skeleton();
// The reference body changed by the given proportions; stays symmetric and
// keeps the feet on the ground in the rest pose.
Skeleton make_skeleton(const BodyProportions& proportions);

}  // namespace umf
