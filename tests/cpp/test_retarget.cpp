// Rigs, bone maps and retargeting on real skeletons: the CMU BVH clips of
// Debian's assimp-testmodels read as rigs, a Mixamo-named A-pose rig with
// arbitrary bone rolls built here (and written as BVH), Blender's human
// metarig (JSON and FBX exported by tests/blender/export_metarig.py; the
// Metarig tests skip unless UMF_METARIG_DIR names that script's output), the
// SMPL rig itself, and the errors bad inputs give.
//
// The motion is CMU 01_01 (read_bvh -> map_to_smpl22 -> estimate_skeleton ->
// rotations_from_positions), every 4th frame.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <functional>
#include <random>

#include <unistd.h>

#include <gtest/gtest.h>
#include <glm/geometric.hpp>
#include <glm/gtx/quaternion.hpp>

#include "test_util.h"
#include "umf/error.h"
#include "umf/retarget/bone_map.h"
#include "umf/retarget/bvh.h"
#include "umf/retarget/retarget.h"
#include "umf/retarget/rig.h"
#include "umf/retarget/rig_io.h"

using namespace umf;
namespace fs = std::filesystem;

namespace {

const std::string kBvhDir = "/usr/share/assimp/models/BVH/";

fs::path temp_dir() { return umf::test::scratch_dir("retarget"); }

std::string write_text(const std::string& name, const std::string& text) {
  return umf::test::write_scratch_text("retarget", name, text);
}

bool have_cmu() { return fs::exists(kBvhDir + "01_01.bvh"); }

// CMU 01_01 as a rotation motion at 30 fps.
const RotationMotion& cmu_motion() {
  static const RotationMotion motion = [] {
    JointMotion all = map_to_smpl22(read_bvh(kBvhDir + "01_01.bvh"));
    JointMotion m;
    m.fps = all.fps / 4.0f;
    for (int t = 0; t < all.num_frames(); t += 4) m.frames.push_back(all.frames[t]);
    return rotations_from_positions(m, estimate_skeleton(m));
  }();
  return motion;
}

float angle_degrees(const glm::vec3& a, const glm::vec3& b) {
  float c = glm::dot(glm::normalize(a), glm::normalize(b));
  return glm::degrees(std::acos(std::clamp(c, -1.0f, 1.0f)));
}

// Worst angle between the source limb direction and the retargeted bone's,
// over all frames, for every limb whose two ends are mapped and apart.
struct LimbCheck {
  float worst = 0.0f;
  int limbs = 0;
  std::string worst_limb;
};

LimbCheck limb_directions(const RotationMotion& source, const RigAnimation& anim, const BoneMap& map) {
  static const std::vector<std::pair<int, int>> limbs = {
      {kLeftHip, kLeftKnee},         {kRightHip, kRightKnee},       {kLeftKnee, kLeftAnkle},
      {kRightKnee, kRightAnkle},     {kLeftShoulder, kLeftElbow},   {kRightShoulder, kRightElbow},
      {kLeftElbow, kLeftWrist},      {kRightElbow, kRightWrist},    {kSpine1, kSpine2},
      {kSpine2, kSpine3},            {kNeck, kHead}};
  const JointMotion fk = forward_kinematics(source);
  const auto world = animation_world_positions(anim);
  const auto rest = rig_rest_world_transforms(anim.rig);
  LimbCheck check;
  for (auto [a, b] : limbs) {
    const int ba = find_bone(anim.rig, map.bones[a]), bb = find_bone(anim.rig, map.bones[b]);
    if (!map.mapped(a) || !map.mapped(b) || ba < 0 || bb < 0) continue;
    if (glm::length(glm::vec3(rest[bb][3]) - glm::vec3(rest[ba][3])) < 0.01f) continue;
    ++check.limbs;
    for (int t = 0; t < anim.num_frames(); ++t) {
      float angle = angle_degrees(fk.frames[t][b] - fk.frames[t][a], world[t][bb] - world[t][ba]);
      if (angle > check.worst) check.worst = angle, check.worst_limb = smpl_joint_names()[a];
    }
  }
  return check;
}

// Foot heights in stance frames (the source's lowest foot joint within 3 cm of its clip minimum).
struct FootCheck {
  float stance_min = 1e9f, stance_max = -1e9f, stance_median = 0.0f;
  float source_min = 1e9f, source_max = -1e9f;  // the source's lowest foot joint in the same frames
  int stance_frames = 0;
};

FootCheck foot_heights(const RotationMotion& source, const RigAnimation& anim, const BoneMap& map) {
  const JointMotion fk = forward_kinematics(source);
  const auto world = animation_world_positions(anim);
  std::vector<float> low(fk.frames.size());
  for (size_t t = 0; t < low.size(); ++t) {
    const auto& p = fk.frames[t];
    low[t] = std::min({p[kLeftAnkle].y, p[kRightAnkle].y, p[kLeftFoot].y, p[kRightFoot].y});
  }
  const float floor = *std::min_element(low.begin(), low.end());
  std::vector<int> feet;
  for (int j : {kLeftAnkle, kRightAnkle, kLeftFoot, kRightFoot})
    if (map.mapped(j)) feet.push_back(find_bone(anim.rig, map.bones[j]));
  FootCheck check;
  std::vector<float> heights;
  for (size_t t = 0; t < low.size(); ++t) {
    if (low[t] > floor + 0.03f) continue;
    float h = 1e9f;
    for (int b : feet) h = std::min(h, world[t][b].y);
    heights.push_back(h);
    check.stance_min = std::min(check.stance_min, h);
    check.stance_max = std::max(check.stance_max, h);
    check.source_min = std::min(check.source_min, low[t]);
    check.source_max = std::max(check.source_max, low[t]);
  }
  check.stance_frames = static_cast<int>(heights.size());
  if (!heights.empty()) {
    std::nth_element(heights.begin(), heights.begin() + heights.size() / 2, heights.end());
    check.stance_median = heights[heights.size() / 2];
  }
  return check;
}

// Unmapped bones keep their rest rotation relative to the parent at every frame.
float worst_unmapped_drift(const RigAnimation& anim, const BoneMap& map) {
  std::vector<char> mapped(anim.rig.bone_count(), 0);
  for (const auto& name : map.bones)
    if (!name.empty()) mapped[find_bone(anim.rig, name)] = 1;
  float worst = 0.0f;
  for (int t = 0; t < anim.num_frames(); ++t)
    for (int b = 0; b < anim.rig.bone_count(); ++b)
      if (!mapped[b]) worst = std::max(worst, std::abs(std::abs(glm::dot(anim.rotations[t][b], anim.rig.rest_rotations[b])) - 1.0f));
  return worst;
}

// A rig from world positions and world orientations (parents before children).
Rig rig_from_world(const std::vector<std::string>& names, const std::vector<int>& parents,
                   const std::vector<glm::vec3>& positions, const std::vector<glm::quat>& rotations) {
  Rig rig;
  rig.bone_names = names;
  rig.parents = parents;
  for (size_t b = 0; b < names.size(); ++b) {
    if (parents[b] < 0) {
      rig.rest_translations.push_back(positions[b]);
      rig.rest_rotations.push_back(rotations[b]);
    } else {
      glm::quat inv = glm::inverse(rotations[parents[b]]);
      rig.rest_translations.push_back(inv * (positions[b] - positions[parents[b]]));
      rig.rest_rotations.push_back(glm::normalize(inv * rotations[b]));
    }
  }
  return rig;
}

// A Mixamo-named character in A-pose (arms 45 degrees down), proportions
// unlike SMPL's, every bone with a random roll (rest orientation), facing +Z
// or turned to face -Z.
Rig mixamo_rig(bool face_minus_z = false, bool prefixed = true) {
  struct B {
    std::string name, parent;
    glm::vec3 p;
  };
  const float c = std::cos(glm::radians(45.0f)), s = std::sin(glm::radians(45.0f));
  std::vector<B> left = {
      {"LeftShoulder", "Spine2", {0.06f, 1.45f, 0.0f}},
      {"LeftArm", "LeftShoulder", {0.18f, 1.44f, -0.01f}},
      {"LeftForeArm", "LeftArm", {0.18f + 0.28f * c, 1.44f - 0.28f * s, -0.01f}},
      {"LeftHand", "LeftForeArm", {0.18f + 0.54f * c, 1.44f - 0.54f * s, 0.03f}},
      {"LeftHandIndex1", "LeftHand", {0.18f + 0.62f * c, 1.44f - 0.62f * s, 0.04f}},
      {"LeftUpLeg", "Hips", {0.09f, 0.95f, 0.0f}},
      {"LeftLeg", "LeftUpLeg", {0.10f, 0.52f, 0.01f}},
      {"LeftFoot", "LeftLeg", {0.10f, 0.08f, -0.02f}},
      {"LeftToeBase", "LeftFoot", {0.10f, 0.02f, 0.12f}},
      {"LeftToe_End", "LeftToeBase", {0.10f, 0.02f, 0.20f}},
  };
  std::vector<B> bones = {
      {"Hips", "", {0.0f, 1.0f, 0.0f}},        {"Spine", "Hips", {0.0f, 1.10f, 0.01f}},
      {"Spine1", "Spine", {0.0f, 1.22f, 0.01f}}, {"Spine2", "Spine1", {0.0f, 1.34f, 0.0f}},
      {"Neck", "Spine2", {0.0f, 1.50f, -0.01f}}, {"Head", "Neck", {0.0f, 1.60f, 0.02f}},
      {"HeadTop_End", "Head", {0.0f, 1.80f, 0.02f}}};
  for (const B& b : left) bones.push_back(b);
  for (const B& b : left) {
    auto swap = [](const std::string& n) { return n.rfind("Left", 0) == 0 ? "Right" + n.substr(4) : n; };
    bones.push_back({swap(b.name), swap(b.parent), {-b.p.x, b.p.y, b.p.z}});
  }
  std::mt19937 rng(7);
  std::normal_distribution<float> g(0.0f, 1.0f);
  const std::string prefix = prefixed ? "mixamorig:" : "";
  const glm::quat turn = glm::angleAxis(face_minus_z ? glm::pi<float>() : 0.0f, glm::vec3(0, 1, 0));
  std::vector<std::string> names;
  std::vector<int> parents;
  std::vector<glm::vec3> positions;
  std::vector<glm::quat> rotations;
  for (const B& b : bones) {
    names.push_back(prefix + b.name);
    int p = -1;
    for (size_t k = 0; k < names.size(); ++k)
      if (!b.parent.empty() && names[k] == prefix + b.parent) p = static_cast<int>(k);
    parents.push_back(p);
    positions.push_back(turn * b.p);
    rotations.push_back(glm::normalize(glm::quat(g(rng), g(rng), g(rng), g(rng))));
  }
  return rig_from_world(names, parents, positions, rotations);
}

// The rig's rest pose as a one-frame BVH in centimetres (offsets only: BVH has no rest rotations).
std::string rig_as_bvh(const Rig& rig) {
  auto world = rig_rest_world_transforms(rig);
  auto pos = [&](int b) { return glm::vec3(world[b][3]) * 100.0f; };
  std::string s = "HIERARCHY\n";
  int channels = 0;
  std::function<void(int, int)> emit = [&](int b, int depth) {
    std::string pad(depth * 2, ' ');
    glm::vec3 o = rig.parents[b] < 0 ? pos(b) : pos(b) - pos(rig.parents[b]);
    char buf[160];
    std::snprintf(buf, sizeof(buf), "%s  OFFSET %.4f %.4f %.4f\n", pad.c_str(), o.x, o.y, o.z);
    s += pad + (b == 0 ? "ROOT " : "JOINT ") + rig.bone_names[b] + "\n" + pad + "{\n" + buf;
    s += pad + (b == 0 ? "  CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\n"
                       : "  CHANNELS 3 Zrotation Xrotation Yrotation\n");
    channels += b == 0 ? 6 : 3;
    bool leaf = true;
    for (int c = b + 1; c < rig.bone_count(); ++c)
      if (rig.parents[c] == b) leaf = false, emit(c, depth + 1);
    if (leaf) s += pad + "  End Site\n" + pad + "  {\n" + pad + "    OFFSET 0 1 0\n" + pad + "  }\n";
    s += pad + "}\n";
  };
  emit(0, 0);
  s += "MOTION\nFrames: 1\nFrame Time: 0.033333\n";
  glm::vec3 root = pos(0);
  s += std::to_string(root.x) + " " + std::to_string(root.y) + " " + std::to_string(root.z);
  for (int k = 3; k < channels; ++k) s += " 0";
  return s + "\n";
}

Rig renamed(const Rig& rig, const std::function<std::string(int, const std::string&)>& rename) {
  Rig r = rig;
  for (int b = 0; b < r.bone_count(); ++b) r.bone_names[b] = rename(b, r.bone_names[b]);
  return r;
}

template <typename E>
std::string error_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const E& e) {
    return e.what();
  }
  return "(no error)";
}

void report_retarget(const char* what, const LimbCheck& limbs, const FootCheck& feet, const RetargetReport& r) {
  std::printf("%s: %d limbs, worst direction %.4f deg (%s); hip scale %.3f; rest foot clearance %.3f m; "
              "stance frames %d: lowest foot joint %.3f..%.3f m, median %.3f m (source %.3f..%.3f m); "
              "lowest foot over the clip %.3f m\n",
              what, limbs.limbs, limbs.worst, limbs.worst_limb.c_str(), r.root_scale, r.rest_foot_clearance,
              feet.stance_frames, feet.stance_min, feet.stance_max, feet.stance_median, feet.source_min,
              feet.source_max, r.lowest_foot_height);
}

// The checks every real rig must pass.
void expect_good_retarget(const char* what, const Rig& rig, const BoneMap& map, int min_limbs) {
  const RotationMotion& motion = cmu_motion();
  RetargetReport report;
  RigAnimation anim = retarget(motion, rig, map, {}, &report);
  ASSERT_EQ(anim.num_frames(), motion.num_frames());
  validate_animation(anim, what);
  LimbCheck limbs = limb_directions(motion, anim, map);
  FootCheck feet = foot_heights(motion, anim, map);
  report_retarget(what, limbs, feet, report);
  EXPECT_GE(limbs.limbs, min_limbs) << what;
  EXPECT_LT(limbs.worst, 10.0f) << what << ": " << limbs.worst_limb;
  ASSERT_GT(feet.stance_frames, 10);
  // In stance the lowest foot joint sits near its rest height above the floor.
  // The source's stance frames spread over 3 cm and sit about 2 cm below its
  // skeleton's rest convention (foot joint 2 cm up), which carries over scaled.
  EXPECT_NEAR(feet.stance_median, report.rest_foot_clearance, 0.035f) << what;
  EXPECT_GT(feet.stance_min, -0.06f) << what;
  EXPECT_LT(feet.stance_max, report.rest_foot_clearance + 0.05f) << what;
  EXPECT_LT(worst_unmapped_drift(anim, map), 1e-5f) << what;
}

}  // namespace

// ---------------------------------------------------------------------------
// Reading rigs and detecting their maps.

class CmuRigs : public ::testing::TestWithParam<const char*> {};

TEST_P(CmuRigs, ReadAsRigAndDetectCmu) {
  const std::string path = kBvhDir + GetParam();
  if (!fs::exists(path)) GTEST_SKIP() << "assimp-testmodels not installed";
  RigReadReport read;
  Rig rig = read_rig(path, &read);
  EXPECT_EQ(read.format, "bvh");
  EXPECT_EQ(read.up_axis, "+Y");
  EXPECT_EQ(rig.bone_names[0], "Hips");
  auto world = rig_rest_world_transforms(rig);
  float lo = 1e9f, hi = -1e9f;
  for (const auto& m : world) lo = std::min(lo, m[3].y), hi = std::max(hi, m[3].y);
  std::printf("%s: %d bones, unit %.6f m (%s), rest height %.3f m\n", GetParam(), rig.bone_count(),
              read.metres_per_unit, read.unit_source.c_str(), hi - lo);
  EXPECT_GT(hi - lo, 1.4f);
  EXPECT_LT(hi - lo, 2.0f);
  std::string preset;
  BoneMap map = detect_bone_map(rig, &preset, path);
  EXPECT_EQ(preset, "cmu");
  EXPECT_GE(map.mapped_count(), 21);
  EXPECT_EQ(map.bones[kPelvis], "Hips");
  EXPECT_TRUE(map.mapped(kLeftElbow) && map.mapped(kRightWrist) && map.mapped(kHead));
}

INSTANTIATE_TEST_SUITE_P(Assimp, CmuRigs, ::testing::Values("01_01.bvh", "01_03.bvh", "Boxing_Toes.bvh"));

TEST(BoneMaps, CmuNamesMeanTheRightJoints) {
  if (!have_cmu()) GTEST_SKIP();
  BoneMap cmu = detect_bone_map(read_rig(kBvhDir + "01_01.bvh"));
  EXPECT_EQ(cmu.bones[kLeftHip], "LeftUpLeg");
  EXPECT_EQ(cmu.bones[kLeftCollar], "LeftShoulder");
  EXPECT_EQ(cmu.bones[kLeftShoulder], "LeftArm");
  EXPECT_EQ(cmu.bones[kSpine1], "LowerBack");
  EXPECT_EQ(cmu.bones[kLeftFoot], "LeftToeBase");
  BoneMap boxing = detect_bone_map(read_rig(kBvhDir + "Boxing_Toes.bvh"));
  EXPECT_EQ(boxing.bones[kLeftCollar], "LeftCollar");
  EXPECT_EQ(boxing.bones[kLeftShoulder], "LeftShoulder");
  EXPECT_EQ(boxing.bones[kLeftKnee], "LeftKnee");
  EXPECT_FALSE(boxing.mapped(kSpine2));
}

TEST(BoneMaps, MixamoRigIsDetectedInCodeAndAsBvh) {
  std::string preset;
  BoneMap map = detect_bone_map(mixamo_rig(), &preset);
  EXPECT_EQ(preset, "mixamo");
  EXPECT_EQ(map.mapped_count(), 22);
  EXPECT_EQ(map.bones[kLeftKnee], "mixamorig:LeftLeg");
  EXPECT_EQ(map.bones[kSpine3], "mixamorig:Spine2");
  // Without the prefix Mixamo and CMU share most names; Spine2 decides.
  detect_bone_map(mixamo_rig(false, false), &preset);
  EXPECT_EQ(preset, "mixamo");
  // Written as BVH (centimetres) and read back through Assimp.
  const std::string path = write_text("mixamo.bvh", rig_as_bvh(mixamo_rig()));
  RigReadReport read;
  Rig rig = read_rig(path, &read);
  EXPECT_NEAR(read.metres_per_unit, 0.01f, 1e-6f);
  map = detect_bone_map(rig, &preset, path);
  EXPECT_EQ(preset, "mixamo");
  EXPECT_EQ(map.bones[kLeftWrist], "mixamorig:LeftHand");
  // Rest positions survive the trip within 0.1 mm.
  auto a = rig_rest_world_transforms(mixamo_rig()), b = rig_rest_world_transforms(rig);
  for (int k = 0; k < mixamo_rig().bone_count(); ++k) {
    int j = rig.find(mixamo_rig().bone_names[k]);
    ASSERT_GE(j, 0);
    EXPECT_LT(glm::length(glm::vec3(a[k][3]) - glm::vec3(b[j][3])), 1e-4f) << rig.bone_names[j];
  }
}

TEST(BoneMaps, NamesAreMatchedTolerantly) {
  EXPECT_EQ(canonical_bone_name("mixamorig:LeftUpLeg"), "lupleg");
  EXPECT_EQ(canonical_bone_name("Armature|thigh.L"), canonical_bone_name("Thigh_l"));
  EXPECT_EQ(canonical_bone_name("L_Hip"), canonical_bone_name("left_hip"));
  // An SMPL-X named rig is detected as "smpl".
  Rig rig = smpl_rig(smpl_reference_skeleton());
  const char* smplx[kNumJoints] = {"Pelvis",   "L_Hip",      "R_Hip",      "Spine1",  "L_Knee",  "R_Knee",
                                   "Spine2",   "L_Ankle",    "R_Ankle",    "Spine3",  "L_Foot",  "R_Foot",
                                   "Neck",     "L_Collar",   "R_Collar",   "Head",    "L_Shoulder", "R_Shoulder",
                                   "L_Elbow",  "R_Elbow",    "L_Wrist",    "R_Wrist"};
  Rig x = renamed(rig, [&](int b, const std::string&) { return std::string("Armature|") + smplx[b]; });
  std::string preset;
  BoneMap map = detect_bone_map(x, &preset);
  EXPECT_EQ(preset, "smpl");
  EXPECT_EQ(map.mapped_count(), 22);
  EXPECT_EQ(map.bones[kRightElbow], "Armature|R_Elbow");
  // The preset's own spelling finds the prefixed bones.
  BoneMap mixamo = bone_map_preset("mixamo");
  Rig m = renamed(mixamo_rig(), [](int, const std::string& n) { return "mixamorig1:" + n.substr(10); });
  EXPECT_EQ(m.bone_names[find_bone(m, mixamo.bones[kLeftHip])], "mixamorig1:LeftUpLeg");
  EXPECT_EQ(bone_map_preset("unreal").bones[kLeftKnee], "calf_l");
  EXPECT_EQ(bone_map_preset("rigify").bones[kHead], "spine.006");
}

TEST(BoneMaps, UnrealNames) {
  const char* names[kNumJoints] = {"pelvis",     "thigh_l",    "thigh_r",    "spine_01",   "calf_l",     "calf_r",
                                   "spine_02",   "foot_l",     "foot_r",     "spine_03",   "ball_l",     "ball_r",
                                   "neck_01",    "clavicle_l", "clavicle_r", "head",       "upperarm_l", "upperarm_r",
                                   "lowerarm_l", "lowerarm_r", "hand_l",     "hand_r"};
  Rig rig = renamed(smpl_rig(smpl_reference_skeleton()), [&](int b, const std::string&) { return names[b]; });
  std::string preset;
  BoneMap map = detect_bone_map(rig, &preset);
  EXPECT_EQ(preset, "unreal");
  EXPECT_EQ(map.mapped_count(), 22);
  EXPECT_EQ(map.bones[kSpine3], "spine_03");
}

TEST(BoneMaps, TopologyFindsLimbsWithoutNames) {
  if (!have_cmu()) GTEST_SKIP();
  Rig cmu = read_rig(kBvhDir + "01_01.bvh");
  BoneMap by_name = detect_bone_map(cmu);
  Rig anonymous = renamed(cmu, [](int b, const std::string&) { return "bone" + std::to_string(b); });
  std::string preset;
  BoneMap by_shape = detect_bone_map(anonymous, &preset);
  EXPECT_EQ(preset, "topology");
  for (int j = 0; j < kNumJoints; ++j) {
    const int expected = cmu.find(by_name.bones[j]);
    EXPECT_EQ(by_shape.bones[j], expected >= 0 ? "bone" + std::to_string(expected) : "") << smpl_joint_names()[j];
  }
  // The Mixamo rig turned to face -Z: left and right still come out right.
  Rig turned = renamed(mixamo_rig(true), [](int b, const std::string&) { return "b" + std::to_string(b); });
  BoneMap shape = detect_bone_map(turned, &preset);
  BoneMap names = detect_bone_map(mixamo_rig(true));
  EXPECT_EQ(preset, "topology");
  for (int j : {kPelvis, kLeftHip, kRightKnee, kLeftAnkle, kRightFoot, kSpine1, kSpine3, kNeck, kHead, kLeftCollar,
                kLeftShoulder, kRightElbow, kLeftWrist})
    EXPECT_EQ(shape.bones[j], "b" + std::to_string(mixamo_rig(true).find(names.bones[j]))) << smpl_joint_names()[j];
}

TEST(BoneMaps, UserJsonMap) {
  if (!have_cmu()) GTEST_SKIP();
  const std::string path = write_text("map.json", R"({"pelvis": "Hips", "left_hip": "LeftUpLeg", "right_hip": "RightUpLeg",
      "left_knee": "LeftLeg", "right_knee": "RightLeg", "left_ankle": "LeftFoot", "right_ankle": "RightFoot",
      "spine1": "LowerBack", "neck": "Neck", "head": "Head"})");
  BoneMap map = bone_map_from_json(path);
  EXPECT_EQ(map.mapped_count(), 10);
  EXPECT_EQ(bone_map_from_json(bone_map_to_json(map), "round trip").bones, map.bones);
  // Retargeting with it moves the legs and leaves the arms at rest.
  Rig rig = read_rig(kBvhDir + "01_01.bvh");
  RigAnimation anim = retarget(cmu_motion(), rig, map);
  LimbCheck limbs = limb_directions(cmu_motion(), anim, map);
  EXPECT_EQ(limbs.limbs, 5);  // thighs, shins, neck
  EXPECT_LT(limbs.worst, 10.0f);
  const int arm = rig.find("LeftArm");
  for (int t = 0; t < anim.num_frames(); t += 10)
    EXPECT_NEAR(std::abs(glm::dot(anim.rotations[t][arm], rig.rest_rotations[arm])), 1.0f, 1e-5f);

  EXPECT_NE(error_of<DataError>([&] { bone_map_from_json(write_text("bad1.json", R"({"hips": "Hips"})")); })
                .find("unknown SMPL joint 'hips'"),
            std::string::npos);
  EXPECT_NE(error_of<DataError>([&] { bone_map_from_json(write_text("bad2.json", R"({"pelvis": 3})")); })
                .find("must map to a bone name"),
            std::string::npos);
  EXPECT_NE(error_of<DataError>([&] {
              bone_map_from_json(write_text("bad3.json", R"({"left_hip": "X", "right_hip": "X"})"));
            }).find("mapped to both"),
            std::string::npos);
  EXPECT_NE(error_of<DataError>([&] { bone_map_from_json(write_text("bad4.json", "{nope")); }).find("bad4.json"),
            std::string::npos);
  EXPECT_NE(error_of<DataError>([&] { bone_map_from_json((temp_dir() / "absent.json").string()); })
                .find("cannot open"),
            std::string::npos);
}

// ---------------------------------------------------------------------------
// Retargeting.

TEST(Retarget, SmplRigReproducesTheSourceExactly) {
  if (!have_cmu()) GTEST_SKIP();
  const RotationMotion& motion = cmu_motion();
  Rig rig = smpl_rig(motion.skeleton);
  RetargetReport report;
  RigAnimation anim = retarget(motion, rig, bone_map_preset("smpl"), {}, &report);
  EXPECT_NEAR(report.root_scale, 1.0f, 1e-6f);
  const JointMotion fk = forward_kinematics(motion);
  const auto world = animation_world_positions(anim);
  float worst = 0.0f;
  for (int t = 0; t < motion.num_frames(); ++t)
    for (int j = 0; j < kNumJoints; ++j) worst = std::max(worst, glm::length(world[t][j] - fk.frames[t][j]));
  std::printf("SMPL rig: %d frames, worst joint error %.3g m\n", motion.num_frames(), worst);
  EXPECT_LT(worst, 1e-4f);
}

TEST(Retarget, OntoTheCmuRig) {
  if (!have_cmu()) GTEST_SKIP();
  Rig rig = read_rig(kBvhDir + "01_01.bvh");
  expect_good_retarget("CMU 01_01 rig", rig, detect_bone_map(rig), 10);
}

TEST(Retarget, OntoMixamoRigsInAPoseWithRolls) {
  if (!have_cmu()) GTEST_SKIP();
  for (bool turned : {false, true}) {
    Rig rig = mixamo_rig(turned);
    expect_good_retarget(turned ? "Mixamo rig facing -Z" : "Mixamo rig", rig, detect_bone_map(rig), 11);
  }
  // The BVH-read Mixamo rig (no rest rotations) gives the same bone positions.
  Rig from_bvh = read_rig(write_text("mixamo2.bvh", rig_as_bvh(mixamo_rig())));
  RigAnimation a = retarget(cmu_motion(), mixamo_rig(), detect_bone_map(mixamo_rig()));
  RigAnimation b = retarget(cmu_motion(), from_bvh, detect_bone_map(from_bvh));
  auto pa = animation_world_positions(a), pb = animation_world_positions(b);
  float worst = 0.0f;
  for (int t = 0; t < a.num_frames(); ++t)
    for (int k = 0; k < a.rig.bone_count(); ++k)
      worst = std::max(worst, glm::length(pa[t][k] - pb[t][from_bvh.find(a.rig.bone_names[k])]));
  EXPECT_LT(worst, 1e-3f);
}

TEST(Retarget, InPlaceAndRootScaling) {
  if (!have_cmu()) GTEST_SKIP();
  const RotationMotion& motion = cmu_motion();
  Rig rig = mixamo_rig();
  BoneMap map = detect_bone_map(rig);
  const int hips = rig.find("mixamorig:Hips");
  RetargetReport report;
  RigAnimation moving = retarget(motion, rig, map, {}, &report);
  RetargetOptions in_place;
  in_place.in_place = true;
  RigAnimation still = retarget(motion, rig, map, in_place);
  RetargetOptions unscaled;
  unscaled.scale_root_motion = false;
  RigAnimation raw = retarget(motion, rig, map, unscaled);
  auto pm = animation_world_positions(moving), ps = animation_world_positions(still),
       pr = animation_world_positions(raw);
  const glm::vec3 rest(rig_rest_world_transforms(rig)[hips][3]);
  const int last = motion.num_frames() - 1;
  const glm::vec3 src_travel = motion.root_positions[last] - motion.root_positions[0];
  const glm::vec3 travel = pm[last][hips] - pm[0][hips];
  std::printf("root travel: source %.3f m, retargeted %.3f m (scale %.3f), unscaled %.3f m\n",
              glm::length(glm::vec2(src_travel.x, src_travel.z)), glm::length(glm::vec2(travel.x, travel.z)),
              report.root_scale, glm::length(glm::vec2(pr[last][hips].x - pr[0][hips].x, pr[last][hips].z - pr[0][hips].z)));
  ASSERT_GT(glm::length(glm::vec2(src_travel.x, src_travel.z)), 0.3f) << "the clip should travel";
  EXPECT_NEAR(travel.x, report.root_scale * src_travel.x, 1e-3f);
  EXPECT_NEAR(travel.z, report.root_scale * src_travel.z, 1e-3f);
  EXPECT_NEAR(pr[last][hips].x - pr[0][hips].x, src_travel.x, 1e-3f);
  // Straight-leg hip height of the Mixamo rig: 5 cm to the hip joints, thigh, shin, 6 cm ankle to toes.
  const float mixamo_hip = 0.05f + glm::length(glm::vec3(0.01f, -0.43f, 0.01f)) + glm::length(glm::vec3(0, -0.44f, -0.03f)) + 0.06f;
  EXPECT_NEAR(report.target_hip_height, mixamo_hip, 1e-4f);
  EXPECT_NEAR(report.root_scale, mixamo_hip / report.source_hip_height, 1e-4f);
  for (int t = 0; t < motion.num_frames(); ++t) {
    EXPECT_NEAR(ps[t][hips].x, rest.x, 1e-5f);
    EXPECT_NEAR(ps[t][hips].z, rest.z, 1e-5f);
    EXPECT_NEAR(ps[t][hips].y, pm[t][hips].y, 1e-5f);  // vertical motion kept
  }
}

TEST(Retarget, Speed) {
  if (!have_cmu()) GTEST_SKIP();
  RotationMotion motion = cmu_motion();
  motion.rotations.resize(300);
  motion.root_positions.resize(300);
  Rig rig = mixamo_rig();
  BoneMap map = detect_bone_map(rig);
  auto t0 = std::chrono::steady_clock::now();
  for (int agent = 0; agent < 10; ++agent) retarget(motion, rig, map);
  double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  std::printf("10 agents x 300 frames onto a %d-bone rig: %.1f ms\n", rig.bone_count(), ms);
}

// ---------------------------------------------------------------------------
// Bad inputs.

TEST(RetargetErrors, BadRigsAndMapsNameTheProblem) {
  // A rig with a spine and arms but no legs.
  Rig no_legs = rig_from_world({"root", "chest", "arm_a", "arm_b", "hand_a", "hand_b"}, {-1, 0, 1, 1, 2, 3},
                               {{0, 1, 0}, {0, 1.4f, 0}, {0.2f, 1.4f, 0}, {-0.2f, 1.4f, 0}, {0.5f, 1.4f, 0},
                                {-0.5f, 1.4f, 0}},
                               std::vector<glm::quat>(6, glm::quat(1, 0, 0, 0)));
  std::string e = error_of<DataError>([&] { detect_bone_map(no_legs, nullptr, "legless.fbx"); });
  EXPECT_NE(e.find("legless.fbx"), std::string::npos) << e;
  EXPECT_NE(e.find("no recognisable hips and both legs"), std::string::npos) << e;
  EXPECT_NE(e.find("left_knee"), std::string::npos) << e;

  nlohmann::json dup = rig_to_json(smpl_rig(smpl_reference_skeleton()));
  dup["bones"][3]["name"] = "left_hip";
  e = error_of<DataError>([&] { rig_from_json(dup, "dup.json"); });
  EXPECT_NE(e.find("dup.json: duplicate bone name 'left_hip'"), std::string::npos) << e;

  nlohmann::json cyclic = rig_to_json(smpl_rig(smpl_reference_skeleton()));
  cyclic["bones"][0]["parent"] = "left_knee";  // pelvis <- left_knee <- left_hip <- pelvis
  e = error_of<DataError>([&] { rig_from_json(cyclic, "cyclic.json"); });
  EXPECT_NE(e.find("cyclic.json: cyclic hierarchy"), std::string::npos) << e;
  nlohmann::json orphan = rig_to_json(smpl_rig(smpl_reference_skeleton()));
  orphan["bones"][5]["parent"] = "nobody";
  e = error_of<DataError>([&] { rig_from_json(orphan, "orphan.json"); });
  EXPECT_NE(e.find("'nobody', which is not a bone"), std::string::npos) << e;

  // A chain of 200,000 bones listed child first: refused by its size, and a
  // 50,000-bone chain is ordered without recursion.
  auto chain = [](int n) {
    nlohmann::json bones = nlohmann::json::array();
    for (int i = n - 1; i >= 0; --i)
      bones.push_back({{"name", "b" + std::to_string(i)}, {"translation", {0, 0.01, 0}},
                       {"parent", i == 0 ? nlohmann::json() : nlohmann::json("b" + std::to_string(i - 1))}});
    return nlohmann::json{{"bones", bones}};
  };
  e = error_of<DataError>([&] { rig_from_json(chain(200000), "long.json"); });
  EXPECT_NE(e.find("more than 100000"), std::string::npos) << e;
  Rig deep = rig_from_json(chain(50000), "deep.json");
  EXPECT_EQ(deep.bone_names.front(), "b0");
  EXPECT_EQ(deep.parents.back(), 49998);

  e = error_of<InvalidArgument>([] { bone_map_preset("maya"); });
  EXPECT_NE(e.find("unknown bone map preset 'maya'"), std::string::npos) << e;
  EXPECT_NE(e.find("mixamo"), std::string::npos) << e;

  const std::string missing = (temp_dir() / "nowhere.fbx").string();
  e = error_of<DataError>([&] { read_rig(missing); });
  EXPECT_NE(e.find(missing + ": rig file does not exist"), std::string::npos) << e;
  const std::string garbage = write_text("garbage.fbx", "this is not an FBX file\n");
  e = error_of<DataError>([&] { read_rig(garbage); });
  EXPECT_NE(e.find("garbage.fbx: Assimp cannot read it"), std::string::npos) << e;
  e = error_of<DataError>([&] { read_rig(write_text("rig.txt", "x")); });
  EXPECT_NE(e.find("unsupported rig format '.txt'"), std::string::npos) << e;
  if (fs::exists("/usr/share/assimp/models/FBX/box.fbx")) {
    e = error_of<DataError>([] { read_rig("/usr/share/assimp/models/FBX/box.fbx"); });
    EXPECT_NE(e.find("no skeleton nodes"), std::string::npos) << e;
  }

  // Retargeting with a map that does not fit the rig.
  if (!have_cmu()) return;
  Rig rig = mixamo_rig();
  BoneMap map = detect_bone_map(rig);
  BoneMap wrong = map;
  wrong.bones[kLeftKnee] = "mixamorig:LeftKneeCap";
  e = error_of<InvalidArgument>([&] { retarget(cmu_motion(), rig, wrong); });
  EXPECT_NE(e.find("'mixamorig:LeftKneeCap' for left_knee"), std::string::npos) << e;
  BoneMap partial = map;
  partial.bones[kRightAnkle].clear();
  e = error_of<InvalidArgument>([&] { retarget(cmu_motion(), rig, partial); });
  EXPECT_NE(e.find("right_ankle unmapped"), std::string::npos) << e;
  BoneMap twice = map;
  twice.bones[kSpine2] = twice.bones[kSpine1];
  e = error_of<InvalidArgument>([&] { retarget(cmu_motion(), rig, twice); });
  EXPECT_NE(e.find("mapped to both"), std::string::npos) << e;
  e = error_of<InvalidArgument>([&] { retarget(RotationMotion{}, rig, map); });
  EXPECT_NE(e.find("no frames"), std::string::npos) << e;
}

TEST(RigJson, RoundTrip) {
  Rig rig = mixamo_rig();
  nlohmann::json j = rig_to_json(rig);
  // Shuffled bone order and index parents are accepted too.
  std::reverse(j["bones"].begin(), j["bones"].end());
  Rig back = rig_from_json(j, "shuffled");
  ASSERT_EQ(back.bone_count(), rig.bone_count());
  EXPECT_EQ(back.bone_names[0], "mixamorig:Hips");
  auto a = rig_rest_world_transforms(rig), b = rig_rest_world_transforms(back);
  for (int k = 0; k < rig.bone_count(); ++k) {
    const int m = back.find(rig.bone_names[k]);
    ASSERT_GE(m, 0);
    EXPECT_LT(glm::length(glm::vec3(a[k][3]) - glm::vec3(b[m][3])), 1e-5f);
    EXPECT_GT(std::abs(glm::dot(glm::quat_cast(glm::mat3(a[k])), glm::quat_cast(glm::mat3(b[m])))), 1.0f - 1e-5f);
  }
  const std::string path = write_text("rig.json", rig_to_json(rig).dump());
  RigReadReport read;
  EXPECT_EQ(read_rig(path, &read).bone_names, rig.bone_names);
  EXPECT_EQ(read.format, "json");
}

// ---------------------------------------------------------------------------
// Blender's human metarig, exported by tests/blender/export_metarig.py.

class Metarig : public ::testing::Test {
 protected:
  void SetUp() override {
    const char* dir = std::getenv("UMF_METARIG_DIR");
    if (!dir || !fs::exists(fs::path(dir) / "metarig.json"))
      GTEST_SKIP() << "UMF_METARIG_DIR does not hold export_metarig.py's output (needs Blender)";
    dir_ = dir;
  }
  std::string file(const std::string& name) const { return (fs::path(dir_) / name).string(); }
  std::string dir_;
};

TEST_F(Metarig, JsonAndFbxReadAndDetectRigify) {
  Rig json = read_rig(file("metarig.json"));
  std::string preset;
  BoneMap map = detect_bone_map(json, &preset, file("metarig.json"));
  EXPECT_EQ(preset, "rigify");
  EXPECT_EQ(map.mapped_count(), 22);
  EXPECT_EQ(map.bones[kPelvis], "spine");
  EXPECT_EQ(map.bones[kNeck], "spine.004");
  EXPECT_EQ(map.bones[kHead], "spine.006");
  EXPECT_EQ(map.bones[kLeftShoulder], "upper_arm.L");
  EXPECT_EQ(map.bones[kRightFoot], "toe.R");
  // The rig faces +Z with .L on +X, stands on y = 0 and is about 1.8 m tall.
  auto world = rig_rest_world_transforms(json);
  auto at = [&](const std::string& n) { return glm::vec3(world[json.find(n)][3]); };
  EXPECT_GT(at("thigh.L").x, 0.05f);
  EXPECT_GT(at("toe.L").z, at("foot.L").z);
  EXPECT_NEAR(at("spine.006").y, 1.6f, 0.2f);
  // Rigify's generated rig deforms with DEF- bones: they are detected too.
  Rig def = renamed(json, [](int, const std::string& n) { return "DEF-" + n; });
  BoneMap def_map = detect_bone_map(def, &preset);
  EXPECT_EQ(preset, "rigify");
  EXPECT_EQ(def_map.bones[kLeftElbow], "DEF-forearm.L");

  // The same armature through Blender's FBX exporter and Assimp: same bones,
  // rest positions within 1 mm (units and axes converted).
  for (const char* other : {"metarig.fbx", "metarig.dae", "metarig.glb"}) {
    if (std::string(other) != "metarig.fbx" && !fs::exists(file(other))) continue;
    RigReadReport read;
    Rig rig = read_rig(file(other), &read);
    std::printf("%s: %d bones (JSON %d), %.4f m per unit (%s), up %s, %d nodes dropped\n", other, rig.bone_count(),
                json.bone_count(), read.metres_per_unit, read.unit_source.c_str(), read.up_axis.c_str(),
                read.dropped_nodes);
    detect_bone_map(rig, &preset, file(other));
    EXPECT_EQ(preset, "rigify") << other;
    auto fw = rig_rest_world_transforms(rig);
    float worst = 0.0f;
    int matched = 0;
    for (int k = 0; k < json.bone_count(); ++k) {
      const int m = find_bone(rig, json.bone_names[k]);
      if (m < 0) continue;
      ++matched;
      worst = std::max(worst, glm::length(glm::vec3(world[k][3]) - glm::vec3(fw[m][3])));
    }
    std::printf("%s: %d of %d JSON bones found, worst rest position difference %.4g m\n", other, matched,
                json.bone_count(), worst);
    EXPECT_EQ(matched, json.bone_count()) << other;
    EXPECT_LT(worst, 1e-3f) << other;
  }
}

TEST_F(Metarig, RetargetCmuMotion) {
  if (!have_cmu()) GTEST_SKIP();
  // The Collada rig keeps the armature node as bone 0 above the pelvis bone.
  for (const char* name : {"metarig.json", "metarig.fbx", "metarig.dae"}) {
    if (std::string(name) == "metarig.dae" && !fs::exists(file(name))) continue;
    Rig rig = read_rig(file(name));
    expect_good_retarget(name, rig, detect_bone_map(rig), 11);
  }
}

TEST_F(Metarig, SpeedTenAgents) {
  if (!have_cmu()) GTEST_SKIP();
  Rig rig = read_rig(file("metarig.json"));
  BoneMap map = detect_bone_map(rig);
  std::vector<RotationMotion> agents(10, cmu_motion());
  for (auto& m : agents) m.rotations.resize(300), m.root_positions.resize(300);
  std::vector<double> runs;
  for (int run = 0; run < 5; ++run) {
    auto t0 = std::chrono::steady_clock::now();
    for (const auto& m : agents) retarget(m, rig, map);
    runs.push_back(std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
  }
  std::sort(runs.begin(), runs.end());
  std::printf("metarig (%d bones): 10 agents x 300 frames in %.1f ms (median of 5, one thread; min %.1f, max %.1f)\n",
              rig.bone_count(), runs[2], runs[0], runs[4]);
  RecordProperty("retarget_10x300_ms", std::to_string(runs[2]));
}
