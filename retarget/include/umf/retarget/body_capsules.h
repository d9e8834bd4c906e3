// The body as capsules, one per bone (the segment from a joint's parent to
// the joint, the pelvis a sphere), with fixed radii: torso bones thick, limbs
// thin. Used to measure penetration between people (physics checks, the
// evaluation) and to keep generated people apart.
#pragma once

#include <glm/vec3.hpp>

#include "umf/retarget/kinematics.h"

namespace umf {

// Capsule radius of the bone ending at joint j (metres).
float bone_radius(int joint);

// Closest points of segments p0-p1 and q0-q1: on_p on the first, on_q on the second.
struct SegmentClosest {
  glm::vec3 on_p, on_q;
  float distance = 0.0f;
};
SegmentClosest closest_points(const glm::vec3& p0, const glm::vec3& p1, const glm::vec3& q0, const glm::vec3& q1);

// Deepest overlap between the capsule bodies of two poses (0 when apart).
double capsule_overlap(const JointPositions& a, const JointPositions& b);

}  // namespace umf
