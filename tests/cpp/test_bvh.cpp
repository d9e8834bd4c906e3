// BVH import through Assimp on the real mocap clips of Debian's
// assimp-testmodels, the SMPL-22 name map, the project's BVH writer (round
// trip through the reader), and the errors malformed files give.
#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <random>

#include <unistd.h>

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <glm/geometric.hpp>
#include <glm/gtx/quaternion.hpp>

#include "test_util.h"
#include "umf/error.h"
#include "umf/retarget/bvh.h"
#include "umf/retarget/rig.h"

using namespace umf;
using ::testing::HasSubstr;
namespace fs = std::filesystem;

namespace {

const std::string kBvhDir = "/usr/share/assimp/models/BVH/";

fs::path temp_dir() { return umf::test::scratch_dir("bvh"); }

std::string write_text(const std::string& name, const std::string& text) {
  return umf::test::write_scratch_text("bvh", name, text);
}

std::string read_error(const std::string& path) {
  try {
    read_bvh(path);
  } catch (const DataError& e) {
    return e.what();
  }
  return "";
}

std::string map_error(const std::string& path) {
  try {
    map_to_smpl22(read_bvh(path));
  } catch (const DataError& e) {
    return e.what();
  }
  return "";
}

// A two-joint-leg skeleton with the given names, 2 frames.
std::string tiny_bvh(const std::string& hips, const std::string& leg, const std::string& motion_lines,
                     const std::string& leg_channels = "CHANNELS 3 Zrotation Xrotation Yrotation") {
  return "HIERARCHY\nROOT " + hips +
         "\n{\n  OFFSET 0 0 0\n  CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\n  JOINT " + leg +
         "\n  {\n    OFFSET 0 -40 0\n    " + leg_channels + "\n    End Site\n    {\n      OFFSET 0 -40 0\n    }\n  }\n}\n" +
         "MOTION\n" + motion_lines;
}

struct ClipFigures {
  float standing_height;
  float median_low_foot;
  float min_low_foot;
};

ClipFigures figures(const JointMotion& m, const BvhMapReport& r) {
  std::vector<float> low;
  for (const auto& p : m.frames) low.push_back(std::min({p[kLeftAnkle].y, p[kRightAnkle].y, p[kLeftFoot].y, p[kRightFoot].y}));
  std::vector<float> sorted = low;
  std::sort(sorted.begin(), sorted.end());
  return {r.standing_height, sorted[sorted.size() / 2], sorted.front()};
}

}  // namespace

class RealClips : public ::testing::TestWithParam<const char*> {};

TEST_P(RealClips, LoadMapAndStandOnTheGround) {
  const std::string path = kBvhDir + GetParam();
  if (!fs::exists(path)) GTEST_SKIP() << "assimp-testmodels not installed";
  BvhClip clip = read_bvh(path);
  ASSERT_GT(clip.num_frames(), 1000);
  EXPECT_GT(clip.fps, 90.0f);
  EXPECT_EQ(clip.positions[0].size(), clip.joints.size());
  // The root's global position is its position channels.
  EXPECT_NE(clip.find("Hips"), -1);

  BvhMapReport report;
  JointMotion m = map_to_smpl22(clip, {}, &report);
  ASSERT_EQ(m.num_frames(), clip.num_frames());
  EXPECT_FLOAT_EQ(m.fps, clip.fps);
  ClipFigures f = figures(m, report);
  RecordProperty("standing_height_m", std::to_string(f.standing_height));
  std::printf("%s: unit %s, up %s, standing height %.3f m, lowest foot joint median %.3f m, min %.3f m\n", GetParam(),
              report.unit.c_str(), report.up_axis.c_str(), f.standing_height, f.median_low_foot, f.min_low_foot);
  EXPECT_GE(f.standing_height, 1.4f);
  EXPECT_LE(f.standing_height, 2.0f);
  EXPECT_EQ(report.up_axis, "+Y");
  // Feet on the ground: the lowest foot joint is near 0 in most frames and never far below it.
  EXPECT_LT(std::abs(f.median_low_foot), 0.05f);
  EXPECT_GT(f.min_low_foot, -0.05f);
  // The body is upright and left is the person's left: head above pelvis,
  // left hip on the +X side of the body's frame (x -> left when facing +Z).
  const auto& p0 = m.frames[0];
  EXPECT_GT(p0[kHead].y, p0[kPelvis].y + 0.3f);
  glm::vec3 across = p0[kLeftHip] - p0[kRightHip];
  glm::vec3 forward = glm::cross(across, glm::vec3(0, 1, 0));
  EXPECT_GT(glm::dot(p0[kLeftFoot] - p0[kLeftAnkle], forward), 0.0f) << "toes point forward";
  // Bone lengths are constant over the clip (rigid skeleton): thigh within 1 mm.
  float thigh0 = glm::length(p0[kLeftKnee] - p0[kLeftHip]);
  for (int t = 0; t < m.num_frames(); t += 97) EXPECT_NEAR(glm::length(m.frames[t][kLeftKnee] - m.frames[t][kLeftHip]), thigh0, 1e-3);
  // Interpolated spine joints lie between the pelvis and the neck.
  for (int j : {kSpine1, kSpine2, kSpine3}) {
    EXPECT_GT(p0[j].y, p0[kPelvis].y);
    EXPECT_LT(p0[j].y, p0[kNeck].y);
    EXPECT_EQ(report.sources[j], "");
  }
  EXPECT_GT(glm::length(p0[kLeftCollar] - p0[kRightCollar]), 0.05f);
}

INSTANTIATE_TEST_SUITE_P(Assimp, RealClips, ::testing::Values("01_01.bvh", "01_03.bvh", "Boxing_Toes.bvh"));

TEST(BvhMap, NamesResolveShoulderByTopology) {
  if (!fs::exists(kBvhDir + "01_01.bvh")) GTEST_SKIP() << "assimp-testmodels not installed";
  BvhMapReport cmu, boxing;
  map_to_smpl22(read_bvh(kBvhDir + "01_01.bvh"), {}, &cmu);
  map_to_smpl22(read_bvh(kBvhDir + "Boxing_Toes.bvh"), {}, &boxing);
  EXPECT_EQ(cmu.unit, "CMU units");
  EXPECT_EQ(boxing.unit, "centimetres");
  EXPECT_EQ(cmu.sources[kLeftShoulder], "LeftArm");
  EXPECT_EQ(cmu.sources[kLeftElbow], "LeftForeArm");
  EXPECT_EQ(cmu.sources[kLeftWrist], "LeftHand");
  EXPECT_EQ(cmu.sources[kLeftAnkle], "LeftFoot");
  EXPECT_EQ(cmu.sources[kLeftFoot], "LeftToeBase");
  EXPECT_EQ(cmu.sources[kLeftHip], "LeftUpLeg");
  EXPECT_EQ(boxing.sources[kLeftShoulder], "LeftShoulder");
  EXPECT_EQ(boxing.sources[kLeftElbow], "LeftElbow");
  EXPECT_EQ(boxing.sources[kRightHip], "RightHip");
  EXPECT_EQ(boxing.sources[kRightFoot], "RightToes");
}

namespace {

RotationMotion random_motion(int frames, unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<float> n(0.0f, 1.0f);
  RotationMotion m;
  m.fps = 24.0f;
  m.skeleton = make_skeleton({1.1f, 0.95f, 1.05f, 1.0f, 1.0f, 1.0f});
  for (int t = 0; t < frames; ++t) {
    JointRotations r{};
    for (int j = 0; j < kNumJoints; ++j) {
      glm::vec3 axis = glm::normalize(glm::vec3(n(rng), n(rng), n(rng)));
      r[j] = glm::angleAxis(3.0f * n(rng), axis);  // any orientation, incl. near gimbal lock
    }
    // Exactly at gimbal lock (Y = +-90 degrees) for one joint.
    r[kLeftElbow] = glm::angleAxis(glm::half_pi<float>() * (t % 2 ? 1.0f : -1.0f), glm::vec3(0, 1, 0)) *
                    glm::angleAxis(0.3f, glm::vec3(1, 0, 0));
    m.rotations.push_back(r);
    m.root_positions.push_back({0.1f * t, 0.9f + 0.01f * n(rng), -0.05f * t});
  }
  return m;
}

float max_position_error(const RotationMotion& m, const BvhClip& clip, float metres_per_unit) {
  JointMotion fk = forward_kinematics(m);
  const auto& names = smpl_joint_names();
  float worst = 0.0f;
  for (int t = 0; t < m.num_frames(); ++t)
    for (int j = 0; j < kNumJoints; ++j) {
      int k = clip.find(names[j]);
      if (k < 0) return 1e9f;
      worst = std::max(worst, glm::length(clip.positions[t][k] * metres_per_unit - fk.frames[t][j]));
    }
  return worst;
}

}  // namespace

TEST(BvhWrite, RoundTripReproducesJointPositions) {
  RotationMotion m = random_motion(40, 7);
  for (BvhUnits units : {BvhUnits::kMetres, BvhUnits::kCentimetres}) {
    std::string path = (temp_dir() / "roundtrip.bvh").string();
    write_bvh(path, m, {units});
    BvhClip clip = read_bvh(path);
    ASSERT_EQ(clip.num_frames(), m.num_frames());
    EXPECT_NEAR(clip.fps, 24.0f, 1e-3);
    ASSERT_EQ(clip.find("pelvis"), 0);
    float err = max_position_error(m, clip, units == BvhUnits::kMetres ? 1.0f : 0.01f);
    std::printf("round trip (%s): max joint error %.2e m\n", units == BvhUnits::kMetres ? "m" : "cm", err);
    EXPECT_LT(err, 1e-3f);
    // Our own names map one to one and keep the positions (no floor shift asked).
    BvhMapOptions opts;
    opts.floor_at_zero = false;
    BvhMapReport report;
    JointMotion mapped = map_to_smpl22(clip, opts, &report);
    EXPECT_EQ(report.unit, units == BvhUnits::kMetres ? "metres" : "centimetres");
    JointMotion fk = forward_kinematics(m);
    for (int j : {kPelvis, kLeftWrist, kHead, kRightFoot})
      EXPECT_LT(glm::length(mapped.frames[5][j] - fk.frames[5][j]), 1e-3f);
  }
}

TEST(BvhWrite, MocapThroughSolverAndBack) {
  if (!fs::exists(kBvhDir + "Boxing_Toes.bvh")) GTEST_SKIP() << "assimp-testmodels not installed";
  JointMotion m = map_to_smpl22(read_bvh(kBvhDir + "Boxing_Toes.bvh"));
  m.frames.resize(300);
  RotationMotion r = rotations_from_positions(m, estimate_skeleton(m));
  std::string path = (temp_dir() / "boxing_smpl.bvh").string();
  write_bvh(path, r);
  BvhClip back = read_bvh(path);
  EXPECT_NEAR(back.fps, 100.0f, 1e-2);
  EXPECT_LT(max_position_error(r, back, 1.0f), 1e-3f);
}

// A rig unlike SMPL: rest rotations that are not identity, a bone name with a
// space, three bones in a chain plus a branch.
RigAnimation rotated_rest_rig_motion(int frames) {
  RigAnimation a;
  a.name = "agent_1";
  a.fps = 25.0f;
  a.rig.bone_names = {"Hips", "Spine", "Left Arm", "Leg"};
  a.rig.parents = {-1, 0, 1, 0};
  a.rig.rest_translations = {{0, 1, 0}, {0, 0.3f, 0}, {0.2f, 0.1f, 0}, {0.1f, -0.4f, 0.05f}};
  a.rig.rest_rotations = {glm::angleAxis(0.3f, glm::vec3(0, 1, 0)), glm::angleAxis(-0.5f, glm::vec3(1, 0, 0)),
                          glm::angleAxis(1.2f, glm::normalize(glm::vec3(0, 1, 1))), glm::quat(1, 0, 0, 0)};
  for (int t = 0; t < frames; ++t) {
    float s = 0.1f * t;
    a.root_translations.push_back({0.05f * t, 1.0f + 0.1f * std::sin(s), 0.02f * t});
    std::vector<glm::quat> r = a.rig.rest_rotations;
    r[0] = glm::angleAxis(s, glm::vec3(0, 1, 0)) * r[0];
    r[2] = r[2] * glm::angleAxis(std::sin(s), glm::vec3(0, 0, 1));
    r[3] = glm::angleAxis(0.7f * std::cos(s), glm::normalize(glm::vec3(1, 0.2f, 0)));
    a.rotations.push_back(r);
  }
  return a;
}

TEST(BvhWrite, AnyRigRoundTripsWithRestRotationsAndZUp) {
  RigAnimation a = rotated_rest_rig_motion(30);
  auto expected = animation_world_positions(a);
  for (BvhUpAxis up : {BvhUpAxis::kY, BvhUpAxis::kZ}) {
    std::string path = (temp_dir() / "rig.bvh").string();
    BvhWriteOptions options;
    options.up = up;
    write_bvh(path, a, options);
    BvhClip clip = read_bvh(path);
    ASSERT_EQ(clip.num_frames(), 30);
    EXPECT_NEAR(clip.fps, 25.0f, 1e-3);
    ASSERT_GE(clip.find("Left_Arm"), 0) << "white space in names becomes '_'";
    float worst = 0.0f;
    for (int t = 0; t < 30; ++t)
      for (int b = 0; b < 4; ++b) {
        glm::vec3 want = expected[t][b];
        if (up == BvhUpAxis::kZ) want = glm::vec3(want.x, -want.z, want.y);  // +90 degrees about X
        int j = clip.find(b == 2 ? "Left_Arm" : a.rig.bone_names[b]);
        worst = std::max(worst, glm::length(clip.positions[t][j] - want));
      }
    EXPECT_LT(worst, 1e-3f) << (up == BvhUpAxis::kZ ? "Z up" : "Y up");
  }
}

TEST(BvhWrite, BadAnimationIsRefusedAndNothingWritten) {
  RigAnimation a = rotated_rest_rig_motion(5);
  a.rotations[3][1].x = std::nanf("");
  std::string path = (temp_dir() / "nan.bvh").string();
  try {
    write_bvh(path, a);
    FAIL() << "no exception";
  } catch (const DataError& e) {
    EXPECT_THAT(e.what(), HasSubstr("frame 3"));
    EXPECT_THAT(e.what(), HasSubstr(path));
  }
  EXPECT_FALSE(fs::exists(path));
}

// A chain of joints n deep (each one JOINT inside the last).
std::string deep_bvh(int n) {
  std::string s = "HIERARCHY\nROOT Hips\n{\n OFFSET 0 0 0\n CHANNELS 3 Xrotation Yrotation Zrotation\n";
  for (int i = 0; i < n; ++i) s += "JOINT J" + std::to_string(i) + "\n{\n OFFSET 0 1 0\n CHANNELS 3 Xrotation Yrotation Zrotation\n";
  for (int i = 0; i <= n; ++i) s += "}\n";
  s += "MOTION\nFrames: 1\nFrame Time: 0.03\n0 0 0\n";
  return s;
}

TEST(BvhErrors, MalformedFilesNameFileAndProblem) {
  const std::string ok_motion = "Frames: 2\nFrame Time: 0.033333\n0 90 0 0 0 0 0 0 0\n0 90 0 0 0 0 0 0 0\n";
  struct Case {
    std::string name, text, problem;
  };
  const std::vector<Case> cases = {
      {"missing_values.bvh", tiny_bvh("Hips", "LeftUpLeg", "Frames: 2\nFrame Time: 0.033333\n0 90 0 0 0 0 0 0 0\n0 90 0 0 0 0 0\n"),
       "frame 2 (line 20) has 7 values, expected 9"},
      {"truncated.bvh", tiny_bvh("Hips", "LeftUpLeg", "Frames: 3\nFrame Time: 0.033333\n0 90 0 0 0 0 0 0 0\n"),
       "MOTION section has 1 frames but 'Frames:' says 3 (truncated file?)"},
      {"bad_count.bvh", tiny_bvh("Hips", "LeftUpLeg", ok_motion, "CHANNELS 4 Zrotation Xrotation Yrotation"),
       "joint LeftUpLeg: CHANNELS 4 lists 'End' as channel 4"},
      {"seven.bvh", tiny_bvh("Hips", "LeftUpLeg", ok_motion, "CHANNELS 7 Zrotation Xrotation Yrotation"),
       "joint LeftUpLeg: CHANNELS count '7' is not 1 to 6"},
      {"bad_number.bvh", tiny_bvh("Hips", "LeftUpLeg", "Frames: 1\nFrame Time: 0.033333\n0 90 0 0 x 0 0 0 0\n"),
       "frame 1 (line 19): 'x' is not a number"},
      {"no_frame_time.bvh", tiny_bvh("Hips", "LeftUpLeg", "Frames: 1\n0 90 0 0 0 0 0 0 0\n"),
       "no 'Frame Time:' line"},
      {"no_motion.bvh", "HIERARCHY\nROOT Hips\n{\n OFFSET 0 0 0\n}\n", "no MOTION section"},
      {"not_bvh.bvh", "hello world MOTION", "not a BVH file"},
      {"unclosed.bvh", "HIERARCHY\nROOT Hips\n{\n OFFSET 0 0 0\n CHANNELS 3 Xrotation Yrotation Zrotation\nMOTION\n",
       "joint Hips: file ends inside the joint"},
      {"deep.bvh", deep_bvh(30000), "joints nest deeper than 256 levels"},
      {"many_frames.bvh", tiny_bvh("Hips", "LeftUpLeg", "Frames: 4294967336\nFrame Time: 0.033333\n0 90 0 0 0 0 0 0 0\n"),
       "'Frames:' value '4294967336' is past the limit"},
      {"fast.bvh", tiny_bvh("Hips", "LeftUpLeg", "Frames: 1\nFrame Time: 1e-30\n0 90 0 0 0 0 0 0 0\n"),
       "outside 0.001-1 s"},
  };
  for (const auto& c : cases) {
    std::string path = write_text(c.name, c.text);
    std::string msg = read_error(path);
    EXPECT_THAT(msg, HasSubstr(path)) << c.name;
    EXPECT_THAT(msg, HasSubstr(c.problem)) << c.name;
  }
  EXPECT_THAT(read_error("/nonexistent/clip.bvh"), HasSubstr("/nonexistent/clip.bvh: cannot open BVH file"));
}

TEST(BvhErrors, UnknownJointNamesAreNamed) {
  const std::string motion = "Frames: 1\nFrame Time: 0.033333\n0 90 0 0 0 0 0 0 0\n";
  // A valid BVH whose joints are not a human skeleton.
  std::string path = write_text("robot.bvh", tiny_bvh("Base", "Arm1", motion));
  std::string msg = map_error(path);
  EXPECT_THAT(msg, HasSubstr(path));
  EXPECT_THAT(msg, HasSubstr("no recognisable hips or legs"));
  EXPECT_THAT(msg, HasSubstr("pelvis"));
  EXPECT_THAT(msg, HasSubstr("joints not recognised: Base, Arm1"));

  // Legs present but no upper body: the missing arm and head joints are listed.
  if (!fs::exists(kBvhDir + "Boxing_Toes.bvh")) return;
  std::ifstream in(kBvhDir + "Boxing_Toes.bvh");
  std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  for (const char* from : {"LeftElbow", "RightElbow"}) {
    size_t at;
    while ((at = text.find(from)) != std::string::npos) text.replace(at, std::string(from).size(), "Gizmo" + std::string(from).substr(0, 1));
  }
  path = write_text("no_elbows.bvh", text);
  msg = map_error(path);
  EXPECT_THAT(msg, HasSubstr("required joints left_elbow, right_elbow have no source joint"));
  EXPECT_THAT(msg, HasSubstr("GizmoL"));
}
