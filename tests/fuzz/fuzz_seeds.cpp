// Writes one small valid input per fuzz target into DIR/<target>/, so that
// every run starts from files the readers accept (the seeds are made by the
// project's own writers, not committed as binaries).
//
//   fuzz_seeds DIR
#include <filesystem>
#include <fstream>
#include <iostream>

#include "umf/core/npy.h"
#include "umf/core/tensor_file.h"
#include "umf/retarget/bvh.h"
#include "umf/retarget/kinematics.h"
#include "umf/retarget/rig.h"
#include "umf/retarget/rig_io.h"
#include "umf/retarget/scene.h"
#include "umf/retarget/skeleton.h"

namespace fs = std::filesystem;
using namespace umf;

namespace {
RotationMotion standing(int frames) {
  RotationMotion m;
  m.fps = 30.0f;
  m.skeleton = smpl_reference_skeleton();
  for (int t = 0; t < frames; ++t) {
    m.root_positions.push_back({0.0f, 0.95f, 0.02f * t});
    JointRotations r;
    r.fill(glm::quat(1, 0, 0, 0));
    r[kLeftKnee] = glm::angleAxis(0.05f * t, glm::vec3(1, 0, 0));
    m.rotations.push_back(r);
  }
  return m;
}
}  // namespace

int main(int argc, char** argv) {
  if (argc != 2) {
    std::cerr << "usage: fuzz_seeds DIR\n";
    return 2;
  }
  const fs::path dir(argv[1]);
  for (const char* t : {"tensor_file", "npy", "bvh", "scene_json", "rig_json"}) fs::create_directories(dir / t);

  std::vector<float> w = {1.0f, 2.0f, 3.0f, 4.0f};
  std::vector<int64_t> ids = {7, 8};
  write_tensor_file((dir / "tensor_file" / "seed.umf").string(), "umf-model", 3, {{"config", {{"fps", 20}}}},
                    {{"a.weight", TensorDtype::kFloat32, {2, 2}, w.data(), 16},
                     {"b.ids", TensorDtype::kInt64, {2}, ids.data(), 16}});

  const RotationMotion motion = standing(6);
  const JointMotion joints = forward_kinematics(motion);
  FloatArray npy;
  npy.shape = {joints.num_frames(), kNumJoints, 3};
  for (const auto& f : joints.frames)
    for (const auto& p : f) npy.data.insert(npy.data.end(), {p.x, p.y, p.z});
  write_npy((dir / "npy" / "seed.npy").string(), npy);

  write_bvh((dir / "bvh" / "seed.bvh").string(), motion);

  Scene scene;
  scene.fps = 30.0f;
  AgentMotion agent;
  agent.name = "agent_1";
  agent.joints = joints;
  scene.agents = {agent};
  std::ofstream(dir / "scene_json" / "seed.json") << scene_to_json(scene);

  std::ofstream(dir / "rig_json" / "seed.json") << rig_to_json(smpl_rig(smpl_reference_skeleton())).dump(1);
  std::cout << "seeds in " << dir.string() << "\n";
  return 0;
}
