// Writes the files the Blender export test opens: four agents (CMU 01_01
// windows on SMPL-22 rigs of two sizes, one on a rig whose bone frames are
// turned arbitrarily, one turning on the spot) as scene.fbx (Y up, metres),
// scene_zup.fbx (Z up), scene_cm.fbx (centimetres), scene.glb, scene.gltf,
// and expected.json: every bone's world position per frame from the rig's
// own forward kinematics (metres, Y up).
//
//   export_fixture FOLDER
#include <cstdio>
#include <cmath>
#include <filesystem>
#include <random>

#include <nlohmann/json.hpp>

#include "umf/atomic_file.h"
#include "umf/error.h"
#include "umf/retarget/bvh.h"
#include "umf/retarget/fbx.h"
#include "umf/retarget/gltf.h"

using namespace umf;

namespace {

// CMU 01_01 (120 fps) mapped to SMPL-22, a window at 30 fps, moved by `offset`,
// solved to rotations on `skeleton` (estimated from the window when null).
RigAnimation cmu_agent(const JointMotion& full, const std::string& name, int first, int count,
                       const glm::vec3& offset, const Skeleton* skeleton) {
  const int step = std::max(1, static_cast<int>(std::lround(full.fps / 30.0f)));
  JointMotion m;
  m.fps = full.fps / step;
  for (int i = 0; i < count; ++i) {
    m.frames.push_back(full.frames.at(first + i * step));
    for (auto& p : m.frames.back()) p += offset;
  }
  RotationMotion r = rotations_from_positions(m, skeleton ? *skeleton : estimate_skeleton(m));
  return smpl_rig_animation(r, name);
}

// Turns every bone frame by a random rotation F_b without moving any bone
// origin: rest translations become F_parent^-1 t, rotations F_parent^-1 q F_b.
RigAnimation with_turned_bone_frames(RigAnimation a, unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<float> n;
  std::vector<glm::quat> turn(a.rig.bone_count());
  for (auto& f : turn) f = glm::normalize(glm::quat(n(rng), n(rng), n(rng), n(rng)));
  for (int b = 0; b < a.rig.bone_count(); ++b) {
    const int p = a.rig.parents[b];
    const glm::quat parent_inverse = p < 0 ? glm::quat(1, 0, 0, 0) : glm::inverse(turn[p]);
    if (b > 0) a.rig.rest_translations[b] = parent_inverse * a.rig.rest_translations[b];
    a.rig.rest_rotations[b] = parent_inverse * a.rig.rest_rotations[b] * turn[b];
    for (auto& frame : a.rotations) frame[b] = parent_inverse * frame[b] * turn[b];
  }
  return a;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: export_fixture FOLDER\n");
    return 2;
  }
  try {
    const std::string folder = argv[1];
    std::filesystem::create_directories(folder);
    const JointMotion full = map_to_smpl22(read_bvh("/usr/share/assimp/models/BVH/01_01.bvh"));
    const Skeleton small = make_skeleton({0.9f, 1.0f, 1.0f, 1.0f, 1.0f, 1.0f});
    std::vector<RigAnimation> agents = {
        cmu_agent(full, "agent_1", 0, 90, glm::vec3(0.0f), nullptr),
        cmu_agent(full, "agent_2", 1200, 90, glm::vec3(1.5f, 0.0f, -0.5f), &small),
        with_turned_bone_frames(cmu_agent(full, "agent_3", 600, 90, glm::vec3(-1.5f, 0.0f, 0.5f), nullptr), 7),
        cmu_agent(full, "agent_4", 300, 90, glm::vec3(0.0f, 0.0f, 2.0f), nullptr)};
    // agent_4 also turns on the spot, 8 degrees a frame: its root faces
    // sideways, which needs a rotation order other than XYZ in FBX.
    for (int f = 0; f < agents[3].num_frames(); ++f)
      agents[3].rotations[f][0] = glm::angleAxis(glm::radians(8.0f * f), glm::vec3(0, 1, 0)) * agents[3].rotations[f][0];

    write_fbx(folder + "/scene.fbx", agents);
    FbxWriteOptions zup;
    zup.up_axis = FbxUpAxis::kZ;
    write_fbx(folder + "/scene_zup.fbx", agents, zup);
    FbxWriteOptions cm;
    cm.units = FbxUnits::kCentimetres;
    write_fbx(folder + "/scene_cm.fbx", agents, cm);
    write_gltf(folder + "/scene.glb", agents);
    write_gltf(folder + "/scene.gltf", agents);

    nlohmann::json expected = {{"fps", agents[0].fps}, {"agents", nlohmann::json::array()}};
    for (const auto& a : agents) {
      nlohmann::json bones = nlohmann::json::array(), positions = nlohmann::json::array();
      for (const auto& name : a.rig.bone_names) bones.push_back(a.name + ":" + name);
      for (const auto& frame : animation_world_positions(a)) {
        nlohmann::json row = nlohmann::json::array();
        for (const auto& p : frame) row.push_back({p.x, p.y, p.z});
        positions.push_back(std::move(row));
      }
      expected["agents"].push_back({{"name", a.name}, {"bones", bones}, {"positions", positions}});
    }
    write_file_atomic(folder + "/expected.json", expected.dump());
    std::printf("wrote %zu agents x %d frames to %s\n", agents.size(), agents[0].num_frames(), folder.c_str());
  } catch (const std::exception& e) {
    std::fprintf(stderr, "export_fixture: %s\n", e.what());
    return 1;
  }
  return 0;
}
