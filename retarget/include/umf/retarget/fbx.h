// Binary FBX export of animated skeletons, written by the project itself:
// Assimp 5.2.5's own FBX exporter writes FBX 7500, which Blender 3.4 rejects,
// and Blender does not read ASCII FBX at all.
//
// Basic usage:
//   std::vector<RigAnimation> agents = {smpl_rig_animation(motion_a, "agent_1"),
//                                       smpl_rig_animation(motion_b, "agent_2")};
//   write_fbx("scene.fbx", agents);                       // Y up, metres
//   write_fbx("scene_zup.fbx", agents, {FbxUpAxis::kZ});  // Z up (Blender, Unreal)
//
// The file: binary FBX 7.4 (version 7400), one armature per agent (a Null
// model named after the agent, its bones LimbNode models), one animation take
// holding every agent, a key per frame (linear), Euler rotations in degrees
// (order XYZ, or per bone another order where XYZ would near gimbal lock).
// Errors: invalid animations throw DataError naming the path; so does a
// folder that is missing or not writable, and then nothing is left behind.
#pragma once

#include <string>
#include <vector>

#include "umf/retarget/rig.h"

namespace umf {

enum class FbxUpAxis {
  kY,  // FBX's usual convention (Maya, Unity, MotionBuilder)
  kZ,  // the world turned +90 degrees about X: Y-up (x, y, z) is stored as (x, -z, y)
};

enum class FbxUnits {
  // Values in metres, UnitScaleFactor 100: readers that honour the unit
  // (Blender, Unity, the FBX SDK) get metres and an armature at scale 1.
  kMetres,
  // Values in centimetres, UnitScaleFactor 1: for readers that ignore the
  // unit and assume FBX's customary centimetres (Assimp by default).
  kCentimetres,
};

struct FbxWriteOptions {
  FbxUpAxis up_axis = FbxUpAxis::kY;
  FbxUnits units = FbxUnits::kMetres;
  // Bones are named "<agent name>:<bone name>" (an FBX namespace) so names
  // stay unique across agents: Assimp and most engines bind animation curves
  // by node name. With false, bones keep the rig's plain names.
  bool namespace_bones = true;
  // Name of the animation take; empty: the agent's name for a single agent,
  // "Take 001" for several.
  std::string take_name;
};

// Writes every agent into one binary FBX, atomically. Agents must be
// non-empty, valid (validate_animation) and share one fps; names must be
// distinct and non-empty. Throws DataError(path, problem).
void write_fbx(const std::string& path, const std::vector<RigAnimation>& agents, const FbxWriteOptions& options = {});

}  // namespace umf
