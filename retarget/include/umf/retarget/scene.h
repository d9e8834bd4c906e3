// The Scene: the one type that crosses every boundary (generator, solver,
// exporters, Python, Blender). N agents, each a sequence of SMPL-22 joint
// positions in one shared world frame (Y up, metres), at one frame rate.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "umf/retarget/kinematics.h"

namespace umf {

struct AgentMotion {
  std::string name;
  JointMotion joints;                          // T frames, world positions
  std::vector<std::array<float, 4>> contacts;  // T rows {l_ankle, l_foot, r_ankle, r_foot}, or empty
  std::vector<JointRotations> rotations;       // T local rotations predicted with the joints, or empty
};

struct Scene {
  float fps = 30.0f;
  std::vector<AgentMotion> agents;
  // Provenance, carried into every written file.
  std::string prompt;
  uint64_t seed = 0;
  std::string model;
  std::vector<std::string> unknown_words;

  int num_frames() const { return agents.empty() ? 0 : agents[0].joints.num_frames(); }
};

// Checks shapes and values: every agent has the same frame count > 0, finite
// numbers, contacts and rotations empty or one per frame. Throws DataError
// naming `where` and the problem.
void validate_scene(const Scene& scene, const std::string& where);

// JSON form: {"format": "umf-scene", "version": 1, "fps", "joint_names" (22),
// "parents", "up": "Y", "units": "m", "prompt", "seed", "model",
// "unknown_words", "agents": [{"name", "positions": T x 22 x 3,
// "foot_contacts": T x 4 (optional), "rotations_6d": T x 22 x 6 (optional)}]}.
// Deterministic: the same scene always gives the same bytes.
std::string scene_to_json(const Scene& scene);
Scene scene_from_json(const std::string& text, const std::string& where);

// Atomic write (temporary file, then rename) and read with errors naming the file.
void write_scene_json(const std::string& path, const Scene& scene);
Scene read_scene_json(const std::string& path);

}  // namespace umf
