// The per-person frame vectors: the 262-d InterHuman layout that UMF uses as
// its unified space, and the 263-d canonical HumanML3D layout its data files use.
#pragma once

#include <array>
#include <string>
#include <vector>

#include "umf/core/npy.h"
#include "umf/retarget/kinematics.h"

namespace umf {

// 262-d layout: [0:66] global joint positions, [66:132] their per-frame
// velocities, [132:258] local rotations of joints 1..21 in 6D form,
// [258:262] foot contacts (left ankle, left foot, right ankle, right foot).
constexpr int kFeatureDim = 262;
constexpr int kPositionsOffset = 0;
constexpr int kVelocitiesOffset = 66;
constexpr int kRotationsOffset = 132;
constexpr int kContactsOffset = 258;

// HumanML3D's 263-d canonical layout: root angular velocity (1), root linear
// velocity xz (2), root height (1), root-relative positions of joints 1..21 (63),
// rotations of joints 1..21 in 6D (126), local velocities (66), foot contacts (4).
constexpr int kHumanML3DFeatureDim = 263;

// InterHuman's rule: a foot joint is in contact when its squared per-frame
// velocity is below the threshold and its height is below the joint's limit.
struct FootContactRule {
  float velocity_squared = 0.001f;
  float ankle_height = 0.12f;
  float foot_height = 0.05f;
};

// Contacts for frames 0..T-2 (velocity from frame t to t+1):
// {left ankle, left foot, right ankle, right foot}, 1 for contact.
std::vector<std::array<float, 4>> foot_contacts(const JointMotion& motion, const FootContactRule& rule = {});

// T frames in, T-1 feature rows out (the last frame has no velocity), as
// InterHuman does. Positions keep the motion's world frame (non-canonical).
FloatArray features_from_rotations(const RotationMotion& motion, const FootContactRule& rule = {});
// Rotations solved from positions on the motion's own median skeleton.
FloatArray features_from_positions(const JointMotion& motion, const FootContactRule& rule = {});

// The joint positions stored in a feature matrix (T x 262).
JointMotion positions_from_features(const FloatArray& features, float fps);
// Local rotations stored in a feature matrix; the pelvis entry (not stored) is identity.
std::vector<JointRotations> rotations_from_features(const FloatArray& features);

// HumanML3D 263-d features of a canonical motion (T -> T-1 rows), from its
// positions (20 fps, floor at 0, first frame at the origin facing +Z).
FloatArray humanml3d_features(const JointMotion& motion);

// Makes a motion canonical the HumanML3D way: floor at y = 0, the first frame's
// pelvis above the origin, the first frame facing +Z.
JointMotion canonicalize(const JointMotion& motion);

// The root-relative view of 262-d rows that a model with
// UmfConfig::root_relative_positions learns in: the pelvis's horizontal
// position (x, z) is subtracted from joints 1..21's positions, and its
// horizontal velocity from theirs; the pelvis itself and every height stay as
// they are. Global positions spread over metres of travel, so per-dimension
// normalisation would leave a leg's swing around the pelvis (tens of
// centimetres) a small share of the variance; in this view it is most of it.
// Exactly invertible.
void to_root_relative(FloatArray& features);
void from_root_relative(FloatArray& features);

// Per-dimension mean and standard deviation of a set of feature matrices.
struct NormalizationStats {
  std::vector<float> mean;
  std::vector<float> std;

  bool empty() const { return mean.empty(); }
  void normalize(FloatArray& features) const;
  void denormalize(FloatArray& features) const;
  void save(const std::string& mean_path, const std::string& std_path) const;
  static NormalizationStats load(const std::string& mean_path, const std::string& std_path);
};
// std is floored at min_std so that constant dimensions do not blow up.
NormalizationStats compute_normalization(const std::vector<FloatArray>& features, float min_std = 1e-2f);

}  // namespace umf
