// Operations on motions that every data source needs: resampling between
// frame rates, left/right mirroring (with the caption words that go with it),
// and rigid transforms of whole motions.
#pragma once

#include <string>

#include <glm/gtc/quaternion.hpp>

#include "umf/core/npy.h"
#include "umf/retarget/kinematics.h"

namespace umf {

// Linear interpolation of positions to a new frame rate; the duration is kept
// (the last output frame is at or before the last input time).
JointMotion resample(const JointMotion& motion, float target_fps);
// Resampling that keeps bone lengths: rotations are solved on the motion's
// median skeleton, interpolated by slerp, and posed again. Linear
// interpolation of positions shortens bones while limbs rotate fast.
JointMotion resample_keeping_bones(const JointMotion& motion, float target_fps);
// Positions interpolated linearly, rotations by slerp.
RotationMotion resample(const RotationMotion& motion, float target_fps);

// Reflection across the body's sagittal plane (x -> -x) with left and right
// joints swapped. Mirroring twice gives back the input.
JointMotion mirror(const JointMotion& motion);
// Needs a left/right symmetric skeleton for FK(mirror(m)) == mirror(FK(m)).
RotationMotion mirror(const RotationMotion& motion);
// The same reflection applied to 262-d feature rows.
FloatArray mirror_features(const FloatArray& features);
// Swaps left/right (and clockwise/counterclockwise) words in a caption,
// keeping case and punctuation: "waves the left hand" -> "waves the right hand".
std::string mirror_caption(const std::string& caption);

// Applies p -> rotation * p + translation to every joint of every frame.
JointMotion transform(const JointMotion& motion, const glm::quat& rotation, const glm::vec3& translation);

}  // namespace umf
