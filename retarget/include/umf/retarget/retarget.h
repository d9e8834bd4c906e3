// Retargeting SMPL-22 motion onto any character rig.
//
//   Rig rig = read_rig("character.fbx");
//   BoneMap map = detect_bone_map(rig, nullptr, "character.fbx");
//   RetargetOptions options;
//   options.name = "agent_1";
//   RetargetReport report;
//   RigAnimation a = retarget(motion, rig, map, options, &report);
//
// Method: the source's world rotation of joint j relative to its rest (SMPL's
// rest is the T-pose with identity rotations, so this is simply j's global
// rotation G_j) is applied to the target bone's rest world orientation after
// first turning the target's rest onto the source's: the whole body by the
// rotation between the two pelvis frames (hip line, pelvis-to-chest), then
// each bone by the swing that lays its rest direction (origin to the origin
// of the bone mapped to the next joint) onto the source bone's rest direction
// (skeleton offset). So A-pose against T-pose, bone rolls and other axis
// conventions cancel: target_world(b, t) = G_j(t) * A_j * target_rest_world(b),
// and every mapped limb points where the source limb points. Joints without a
// direction (hands, head, toes, coincident origins) take their parent joint's
// A_j. Unmapped bones keep their rest rotation relative to their parent, so
// unmapped bones between two mapped ones (extra spine or twist bones) ride
// rigidly with the upper one and the limb direction is still exact. World
// rotations become local ones through the parents' posed world rotations.
//
// Root: the pelvis bone is placed at the source pelvis position scaled by
// target hip height / source hip height (each with the legs straightened:
// pelvis above the hip joints + thigh + shin + ankle above the lowest foot
// joint, so CMU's splayed rest legs count in full), around the target's rest
// pelvis position, with the lowest foot joints kept at their rest height above
// the floor. The floor
// of the target is y = 0 when its rest feet are near 0 (within 10% of the hip
// height), else the lowest rest point of its feet, which is moved to y = 0.
// The translation goes on bone 0, whatever sits between it and the pelvis.
#pragma once

#include <string>
#include <vector>

#include "umf/retarget/bone_map.h"
#include "umf/retarget/kinematics.h"
#include "umf/retarget/rig.h"

namespace umf {

struct RetargetOptions {
  bool in_place = false;           // keep the pelvis over its rest position (no horizontal root motion)
  bool scale_root_motion = true;   // scale horizontal root motion by the hip-height ratio
  std::string name = "agent";      // RigAnimation::name
};

// What retarget decided and measured, for logs and tests.
struct RetargetReport {
  float root_scale = 1.0f;            // target hip height / source hip height
  float source_hip_height = 0.0f;     // metres, legs straightened
  float target_hip_height = 0.0f;     // metres, legs straightened
  float floor_shift = 0.0f;           // metres added to the target's y so that its floor is y = 0
  float rest_foot_clearance = 0.0f;   // rest height of the target's lowest foot joint above its floor
  float lowest_foot_height = 0.0f;    // lowest mapped ankle/toe joint over the whole clip, metres
  int mapped_bones = 0;
  int unmapped_bones = 0;             // bones that stay at rest relative to their parent
};

// Throws InvalidArgument when the source motion is empty or inconsistent, the
// map names bones the rig lacks or one bone twice, or leaves the pelvis, a
// hip, knee or ankle unmapped; DataError from validate_rig for a broken rig.
RigAnimation retarget(const RotationMotion& source, const Rig& target, const BoneMap& map,
                      const RetargetOptions& options = {}, RetargetReport* report = nullptr);

}  // namespace umf
