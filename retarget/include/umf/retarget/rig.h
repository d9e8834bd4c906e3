// A character rig of any shape (names, parents, rest transforms) and a motion
// on it: what retargeting produces and what the BVH, FBX and glTF writers and
// the Blender add-on consume.
//
// Conventions: metres, Y up, right-handed. A bone's pose in its parent's frame
// is translate(translation) * rotate(rotation). `rotation` is the whole local
// rotation, rest orientation included (as FBX's Lcl Rotation and glTF's node
// rotation are): at rest it equals rest_rotations[b]. Only bone 0 (the root)
// moves its translation; every other bone keeps its rest translation.
#pragma once

#include <string>
#include <vector>

#include <glm/gtc/quaternion.hpp>
#include <glm/mat4x4.hpp>
#include <glm/vec3.hpp>

#include "umf/retarget/kinematics.h"

namespace umf {

struct Rig {
  std::vector<std::string> bone_names;
  std::vector<int> parents;                  // -1 for bone 0; otherwise parents[b] < b
  std::vector<glm::vec3> rest_translations;  // in the parent's frame (bone 0: in the world)
  std::vector<glm::quat> rest_rotations;     // in the parent's frame

  int bone_count() const { return static_cast<int>(bone_names.size()); }
  // Index of the bone with this exact name, -1 when there is none.
  int find(const std::string& name) const;
};

// Throws DataError(source, problem) for an empty rig, arrays of different
// sizes, duplicate or empty names, a parent that is not an earlier bone (which
// also rules out cycles), more than one root, or non-finite rest values.
void validate_rig(const Rig& rig, const std::string& source);

// World transforms of every bone for one pose (rotations per bone, root
// translation of bone 0).
std::vector<glm::mat4> rig_world_transforms(const Rig& rig, const glm::vec3& root_translation,
                                            const std::vector<glm::quat>& rotations);
// World transforms of the rest pose.
std::vector<glm::mat4> rig_rest_world_transforms(const Rig& rig);

// One person's motion on a rig.
struct RigAnimation {
  std::string name;                                 // e.g. "agent_1"; names the armature on export
  float fps = 30.0f;
  Rig rig;
  std::vector<glm::vec3> root_translations;         // per frame
  std::vector<std::vector<glm::quat>> rotations;    // per frame, per bone (local, rest included)

  int num_frames() const { return static_cast<int>(rotations.size()); }
};

// Throws DataError(source, problem) when frame arrays disagree with the rig or
// each other, fps is not positive, or a value is not finite.
void validate_animation(const RigAnimation& animation, const std::string& source);

// validate_animation for every agent of one file, plus: at least one agent,
// distinct non-empty names (they name the armatures) and one shared fps.
void validate_animations(const std::vector<RigAnimation>& agents, const std::string& source);

// World position of every bone's origin at every frame: [frame][bone].
std::vector<std::vector<glm::vec3>> animation_world_positions(const RigAnimation& animation);

// The SMPL-22 skeleton as a rig: SMPL joint names, identity rest rotations.
Rig smpl_rig(const Skeleton& skeleton);
// A rotation motion on the SMPL-22 skeleton as a rig animation.
RigAnimation smpl_rig_animation(const RotationMotion& motion, const std::string& name);

}  // namespace umf
