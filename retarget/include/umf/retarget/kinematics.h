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

// Local rotations that reproduce the joints on the skeleton: the pelvis and
// chest fitted to their child joints, each bone aimed at its child, the hip
// and shoulder twist from the knee and elbow bend, the spine twist spread
// evenly from pelvis to chest, feet without roll, quaternion hemispheres kept
// continuous over time. Leaf rotations (head, feet, wrists) stay identity.
// The same as solve_rotations without hints and without smoothing, except
// that nothing is validated.
RotationMotion rotations_from_positions(const JointMotion& motion, const Skeleton& skeleton);
JointRotations rotations_from_positions(const JointPositions& joints, const Skeleton& skeleton);

struct SolveOptions {
  // Empty, or one set of local rotations per frame (e.g. the model's predicted
  // 6D rotations). They fix what positions leave open: the twist of bones whose
  // child positions do not determine it and the leaf joints (head, wrists,
  // feet). Positions win wherever they determine a rotation; the pelvis entry
  // is ignored.
  std::vector<JointRotations> hints;
  // Standard deviation in frames of the zero-phase Gaussian filter applied to
  // the rotations and the root after the hemispheres are aligned; 0 disables
  // it. Light by default: removes frame-to-frame jitter without lag.
  float smoothing = 0.5f;
  // Without hints, turn each ankle about its foot bone so that the foot's
  // left-right axis stays level (feet do not roll).
  bool level_feet = true;
  // Put the ankles and wrists where the joints do, by two-bone IK of each leg
  // and arm, instead of only aiming every bone at its child. With bones that
  // stretch from frame to frame (a model's joints), aiming alone moves the end
  // of a limb by the length errors above it: a kick's foot lands lower, a hand
  // held out falls short. Ends beyond the limb's reach are approached softly.
  bool reach_limb_ends = false;
};

// The full-motion solver: per-frame rotations as rotations_from_positions
// (with hints where given), continuous hemispheres, then the light smoothing.
// The result is a RotationMotion on `skeleton`, so its FK keeps the rest bone
// lengths exactly; that FK is the solved motion. Throws DataError for
// non-finite joints or hints and InvalidArgument for hints of the wrong
// length, a negative smoothing or a degenerate skeleton.
RotationMotion solve_rotations(const JointMotion& joints, const Skeleton& skeleton, const SolveOptions& options = {});

// Shortest rotation turning direction `from` onto direction `to`.
glm::quat shortest_rotation(const glm::vec3& from, const glm::vec3& to);
// Rotation taking rest_a onto obs_a and the part of rest_b perpendicular to
// rest_a onto the part of obs_b perpendicular to obs_a.
glm::quat rotation_between_frames(const glm::vec3& rest_a, const glm::vec3& rest_b, const glm::vec3& obs_a,
                                  const glm::vec3& obs_b);
// Normal of the knee (limb_root = a hip) or elbow (a shoulder) bend plane,
// cross(upper bone, lower bone), in the limb root's rest frame.
glm::vec3 limb_bend_normal(const Skeleton& skeleton, int limb_root);

// Analytic two-bone IK (hip-knee-ankle, shoulder-elbow-wrist): new global
// rotations of the limb root and its middle joint that put the end joint
// `reach` metres from the root along the unit direction `dir`, the middle
// joint bent so that cross(upper, lower) points along `normal`. `upper` is the
// current root-to-middle bone, `mid_local` the middle joint's local rotation,
// kept before the lower bone is aimed. reach is clamped into what the limb spans.
struct LimbAim {
  glm::quat root_global, mid_global;
};
LimbAim aim_two_bone_limb(const Skeleton& skeleton, int limb_root, const glm::vec3& upper,
                          const glm::quat& root_global, const glm::quat& mid_local, const glm::vec3& dir,
                          float reach, const glm::vec3& normal);

// Rotation about +Y turning the body's facing (from kFacingJoints) onto +Z.
glm::quat facing_to_z(const JointPositions& joints);
// Unit horizontal facing direction of a pose.
glm::vec3 facing_direction(const JointPositions& joints);

}  // namespace umf
