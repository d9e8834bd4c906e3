// glTF 2.0 export of animated skeletons: `.gltf` (JSON with the binary buffer
// embedded as a base64 data URI) or `.glb` (the binary container).
//
// Basic usage:
//   write_gltf("scene.glb", {smpl_rig_animation(motion_a, "agent_1"),
//                            smpl_rig_animation(motion_b, "agent_2")});
//
// The file: glTF's own conventions (metres, Y up, right-handed). Per agent a
// node named after the agent holds the bone nodes (rest translation and
// rotation), named "<agent name>:<bone name>" so names are unique across
// agents, and a skin lists the bones with their inverse bind matrices (the
// inverse rest world transforms). No mesh is written: Blender's importer
// builds an armature from the skin alone. One animation holds every agent
// (named after the agent for a single agent, "Take 001" for several):
// translation of the root bone and rotation of every bone, a key per frame,
// LINEAR, times in seconds.
// Errors: an extension other than .gltf/.glb throws InvalidArgument; invalid
// animations, or a folder that is missing or not writable, throw DataError
// naming the path, and nothing is left behind.
#pragma once

#include <string>
#include <vector>

#include "umf/retarget/rig.h"

namespace umf {

// Writes every agent into one glTF file, atomically; the format follows the
// extension (.gltf or .glb, any case). Agents must be non-empty, valid
// (validate_animation) and share one fps; names must be distinct and non-empty.
void write_gltf(const std::string& path, const std::vector<RigAnimation>& agents);

}  // namespace umf
