// Mathematics of the motion representation: FK, 6D rotations, rotations
// solved from positions, 262-d features, mirroring, resampling.
#include <cmath>
#include <random>

#include <gtest/gtest.h>
#include <glm/geometric.hpp>
#include <glm/gtx/quaternion.hpp>

#include "umf/core/features.h"
#include "umf/core/motion_ops.h"
#include "umf/retarget/kinematics.h"

using namespace umf;

namespace {

glm::quat random_rotation(std::mt19937& rng, float max_angle) {
  std::normal_distribution<float> n(0.0f, 1.0f);
  std::uniform_real_distribution<float> u(-max_angle, max_angle);
  glm::vec3 axis = glm::normalize(glm::vec3(n(rng), n(rng), n(rng)));
  return glm::angleAxis(u(rng), axis);
}

// A smooth random motion: sinusoidal joint rotations with a drifting root.
RotationMotion random_motion(int frames, unsigned seed, float max_angle = 0.8f) {
  std::mt19937 rng(seed);
  RotationMotion m;
  m.fps = 30.0f;
  m.skeleton = make_skeleton({1.05f, 0.97f, 1.02f, 1.03f, 1.0f, 1.0f});
  std::array<glm::quat, kNumJoints> a{}, b{};
  for (int j = 0; j < kNumJoints; ++j) {
    a[j] = random_rotation(rng, max_angle);
    b[j] = random_rotation(rng, max_angle);
  }
  for (int t = 0; t < frames; ++t) {
    float s = 0.5f + 0.5f * std::sin(t * 0.1f);
    JointRotations r{};
    for (int j = 0; j < kNumJoints; ++j) r[j] = glm::normalize(glm::slerp(a[j], b[j], s));
    m.rotations.push_back(r);
    m.root_positions.push_back({0.01f * t, 0.9f + 0.02f * std::sin(t * 0.3f), 0.02f * t});
  }
  return m;
}

float max_joint_error(const JointMotion& a, const JointMotion& b) {
  float e = 0.0f;
  for (size_t t = 0; t < a.frames.size(); ++t)
    for (int j = 0; j < kNumJoints; ++j) e = std::max(e, glm::length(a.frames[t][j] - b.frames[t][j]));
  return e;
}

}  // namespace

TEST(Skeleton, TablesMatchSmpl) {
  const auto& parents = smpl_parents();
  const int expected[] = {-1, 0, 0, 0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 9, 9, 12, 13, 14, 16, 17, 18, 19};
  for (int j = 0; j < kNumJoints; ++j) EXPECT_EQ(parents[j], expected[j]);
  EXPECT_EQ(smpl_joint_names()[kRightWrist], "right_wrist");
  const auto& m = smpl_mirror_joints();
  for (int j = 0; j < kNumJoints; ++j) EXPECT_EQ(m[m[j]], j);
  for (int j = 1; j < kNumJoints; ++j) EXPECT_LT(parents[j], j) << "parents come before children";
}

TEST(Skeleton, ReferenceBodyIsPlausibleAndSymmetric) {
  Skeleton s = smpl_reference_skeleton();
  auto rest = s.rest_positions();
  EXPECT_NEAR(rest[kLeftFoot].y, 0.02f, 1e-5f);
  EXPECT_GT(rest[kHead].y, 1.45f);
  EXPECT_LT(rest[kHead].y, 1.75f);
  EXPECT_GT(rest[kLeftHip].x, 0.0f) << "left is +X when facing +Z";
  const auto& m = smpl_mirror_joints();
  for (int j = 0; j < kNumJoints; ++j) {
    EXPECT_FLOAT_EQ(s.offsets[j].x, -s.offsets[m[j]].x);
    EXPECT_FLOAT_EQ(s.offsets[j].y, s.offsets[m[j]].y);
  }
  Skeleton tall = make_skeleton({1.1f, 1.0f, 1.0f, 1.0f, 1.0f, 1.0f});
  EXPECT_NEAR(tall.rest_positions()[kLeftFoot].y, 0.022f, 1e-5f);
  EXPECT_NEAR(tall.bone_length(kLeftKnee), 1.1f * s.bone_length(kLeftKnee), 1e-5f);
}

TEST(Rotation6D, RoundTripsAndOrthonormalises) {
  std::mt19937 rng(1);
  for (int i = 0; i < 1000; ++i) {
    glm::quat q = random_rotation(rng, 3.1f);
    auto six = rotation_to_6d(q);
    glm::quat back = rotation_from_6d(six.data());
    EXPECT_GT(std::abs(glm::dot(q, back)), 1.0f - 1e-5f);
  }
  // Any non-degenerate 6 numbers give a proper rotation (Gram-Schmidt).
  float raw[6] = {2.0f, 0.1f, -0.3f, 0.5f, 3.0f, 0.2f};
  glm::mat3 m = glm::mat3_cast(rotation_from_6d(raw));
  EXPECT_NEAR(glm::determinant(m), 1.0f, 1e-5f);
  EXPECT_NEAR(glm::dot(glm::normalize(glm::vec3(raw[0], raw[1], raw[2])), m[0]), 1.0f, 1e-5f);
}

TEST(ForwardKinematics, KeepsBoneLengthsAndIdentityIsRest) {
  RotationMotion m = random_motion(50, 7);
  JointMotion p = forward_kinematics(m);
  const auto& parents = smpl_parents();
  for (const auto& f : p.frames)
    for (int j = 1; j < kNumJoints; ++j)
      EXPECT_NEAR(glm::length(f[j] - f[parents[j]]), m.skeleton.bone_length(j), 1e-5f);
  JointRotations identity{};
  for (auto& q : identity) q = glm::quat(1, 0, 0, 0);
  auto rest = m.skeleton.rest_positions();
  auto fk = forward_kinematics(m.skeleton, rest[0], identity);
  for (int j = 0; j < kNumJoints; ++j) EXPECT_LT(glm::length(fk[j] - rest[j]), 1e-6f);
}

TEST(RotationsFromPositions, FkOfSolvedRotationsReproducesJoints) {
  RotationMotion truth = random_motion(120, 3);
  JointMotion joints = forward_kinematics(truth);
  RotationMotion solved = rotations_from_positions(joints, truth.skeleton);
  JointMotion again = forward_kinematics(solved);
  EXPECT_LT(max_joint_error(joints, again), 1e-4f);
  // Hemispheres are continuous over time.
  for (int t = 1; t < solved.num_frames(); ++t)
    for (int j = 0; j < kNumJoints; ++j) EXPECT_GE(glm::dot(solved.rotations[t][j], solved.rotations[t - 1][j]), 0.0f);
}

TEST(RotationsFromPositions, EstimatedSkeletonRecoversBoneLengths) {
  RotationMotion truth = random_motion(60, 4);
  Skeleton est = estimate_skeleton(forward_kinematics(truth));
  for (int j = 1; j < kNumJoints; ++j) EXPECT_NEAR(est.bone_length(j), truth.skeleton.bone_length(j), 1e-5f);
}

TEST(Features, LayoutVelocitiesAndRotationsMatchDefinitions) {
  RotationMotion m = random_motion(40, 5);
  FloatArray f = features_from_rotations(m);
  ASSERT_EQ(f.shape.size(), 2u);
  EXPECT_EQ(f.shape[0], 39);
  EXPECT_EQ(f.shape[1], kFeatureDim);
  JointMotion p = forward_kinematics(m);
  for (int t = 0; t < 39; ++t) {
    const float* row = f.row(t);
    for (int j = 0; j < kNumJoints; ++j)
      for (int c = 0; c < 3; ++c) {
        EXPECT_FLOAT_EQ(row[3 * j + c], p.frames[t][j][c]);
        EXPECT_NEAR(row[kVelocitiesOffset + 3 * j + c], p.frames[t + 1][j][c] - p.frames[t][j][c], 1e-6f);
      }
  }
  auto rotations = rotations_from_features(f);
  for (int t = 0; t < 39; ++t)
    for (int j = 1; j < kNumJoints; ++j) EXPECT_GT(std::abs(glm::dot(rotations[t][j], m.rotations[t][j])), 1 - 1e-5f);
  JointMotion back = positions_from_features(f, 30.0f);
  EXPECT_EQ(back.num_frames(), 39);
}

TEST(Features, RootRelativeViewTakesOutTravelAndInvertsExactly) {
  RotationMotion m = random_motion(40, 6);
  FloatArray f = features_from_rotations(m);
  FloatArray rel = f;
  to_root_relative(rel);
  JointMotion p = forward_kinematics(m);
  for (int t = 0; t < 39; ++t) {
    const float* row = rel.row(t);
    EXPECT_FLOAT_EQ(row[0], p.frames[t][0].x);  // the pelvis keeps its place
    for (int j = 1; j < kNumJoints; ++j) {
      EXPECT_NEAR(row[3 * j], p.frames[t][j].x - p.frames[t][0].x, 1e-5f);
      EXPECT_FLOAT_EQ(row[3 * j + 1], p.frames[t][j].y);  // heights stay
      EXPECT_NEAR(row[3 * j + 2], p.frames[t][j].z - p.frames[t][0].z, 1e-5f);
      const float pelvis_vz = p.frames[t + 1][0].z - p.frames[t][0].z;
      EXPECT_NEAR(row[kVelocitiesOffset + 3 * j + 2], p.frames[t + 1][j].z - p.frames[t][j].z - pelvis_vz, 1e-5f);
    }
    for (int k = kRotationsOffset; k < kFeatureDim; ++k) EXPECT_EQ(row[k], f.row(t)[k]);
  }
  from_root_relative(rel);
  for (size_t i = 0; i < f.data.size(); ++i) EXPECT_NEAR(rel.data[i], f.data[i], 1e-5f);
  // A person carried 5 m further is the same person in this view, but for the pelvis.
  FloatArray moved = f;
  for (int64_t t = 0; t < moved.rows(); ++t)
    for (int j = 0; j < kNumJoints; ++j) moved.row(t)[3 * j] += 5.0f;
  to_root_relative(moved);
  FloatArray here = f;
  to_root_relative(here);
  for (int64_t t = 0; t < moved.rows(); ++t)
    for (int k = 3; k < kFeatureDim; ++k) EXPECT_NEAR(moved.row(t)[k], here.row(t)[k], 1e-5f);
}

TEST(Features, ContactsFollowTheInterHumanRule) {
  // A standing body with the left foot still and the right foot lifted and moving.
  Skeleton s = smpl_reference_skeleton();
  JointMotion m;
  for (int t = 0; t < 10; ++t) {
    auto p = s.rest_positions();
    for (int j : {kRightAnkle, kRightFoot}) p[j] += glm::vec3(0.0f, 0.0f, 0.05f * t);
    m.frames.push_back(p);
  }
  auto c = foot_contacts(m);
  ASSERT_EQ(c.size(), 9u);
  for (const auto& row : c) {
    EXPECT_EQ(row[0], 1.0f);  // left ankle at 8 cm < 12 cm, still
    EXPECT_EQ(row[1], 1.0f);  // left foot at 2 cm < 5 cm, still
    EXPECT_EQ(row[2], 0.0f);  // right moves 5 cm/frame: 0.0025 > 0.001
    EXPECT_EQ(row[3], 0.0f);
  }
  // Height alone breaks contact: lift the whole body 10 cm.
  for (auto& f : m.frames)
    for (auto& p : f) p.y += 0.1f;
  c = foot_contacts(m);
  EXPECT_EQ(c[0][0], 0.0f);
  EXPECT_EQ(c[0][1], 0.0f);
}

TEST(Features, FromPositionsReproducesRotationsFk) {
  RotationMotion m = random_motion(30, 6);
  JointMotion p = forward_kinematics(m);
  FloatArray f = features_from_positions(p);
  auto rotations = rotations_from_features(f);
  Skeleton est = estimate_skeleton(p);
  for (int t = 0; t < f.rows(); ++t) {
    auto local = rotations[t];
    local[0] = m.rotations[t][0];  // pelvis orientation is not stored
    auto fk = forward_kinematics(est, p.frames[t][0], local);
    for (int j = 0; j < kNumJoints; ++j) EXPECT_LT(glm::length(fk[j] - p.frames[t][j]), 2e-3f) << t << " " << j;
  }
}

TEST(Mirror, TwiceIsIdentityAndCommutesWithFk) {
  RotationMotion m = random_motion(30, 8);
  m.skeleton = smpl_reference_skeleton();
  JointMotion p = forward_kinematics(m);
  EXPECT_LT(max_joint_error(mirror(mirror(p)), p), 1e-6f);
  RotationMotion mm = mirror(mirror(m));
  for (int t = 0; t < m.num_frames(); ++t)
    for (int j = 0; j < kNumJoints; ++j) EXPECT_GT(std::abs(glm::dot(mm.rotations[t][j], m.rotations[t][j])), 1 - 1e-6f);
  EXPECT_LT(max_joint_error(forward_kinematics(mirror(m)), mirror(p)), 1e-5f);
  // Left wrist of the mirror is the reflected right wrist.
  auto mp = mirror(p);
  EXPECT_FLOAT_EQ(mp.frames[3][kLeftWrist].x, -p.frames[3][kRightWrist].x);

  FloatArray f = features_from_rotations(m);
  FloatArray ff = mirror_features(mirror_features(f));
  for (size_t i = 0; i < f.data.size(); ++i) EXPECT_NEAR(ff.data[i], f.data[i], 1e-5f);
  FloatArray fm = mirror_features(f);
  FloatArray of_mirror = features_from_rotations(mirror(m));
  for (size_t i = 0; i < f.data.size(); ++i) EXPECT_NEAR(fm.data[i], of_mirror.data[i], 1e-4f) << i % kFeatureDim;
}

TEST(Mirror, CaptionWordsSwap) {
  EXPECT_EQ(mirror_caption("A person waves the left hand, then turns Right."),
            "A person waves the right hand, then turns Left.");
  EXPECT_EQ(mirror_caption("spins clockwise"), "spins counterclockwise");
  EXPECT_EQ(mirror_caption("leftover bright"), "leftover bright");
  EXPECT_EQ(mirror_caption(mirror_caption("kicks with the LEFT leg to the right")), "kicks with the LEFT leg to the right");
}

TEST(Resample, KeepsDurationAndInterpolates) {
  JointMotion m;
  m.fps = 20.0f;
  for (int t = 0; t < 21; ++t) {
    JointPositions p{};
    for (int j = 0; j < kNumJoints; ++j) p[j] = glm::vec3(0.1f * t, 1.0f, 0.0f);
    m.frames.push_back(p);
  }
  JointMotion r = resample(m, 30.0f);
  EXPECT_EQ(r.num_frames(), 31);  // one second at 30 fps
  for (int k = 0; k < r.num_frames(); ++k) EXPECT_NEAR(r.frames[k][5].x, 0.1f * k * 20.0f / 30.0f, 1e-5f);
  JointMotion back = resample(r, 20.0f);
  EXPECT_EQ(back.num_frames(), 21);
  EXPECT_LT(max_joint_error(back, m), 1e-5f);
  RotationMotion rm = random_motion(31, 9);
  RotationMotion rr = resample(rm, 60.0f);
  EXPECT_EQ(rr.num_frames(), 61);
  for (int j = 0; j < kNumJoints; ++j) EXPECT_GT(std::abs(glm::dot(rr.rotations[20][j], rm.rotations[10][j])), 1 - 1e-6f);
}

TEST(Canonicalize, FloorOriginAndFacing) {
  RotationMotion m = random_motion(20, 10, 0.3f);
  JointMotion p = transform(forward_kinematics(m), glm::angleAxis(1.2f, glm::vec3(0, 1, 0)), {3.0f, 0.5f, -2.0f});
  JointMotion c = canonicalize(p);
  float floor = 1e9f;
  for (const auto& f : c.frames)
    for (const auto& q : f) floor = std::min(floor, q.y);
  EXPECT_NEAR(floor, 0.0f, 1e-5f);
  EXPECT_NEAR(c.frames[0][0].x, 0.0f, 1e-5f);
  EXPECT_NEAR(c.frames[0][0].z, 0.0f, 1e-5f);
  glm::vec3 f = facing_direction(c.frames[0]);
  EXPECT_NEAR(f.z, 1.0f, 1e-5f);
  FloatArray h = humanml3d_features(c);
  EXPECT_EQ(h.shape[1], kHumanML3DFeatureDim);
  EXPECT_NEAR(h.row(0)[3], c.frames[0][0].y, 1e-6f);
}

TEST(Resample, KeepingBonesPreservesLengthsAndSharedFrames) {
  RotationMotion truth = random_motion(41, 11, 1.2f);
  JointMotion p = forward_kinematics(truth);
  JointMotion r = resample_keeping_bones(p, 45.0f);  // 1.5x: every other output frame is a source frame
  EXPECT_EQ(r.num_frames(), 61);
  const auto& parents = smpl_parents();
  for (const auto& f : r.frames)
    for (int j = 1; j < kNumJoints; ++j)
      EXPECT_NEAR(glm::length(f[j] - f[parents[j]]), truth.skeleton.bone_length(j), 1e-4f);
  for (int k = 0; k < r.num_frames(); k += 3)
    for (int j = 0; j < kNumJoints; ++j) EXPECT_LT(glm::length(r.frames[k][j] - p.frames[k * 2 / 3][j]), 1e-4f);
  // Linear interpolation, by contrast, shortens the fast-rotating bones.
  JointMotion linear = resample(p, 45.0f);
  float worst = 0.0f;
  for (const auto& f : linear.frames)
    for (int j = 1; j < kNumJoints; ++j)
      worst = std::max(worst, std::abs(glm::length(f[j] - f[parents[j]]) - truth.skeleton.bone_length(j)));
  EXPECT_GT(worst, 1e-4f);
}
