// Forward kinematics, the 6D rotation form, and rotations solved from joint
// positions on the SMPL-22 skeleton.
#pragma once

#include <array>
#include <vector>

#include <glm/gtc/quaternion.hpp>
#include <glm/vec3.hpp>

#include "umf/retarget/skeleton.h"

namespace umf {

using JointPositions = std::array<glm::vec3, kNumJoints>;
// Local rotations; entry 0 is the pelvis's global orientation, entry j > 0
// rotates joint j's children relative to joint j's parent frame.
using JointRotations = std::array<glm::quat, kNumJoints>;

// Joint positions over time (what generators and mocap deliver).
struct JointMotion {
  float fps = 30.0f;
  std::vector<JointPositions> frames;
  int num_frames() const { return static_cast<int>(frames.size()); }
};

// Joint rotations over time on a given skeleton (what rigs need).
struct RotationMotion {
  float fps = 30.0f;
  Skeleton skeleton;
  std::vector<glm::vec3> root_positions;
  std::vector<JointRotations> rotations;
  int num_frames() const { return static_cast<int>(rotations.size()); }
};

JointPositions forward_kinematics(const Skeleton& skeleton, const glm::vec3& root, const JointRotations& local);
JointMotion forward_kinematics(const RotationMotion& motion);
// Global orientation of every joint's frame.
std::array<glm::quat, kNumJoints> global_rotations(const JointRotations& local);

// 6D rotation form: the first two columns of the rotation matrix
// (x0, y0, z0, x1, y1, z1), as HumanML3D and InterHuman store it.
std::array<float, 6> rotation_to_6d(const glm::quat& q);
// Gram-Schmidt back to a rotation; any non-degenerate 6 numbers give a rotation.
glm::quat rotation_from_6d(const float* six);

// Skeleton whose bone lengths are the median lengths seen in the motion and
// whose directions are the reference body's; feet on the ground at rest.
Skeleton estimate_skeleton(const JointMotion& motion);

// Local rotations that reproduce the joints on the skeleton: the pelvis from
// hips and spine, each bone's swing from its rest direction, the hip and
// shoulder twist from the knee and elbow bend, quaternion hemispheres kept
// continuous over time. Leaf rotations (head, feet, wrists) stay identity.
RotationMotion rotations_from_positions(const JointMotion& motion, const Skeleton& skeleton);
JointRotations rotations_from_positions(const JointPositions& joints, const Skeleton& skeleton);

// Rotation about +Y turning the body's facing (from kFacingJoints) onto +Z.
glm::quat facing_to_z(const JointPositions& joints);
// Unit horizontal facing direction of a pose.
glm::vec3 facing_direction(const JointPositions& joints);

}  // namespace umf
