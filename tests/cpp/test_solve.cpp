// Rotation solving and foot locking, measured on clips of the synthetic
// corpus, whose true joint rotations are known: FK of the solved rotations
// returns the joints, bone lengths stay the skeleton's, hemispheres are
// continuous, twist error against the truth is bounded, hints fix what
// positions leave open, foot locking removes sliding without pops, bad input
// is refused with a message.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <random>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <glm/geometric.hpp>
#include <glm/gtx/quaternion.hpp>

#include "umf/core/choreography.h"
#include "umf/core/error.h"
#include "umf/core/features.h"
#include "umf/retarget/foot_lock.h"
#include "umf/retarget/kinematics.h"

namespace umf {
namespace {

constexpr double kDeg = 180.0 / 3.14159265358979;
constexpr int kFootJoints[4] = {kLeftAnkle, kLeftFoot, kRightAnkle, kRightFoot};
constexpr int kLeafJoints[5] = {kLeftFoot, kRightFoot, kHead, kLeftWrist, kRightWrist};

// Corpus clips with their true rotations (random one-to-three action sequences).
const std::vector<RotationMotion>& corpus_clips() {
  static const std::vector<RotationMotion> clips = [] {
    std::vector<RotationMotion> out;
    for (uint64_t seed = 200; seed < 216; ++seed) out.push_back(generate_single_clip(seed).motion);
    return out;
  }();
  return clips;
}

// The child whose direction a joint's rotation sets, -1 for leaves and
// branching joints (pelvis, chest).
int aimed_child(int j) {
  int child = -1, count = 0;
  for (int c = 1; c < kNumJoints; ++c)
    if (smpl_parents()[c] == j && count++ == 0) child = c;
  return count == 1 ? child : -1;
}

struct Stats {
  std::vector<double> values;
  double mean() const {
    double s = 0.0;
    for (double v : values) s += v;
    return values.empty() ? 0.0 : s / values.size();
  }
  double percentile(double p) const {
    if (values.empty()) return 0.0;
    std::vector<double> v = values;
    size_t k = std::min(v.size() - 1, static_cast<size_t>(p * (v.size() - 1) + 0.5));
    std::nth_element(v.begin(), v.begin() + k, v.end());
    return v[k];
  }
  double max() const { return values.empty() ? 0.0 : *std::max_element(values.begin(), values.end()); }
};

// Joint position errors (m) of every joint of every frame.
void add_joint_errors(const JointMotion& a, const JointMotion& b, Stats& s) {
  for (size_t t = 0; t < a.frames.size(); ++t)
    for (int j = 0; j < kNumJoints; ++j) s.values.push_back(glm::length(a.frames[t][j] - b.frames[t][j]));
}

// Angle (degrees) between the true and the solved local rotation about the
// bone axis `axis` (the joint's child offset), or the whole angle when the
// axis is zero.
double rotation_error_deg(const glm::quat& truth, const glm::quat& solved, const glm::vec3& axis) {
  glm::quat d = glm::inverse(truth) * solved;
  if (d.w < 0.0f) d = -d;
  if (glm::length(axis) == 0.0f) return 2.0 * std::acos(std::min(1.0, static_cast<double>(d.w))) * kDeg;
  float along = glm::dot(glm::vec3(d.x, d.y, d.z), glm::normalize(axis));
  return 2.0 * std::atan2(std::abs(along), std::abs(d.w)) * kDeg;
}

// Twist errors of every joint whose child direction is set by its rotation.
void add_twist_errors(const RotationMotion& truth, const RotationMotion& solved, Stats& s) {
  for (int t = 0; t < truth.num_frames(); ++t)
    for (int j = 1; j < kNumJoints; ++j) {
      int c = aimed_child(j);
      if (c < 0) continue;
      s.values.push_back(rotation_error_deg(truth.rotations[t][j], solved.rotations[t][j], truth.skeleton.offsets[c]));
    }
}

void add_leaf_errors(const RotationMotion& truth, const RotationMotion& solved, Stats& s) {
  for (int t = 0; t < truth.num_frames(); ++t)
    for (int j : kLeafJoints) s.values.push_back(rotation_error_deg(truth.rotations[t][j], solved.rotations[t][j], {}));
}

// Horizontal travel of a foot joint per contact row (m/frame), the way
// `umf data check` measures it: contact row t covers frames t -> t + 1.
struct Sliding {
  double sum = 0.0;
  long rows = 0;
  double per_frame() const { return rows > 0 ? sum / rows : 0.0; }
};
void add_sliding(const JointMotion& m, const std::vector<std::array<float, 4>>& contacts, Sliding& s) {
  for (size_t t = 0; t + 1 < m.frames.size() && t < contacts.size(); ++t)
    for (int c = 0; c < 4; ++c) {
      if (contacts[t][c] < 0.5f) continue;
      glm::vec3 d = m.frames[t + 1][kFootJoints[c]] - m.frames[t][kFootJoints[c]];
      s.sum += std::sqrt(d.x * d.x + d.z * d.z);
      ++s.rows;
    }
}

// Largest growth of any joint's per-frame displacement from motion a to b:
// a pop added by b.
double max_added_jump(const JointMotion& a, const JointMotion& b) {
  double worst = 0.0;
  for (size_t t = 1; t < a.frames.size(); ++t)
    for (int j = 0; j < kNumJoints; ++j)
      worst = std::max(worst, static_cast<double>(glm::length(b.frames[t][j] - b.frames[t - 1][j]) -
                                                  glm::length(a.frames[t][j] - a.frames[t - 1][j])));
  return worst;
}

// Largest per-frame displacement of any joint.
double max_jump(const JointMotion& m) {
  double worst = 0.0;
  for (size_t t = 1; t < m.frames.size(); ++t)
    for (int j = 0; j < kNumJoints; ++j)
      worst = std::max(worst, static_cast<double>(glm::length(m.frames[t][j] - m.frames[t - 1][j])));
  return worst;
}

double worst_bone_error(const RotationMotion& m) {
  JointMotion fk = forward_kinematics(m);
  double worst = 0.0;
  for (const auto& f : fk.frames)
    for (int j = 1; j < kNumJoints; ++j)
      worst = std::max(worst, std::abs(static_cast<double>(glm::length(f[j] - f[smpl_parents()[j]])) -
                                       m.skeleton.bone_length(j)));
  return worst;
}

bool hemispheres_continuous(const RotationMotion& m) {
  for (int t = 1; t < m.num_frames(); ++t)
    for (int j = 0; j < kNumJoints; ++j)
      if (glm::dot(m.rotations[t][j], m.rotations[t - 1][j]) < 0.0f) return false;
  return true;
}

glm::quat random_rotation(std::mt19937& rng, float max_angle) {
  std::normal_distribution<float> n(0.0f, 1.0f);
  std::uniform_real_distribution<float> u(0.0f, max_angle);
  glm::vec3 axis = glm::normalize(glm::vec3(n(rng), n(rng), n(rng)));
  return glm::angleAxis(u(rng), axis);
}

// What a model predicts: the true local rotations, each off by up to max_angle.
std::vector<JointRotations> noisy_hints(const RotationMotion& truth, unsigned seed, float max_angle) {
  std::mt19937 rng(seed);
  std::vector<JointRotations> hints = truth.rotations;
  for (auto& frame : hints)
    for (auto& q : frame) q = glm::normalize(q * random_rotation(rng, max_angle));
  return hints;
}

// A generator's output: white jitter of `jitter` m plus a smooth drift of
// each joint (two sinusoids of `drift` m), the way generated feet skate.
JointMotion noisy_joints(const JointMotion& clean, unsigned seed, float jitter, float drift) {
  std::mt19937 rng(seed);
  std::normal_distribution<float> n(0.0f, 1.0f);
  std::uniform_real_distribution<float> phase(0.0f, 6.2831853f), freq(0.4f, 1.2f);
  JointMotion out = clean;
  for (int j = 0; j < kNumJoints; ++j) {
    glm::vec3 p1(phase(rng), phase(rng), phase(rng)), p2(phase(rng), phase(rng), phase(rng));
    float f1 = freq(rng), f2 = freq(rng) * 1.7f;
    for (int t = 0; t < out.num_frames(); ++t) {
      float s = 6.2831853f * t / clean.fps;
      glm::vec3 d(std::sin(f1 * s + p1.x) + std::sin(f2 * s + p2.x), std::sin(f1 * s + p1.y) + std::sin(f2 * s + p2.y),
                  std::sin(f1 * s + p1.z) + std::sin(f2 * s + p2.z));
      out.frames[t][j] += 0.5f * drift * d + jitter * glm::vec3(n(rng), n(rng), n(rng));
    }
  }
  return out;
}

SolveOptions unsmoothed() {
  SolveOptions o;
  o.smoothing = 0.0f;
  return o;
}

TEST(SolveRotations, FkReturnsTheCorpusJointsWithExactBones) {
  Stats exact, smoothed;
  for (const auto& truth : corpus_clips()) {
    JointMotion joints = forward_kinematics(truth);
    RotationMotion solved = solve_rotations(joints, truth.skeleton, unsmoothed());
    add_joint_errors(joints, forward_kinematics(solved), exact);
    EXPECT_LT(worst_bone_error(solved), 1e-5);
    EXPECT_TRUE(hemispheres_continuous(solved));
    RotationMotion light = solve_rotations(joints, truth.skeleton);  // default light smoothing
    add_joint_errors(joints, forward_kinematics(light), smoothed);
    EXPECT_LT(worst_bone_error(light), 1e-5);
    EXPECT_TRUE(hemispheres_continuous(light));
  }
  std::printf("joint error, no smoothing:      mean %.4f cm, p95 %.4f cm, max %.4f cm\n", 100 * exact.mean(),
              100 * exact.percentile(0.95), 100 * exact.max());
  std::printf("joint error, default smoothing: mean %.4f cm, p95 %.4f cm, max %.4f cm\n", 100 * smoothed.mean(),
              100 * smoothed.percentile(0.95), 100 * smoothed.max());
  EXPECT_LT(exact.mean(), 1e-4);
  EXPECT_LT(exact.max(), 1e-3);
  EXPECT_LT(smoothed.mean(), 5e-3);
}

TEST(SolveRotations, EstimatedSkeletonOnNoisyJointsStaysClose) {
  Stats err;
  for (size_t k = 0; k < 6; ++k) {
    const auto& truth = corpus_clips()[k];
    JointMotion clean = forward_kinematics(truth);
    JointMotion noisy = noisy_joints(clean, 10 + k, 0.005f, 0.01f);
    Skeleton skeleton = estimate_skeleton(noisy);
    RotationMotion solved = solve_rotations(noisy, skeleton);
    EXPECT_LT(worst_bone_error(solved), 1e-5);
    EXPECT_TRUE(hemispheres_continuous(solved));
    add_joint_errors(noisy, forward_kinematics(solved), err);
  }
  std::printf("noisy joints (0.5 cm jitter, 1 cm drift) on the estimated skeleton: mean %.3f cm, p95 %.3f cm\n",
              100 * err.mean(), 100 * err.percentile(0.95));
  EXPECT_LT(err.mean(), 0.02);
}

// On noisy joints the pelvis's rotation is the least-squares fit of its three
// children (hips and spine), not merely near it: at the solved rotation the
// fit's gradient, the torque sum(R o_i x p_i) of the rest offsets turned onto
// the observed ones, vanishes up to float rounding. (The fixed-point iteration
// used before stopped 1e-5 rad short: a relative torque of 1e-5.)
TEST(SolveRotations, BranchingJointsAreTheLeastSquaresFit) {
  double worst = 0.0;
  for (size_t k = 0; k < 4; ++k) {
    const auto& truth = corpus_clips()[k];
    JointMotion noisy = noisy_joints(forward_kinematics(truth), 40 + k, 0.01f, 0.0f);
    RotationMotion solved = solve_rotations(noisy, truth.skeleton, unsmoothed());
    for (int t = 0; t < noisy.num_frames(); ++t) {
      const JointPositions& p = noisy.frames[t];
      const glm::quat pelvis = solved.rotations[t][kPelvis];
      glm::dvec3 torque(0.0);
      double scale = 0.0;
      for (int child : {kLeftHip, kRightHip, kSpine1}) {
        const glm::vec3 r = pelvis * truth.skeleton.offsets[child], o = p[child] - p[kPelvis];
        torque += glm::dvec3(glm::cross(r, o));
        scale += glm::length(r) * glm::length(o);
      }
      worst = std::max(worst, glm::length(torque) / scale);
    }
  }
  std::printf("pelvis fit: largest relative torque left %.2e\n", worst);
  EXPECT_LT(worst, 2e-6);
}

TEST(SolveRotations, TwistErrorAgainstTrueRotationsIsBounded) {
  Stats none, noisy, exact;
  std::vector<Stats> per_joint(kNumJoints);
  unsigned seed = 1;
  for (const auto& truth : corpus_clips()) {
    JointMotion joints = forward_kinematics(truth);
    RotationMotion solved = solve_rotations(joints, truth.skeleton, unsmoothed());
    add_twist_errors(truth, solved, none);
    for (int t = 0; t < truth.num_frames(); ++t)
      for (int j = 1; j < kNumJoints; ++j)
        if (aimed_child(j) >= 0)
          per_joint[j].values.push_back(rotation_error_deg(truth.rotations[t][j], solved.rotations[t][j],
                                                           truth.skeleton.offsets[aimed_child(j)]));
    SolveOptions hinted = unsmoothed();
    hinted.hints = noisy_hints(truth, seed++, 10.0f / static_cast<float>(kDeg));
    add_twist_errors(truth, solve_rotations(joints, truth.skeleton, hinted), noisy);
    hinted.hints = truth.rotations;
    add_twist_errors(truth, solve_rotations(joints, truth.skeleton, hinted), exact);
  }
  std::printf("twist error about the bone (deg): no hints mean %.2f p95 %.2f | hints off by <=10 deg mean %.2f p95 %.2f"
              " | exact hints mean %.3f p95 %.3f\n",
              none.mean(), none.percentile(0.95), noisy.mean(), noisy.percentile(0.95), exact.mean(),
              exact.percentile(0.95));
  for (int j = 1; j < kNumJoints; ++j)
    if (!per_joint[j].values.empty())
      std::printf("  %-15s no hints mean %6.2f p95 %6.2f max %6.2f\n", smpl_joint_names()[j].c_str(),
                  per_joint[j].mean(), per_joint[j].percentile(0.95), per_joint[j].max());
  EXPECT_LT(none.mean(), 3.0);
  EXPECT_LT(none.percentile(0.95), 12.0);
  EXPECT_LT(noisy.mean(), 4.0);
  EXPECT_LT(exact.mean(), 0.05);
  EXPECT_LT(exact.percentile(0.95), 0.1);
}

TEST(SolveRotations, HintsFixLeafJoints) {
  // The corpus keeps leaves at identity; give head, wrists and feet a moving
  // rotation of their own (positions do not change) so there is something to recover.
  Stats none, hinted;
  unsigned seed = 50;
  for (size_t k = 0; k < 8; ++k) {
    RotationMotion truth = corpus_clips()[k];
    std::mt19937 rng(seed++);
    for (int j : kLeafJoints) {
      glm::quat a = random_rotation(rng, 0.7f), b = random_rotation(rng, 0.7f);
      for (int t = 0; t < truth.num_frames(); ++t)
        truth.rotations[t][j] = glm::slerp(a, b, 0.5f + 0.5f * std::sin(0.15f * t));
    }
    JointMotion joints = forward_kinematics(truth);
    RotationMotion plain = solve_rotations(joints, truth.skeleton, unsmoothed());
    add_leaf_errors(truth, plain, none);
    SolveOptions options = unsmoothed();
    options.hints = noisy_hints(truth, seed++, 10.0f / static_cast<float>(kDeg));
    RotationMotion with_hints = solve_rotations(joints, truth.skeleton, options);
    add_leaf_errors(truth, with_hints, hinted);
    Stats fk;
    add_joint_errors(joints, forward_kinematics(with_hints), fk);
    EXPECT_LT(fk.max(), 1e-3);  // hints never move the joints
  }
  std::printf("leaf joints (head, wrists, feet) rotation error (deg): no hints mean %.2f p95 %.2f | hints mean %.2f"
              " p95 %.2f\n",
              none.mean(), none.percentile(0.95), hinted.mean(), hinted.percentile(0.95));
  EXPECT_LT(hinted.mean(), 0.5 * none.mean());
  EXPECT_LT(hinted.percentile(0.95), 11.0);
}

constexpr int kLimbEnds[4] = {kLeftAnkle, kRightAnkle, kLeftWrist, kRightWrist};
constexpr int kLimbMiddles[4] = {kLeftKnee, kRightKnee, kLeftElbow, kRightElbow};

SolveOptions reaching() {
  SolveOptions o = unsmoothed();
  o.reach_limb_ends = true;
  return o;
}

// Errors (m) of the limb ends (ankles, wrists) against the observed joints.
void add_limb_end_errors(const JointMotion& observed, const JointMotion& solved, Stats& s) {
  for (size_t t = 0; t < observed.frames.size(); ++t)
    for (int j : kLimbEnds) s.values.push_back(glm::length(observed.frames[t][j] - solved.frames[t][j]));
}

// Also with every joint turned up to 20 degrees about a random axis, so knees
// and elbows bend sideways and against their hinges: joints that fit the
// skeleton are reached where they are, whatever the bend.
TEST(SolveRotations, ReachingLimbEndsKeepsExactJointsExact) {
  Stats err;
  std::vector<RotationMotion> clips = corpus_clips();
  std::mt19937 rng(5);
  for (size_t k = 0; k < 8; ++k) {
    RotationMotion bent = corpus_clips()[k];
    for (auto& frame : bent.rotations)
      for (int j = 1; j < kNumJoints; ++j) frame[j] = glm::normalize(frame[j] * random_rotation(rng, 0.35f));
    clips.push_back(bent);
  }
  for (const auto& truth : clips) {
    JointMotion joints = forward_kinematics(truth);
    RotationMotion solved = solve_rotations(joints, truth.skeleton, reaching());
    add_joint_errors(joints, forward_kinematics(solved), err);
    EXPECT_LT(worst_bone_error(solved), 1e-5);
    EXPECT_TRUE(hemispheres_continuous(solved));
  }
  std::printf("joint error with reach_limb_ends on exact bones: mean %.4f cm, max %.4f cm\n", 100 * err.mean(),
              100 * err.max());
  EXPECT_LT(err.mean(), 1e-4);
  EXPECT_LT(err.max(), 1e-3);
}

// A model's joints on a true skeleton: every knee and elbow is displaced (a
// smooth drift of up to ~8 cm), so the upper and lower bones stretch and
// shrink while the ends stay where the limb can reach them. Aiming each bone
// alone carries the length errors down to the ankles and wrists; reaching
// puts them back where the joints are.
TEST(SolveRotations, ReachingLimbEndsPutsAnklesAndWristsWhereStretchedJointsAre) {
  Stats aimed, reached, middle_shift;
  unsigned seed = 90;
  for (size_t k = 0; k < 8; ++k) {
    const auto& truth = corpus_clips()[k];
    JointMotion joints = forward_kinematics(truth);
    const JointMotion drifted = noisy_joints(joints, seed++, 0.0f, 0.04f);
    for (int t = 0; t < joints.num_frames(); ++t)
      for (int j : kLimbMiddles) joints.frames[t][j] = drifted.frames[t][j];
    add_limb_end_errors(joints, forward_kinematics(solve_rotations(joints, truth.skeleton, unsmoothed())), aimed);
    RotationMotion solved = solve_rotations(joints, truth.skeleton, reaching());
    const JointMotion fk = forward_kinematics(solved);
    add_limb_end_errors(joints, fk, reached);
    EXPECT_LT(worst_bone_error(solved), 1e-5);
    EXPECT_TRUE(hemispheres_continuous(solved));
    // The knees and elbows go where the bones put them, near the displaced ones.
    for (int t = 0; t < joints.num_frames(); ++t)
      for (int j : kLimbMiddles) middle_shift.values.push_back(glm::length(fk.frames[t][j] - joints.frames[t][j]));
  }
  std::printf("ankle and wrist error with stretched limbs (cm): aimed mean %.2f p95 %.2f | reached mean %.3f p95 %.3f"
              " max %.3f | knee and elbow shift mean %.2f\n",
              100 * aimed.mean(), 100 * aimed.percentile(0.95), 100 * reached.mean(), 100 * reached.percentile(0.95),
              100 * reached.max(), 100 * middle_shift.mean());
  EXPECT_GT(aimed.mean(), 0.005);
  EXPECT_LT(reached.percentile(0.95), 0.002);
  EXPECT_LT(reached.mean(), 0.1 * aimed.mean());
  EXPECT_LT(middle_shift.mean(), 0.08);
}

// Ends beyond the limb's reach (the observed leg and arm longer than the
// skeleton's) are approached smoothly: no NaN, no pops, never past full length.
TEST(SolveRotations, ReachingLimbEndsBeyondReachEasesWithoutPops) {
  const auto& truth = corpus_clips()[0];
  JointMotion joints = forward_kinematics(truth);
  const JointMotion plain = forward_kinematics(solve_rotations(joints, truth.skeleton, unsmoothed()));
  const int roots[4] = {kLeftHip, kRightHip, kLeftShoulder, kRightShoulder};
  for (int t = 0; t < joints.num_frames(); ++t)
    for (int i = 0; i < 4; ++i) {
      const float stretch = 0.06f * (0.5f + 0.5f * std::sin(0.2f * t));  // 0 .. 6 cm too far
      glm::vec3& end = joints.frames[t][kLimbEnds[i]];
      end += stretch * glm::normalize(end - joints.frames[t][roots[i]]);
    }
  RotationMotion solved = solve_rotations(joints, truth.skeleton, reaching());
  const JointMotion fk = forward_kinematics(solved);
  EXPECT_LT(worst_bone_error(solved), 1e-5);
  for (int t = 0; t < fk.num_frames(); ++t)
    for (int i = 0; i < 4; ++i) {
      const glm::vec3 end = fk.frames[t][kLimbEnds[i]];
      ASSERT_TRUE(std::isfinite(end.x) && std::isfinite(end.y) && std::isfinite(end.z));
      const int middle = kLimbMiddles[i];
      const float full = truth.skeleton.bone_length(middle) + truth.skeleton.bone_length(kLimbEnds[i]);
      EXPECT_LE(glm::length(end - fk.frames[t][roots[i]]), full + 1e-4f);
    }
  // A pop is a joint's per-frame step growing well beyond the plain solve's.
  EXPECT_LT(max_added_jump(plain, fk), 0.02);
}

TEST(SolveRotations, SmoothingRemovesJitterWithoutLag) {
  Stats raw, smooth;
  double along = 0.0, speed = 0.0;
  for (size_t k = 0; k < 6; ++k) {
    const auto& truth = corpus_clips()[k];
    JointMotion clean = forward_kinematics(truth);
    JointMotion noisy = noisy_joints(clean, 30 + k, 0.008f, 0.0f);
    add_joint_errors(clean, forward_kinematics(solve_rotations(noisy, truth.skeleton, unsmoothed())), raw);
    add_joint_errors(clean, forward_kinematics(solve_rotations(noisy, truth.skeleton)), smooth);
    // Lag in frames of the smoothed clean motion: a copy delayed by d frames
    // is off by -d times the velocity.
    JointMotion smoothed = forward_kinematics(solve_rotations(clean, truth.skeleton));
    for (int t = 1; t + 1 < clean.num_frames(); ++t)
      for (int j = 0; j < kNumJoints; ++j) {
        glm::vec3 v = 0.5f * (clean.frames[t + 1][j] - clean.frames[t - 1][j]);
        along += glm::dot(smoothed.frames[t][j] - clean.frames[t][j], v);
        speed += glm::dot(v, v);
      }
  }
  double lag = -along / speed;
  std::printf("error to the clean joints with 0.8 cm jitter: no smoothing %.3f cm, default smoothing %.3f cm;"
              " lag %.4f frames\n",
              100 * raw.mean(), 100 * smooth.mean(), lag);
  EXPECT_LT(smooth.mean(), raw.mean());
  EXPECT_LT(std::abs(lag), 0.02);
}

struct LockCase {
  double own = 0, before = 0, after = 0;  // sliding, m per contact row
  double jump_before = 0, jump_after = 0;
  double added_jump = 0;  // largest growth of a joint's per-frame step
  double mean_change = 0;  // mean joint displacement made by locking
};

// Truth contacts (the corpus's own rule on the clean joints) stand in for
// the model's predicted ones.
LockCase lock_case(float jitter, float drift, bool detect) {
  Sliding own, before, after;
  Stats change;
  LockCase out;
  unsigned seed = 70;
  for (const auto& truth : corpus_clips()) {
    JointMotion clean = forward_kinematics(truth);
    auto contacts = foot_contacts(clean);  // T - 1 rows
    add_sliding(clean, contacts, own);
    JointMotion noisy = noisy_joints(clean, seed++, jitter, drift);
    RotationMotion solved = solve_rotations(noisy, estimate_skeleton(noisy));
    JointMotion solved_fk = forward_kinematics(solved);
    RotationMotion locked = solved;
    lock_feet(locked, detect ? std::vector<std::array<float, 4>>{} : contacts);
    JointMotion locked_fk = forward_kinematics(locked);
    EXPECT_LT(worst_bone_error(locked), 1e-5);
    EXPECT_TRUE(hemispheres_continuous(locked));
    const auto& measured = detect ? detect_foot_contacts(solved_fk) : contacts;
    add_sliding(solved_fk, measured, before);
    add_sliding(locked_fk, measured, after);
    out.jump_before = std::max(out.jump_before, max_jump(solved_fk));
    out.jump_after = std::max(out.jump_after, max_jump(locked_fk));
    out.added_jump = std::max(out.added_jump, max_added_jump(solved_fk, locked_fk));
    add_joint_errors(solved_fk, locked_fk, change);
    for (const auto& f : locked_fk.frames)
      for (int j : kFootJoints) EXPECT_GT(f[j].y, -0.02f);
  }
  out.own = own.per_frame();
  out.before = before.per_frame();
  out.after = after.per_frame();
  out.mean_change = change.mean();
  std::printf("foot sliding (cm/contact frame): corpus own %.3f | solved input %.3f | locked %.4f;"
              " max joint jump %.2f -> %.2f cm, largest added step %.2f cm, mean joint change %.2f cm\n",
              100 * out.own, 100 * out.before, 100 * out.after, 100 * out.jump_before, 100 * out.jump_after,
              100 * out.added_jump, 100 * out.mean_change);
  return out;
}

TEST(FootLock, RemovesSlidingOfNoisyInput) {
  LockCase c = lock_case(0.005f, 0.02f, false);
  EXPECT_GT(c.before, 5.0 * c.own);  // the noise does make the feet slide
  EXPECT_LE(c.after, c.own);
  EXPECT_LE(c.after, 0.00074);  // the corpus's own figure, 0.074 cm/frame
  EXPECT_LT(c.jump_after, 1.1 * c.jump_before + 0.005);
}

TEST(FootLock, NoPopsOnSmoothSkatingInput) {
  // Smooth drift only: any pop from locking would stand out.
  LockCase c = lock_case(0.0f, 0.03f, false);
  EXPECT_LE(c.after, c.own);
  EXPECT_LT(c.jump_after, 1.1 * c.jump_before + 0.005);
}

TEST(FootLock, BarelyChangesCleanMotion) {
  // The corpus's own motion already plants its feet: locking keeps that and
  // adds no visible step anywhere.
  LockCase c = lock_case(0.0f, 0.0f, false);
  EXPECT_LE(c.after, c.own);
  EXPECT_LT(c.mean_change, 0.005);
  EXPECT_LT(c.jump_after, c.jump_before + 0.005);
  // Where a contact run begins with the foot still settling (the contact rule
  // allows 3 cm/frame) the knee takes up the difference: a few cm at most.
  EXPECT_LT(c.added_jump, 0.06);
}

TEST(FootLock, DetectsContactsWhenNoneAreGiven) {
  LockCase c = lock_case(0.0f, 0.02f, true);
  EXPECT_LT(c.after, 0.25 * c.before);
}

TEST(FootLock, PlantsAtTheRunMeanOnTheFloorAndLeavesOtherFramesAlone) {
  // Pose a clip below the floor: planted joints come up to it.
  RotationMotion m = corpus_clips()[0];
  for (auto& r : m.root_positions) r.y -= 0.05f;
  JointMotion before = forward_kinematics(m);
  std::vector<std::array<float, 4>> contacts(m.num_frames(), std::array<float, 4>{0, 0, 0, 0});
  for (int t = 10; t < 20; ++t) contacts[t] = {1, 1, 0, 0};
  FootLockOptions options;
  lock_feet(m, contacts, options);
  JointMotion after = forward_kinematics(m);
  for (int t = 10; t <= 20; ++t) {
    EXPECT_LT(glm::length(after.frames[t][kLeftFoot] - after.frames[10][kLeftFoot]), 1e-4f) << t;
    EXPECT_GE(after.frames[t][kLeftFoot].y, options.floor_height - 1e-4f);
  }
  // Frames beyond the fade and the other leg are untouched.
  for (int t : {0, 5, 26, 35})
    for (int j = 0; j < kNumJoints; ++j) EXPECT_LT(glm::length(after.frames[t][j] - before.frames[t][j]), 1e-5f);
  for (int t = 0; t < m.num_frames(); ++t)
    EXPECT_LT(glm::length(after.frames[t][kRightFoot] - before.frames[t][kRightFoot]), 1e-5f);
}

// A decoder that loses the steps marks the feet in contact while the whole
// body glides, or while a foot is in the air. Pinning would drag the leg out
// straight or undo the kick; locking leaves such feet alone, and still plants
// a real contact in the same clip.
TEST(FootLock, LeavesGlidingAndRaisedFeetAlone) {
  for (float speed : {1.0f, 0.5f}) {
    RotationMotion m = corpus_clips()[0];
    for (int t = 0; t < m.num_frames(); ++t) m.root_positions[t].z += speed * t / m.fps;
    const JointMotion before = forward_kinematics(m);
    const std::vector<std::array<float, 4>> contacts(m.num_frames(), std::array<float, 4>{1, 1, 1, 1});
    lock_feet(m, contacts);
    const JointMotion after = forward_kinematics(m);
    double change = 0.0;
    for (int t = 0; t < m.num_frames(); ++t)
      for (int j = 0; j < kNumJoints; ++j) change = std::max(change, double(glm::length(after.frames[t][j] - before.frames[t][j])));
    EXPECT_LT(change, 1e-5) << speed << " m/s over " << m.num_frames() / m.fps << " s";
  }
  RotationMotion airborne = corpus_clips()[0];
  for (int t = 10; t <= 20; ++t) airborne.root_positions[t].y += 0.3f;
  const JointMotion up = forward_kinematics(airborne);
  std::vector<std::array<float, 4>> in_the_air(airborne.num_frames(), std::array<float, 4>{0, 0, 0, 0});
  for (int t = 12; t < 18; ++t) in_the_air[t] = {1, 1, 1, 1};
  lock_feet(airborne, in_the_air);
  const JointMotion still_up = forward_kinematics(airborne);
  for (int t = 0; t < airborne.num_frames(); ++t)
    for (int j = 0; j < kNumJoints; ++j) EXPECT_LT(glm::length(still_up.frames[t][j] - up.frames[t][j]), 1e-5f) << t;

  // The same clip standing still with one short contact run: that run is planted.
  RotationMotion still = corpus_clips()[0];
  const glm::vec3 pelvis = still.root_positions[10];
  for (int t = 10; t <= 20; ++t) still.root_positions[t] = pelvis + glm::vec3(0.0f, 0.0f, 0.004f * (t - 10));
  std::vector<std::array<float, 4>> contacts(still.num_frames(), std::array<float, 4>{0, 0, 0, 0});
  for (int t = 10; t < 20; ++t) contacts[t] = {1, 1, 0, 0};
  lock_feet(still, contacts);
  const JointMotion planted = forward_kinematics(still);
  for (int t = 10; t <= 20; ++t)
    EXPECT_LT(glm::length(planted.frames[t][kLeftFoot] - planted.frames[10][kLeftFoot]), 1e-4f) << t;
}

// A dip below the floor is lifted out of it, eased in and out; the rest of
// the clip and a clip on the floor are left as they are.
TEST(FootLock, LiftAboveFloorRemovesADipSmoothly) {
  RotationMotion m = corpus_clips()[0];
  const RotationMotion untouched = m;
  lift_above_floor(m);
  for (int t = 0; t < m.num_frames(); ++t) EXPECT_EQ(m.root_positions[t], untouched.root_positions[t]) << t;

  for (int t = 20; t <= 30; ++t) m.root_positions[t].y -= 0.05f + 0.002f * (t - 20);
  const RotationMotion dipped = m;
  lift_above_floor(m);
  const JointMotion after = forward_kinematics(m);
  float lowest = 1.0f, largest_step = 0.0f;
  for (int t = 0; t < m.num_frames(); ++t) {
    for (const auto& p : after.frames[t]) lowest = std::min(lowest, p.y);
    if (t > 0) {
      const float lift = m.root_positions[t].y - dipped.root_positions[t].y;
      const float previous = m.root_positions[t - 1].y - dipped.root_positions[t - 1].y;
      largest_step = std::max(largest_step, std::abs(lift - previous));
    }
  }
  const int ease = static_cast<int>(std::lround(0.3f * m.fps));
  std::printf("lowest joint after the lift %.5f m, largest step of the lift %.4f m, ease %d frames\n", lowest,
              largest_step, ease);
  EXPECT_GE(lowest, -1e-5f);
  EXPECT_LT(largest_step, 0.025f);  // the dip itself is 0.05-0.07 m
  for (int t = 0; t < m.num_frames(); ++t)
    if (t < 20 - ease || t > 30 + ease) EXPECT_EQ(m.root_positions[t], dipped.root_positions[t]) << t;
  RotationMotion bad = m;
  EXPECT_THROW(lift_above_floor(bad, std::nanf("")), InvalidArgument);
  bad.fps = 0.0f;
  EXPECT_THROW(lift_above_floor(bad), InvalidArgument);
}

TEST(SolveAndLock, BadInputIsRefusedWithAMessage) {
  const auto& truth = corpus_clips()[0];
  JointMotion joints = forward_kinematics(truth);
  JointMotion broken = joints;
  broken.frames[7][kLeftKnee].y = std::nanf("");
  try {
    solve_rotations(broken, truth.skeleton);
    FAIL() << "NaN joint accepted";
  } catch (const DataError& e) {
    EXPECT_NE(std::string(e.what()).find("frame 7, joint left_knee"), std::string::npos) << e.what();
  }
  SolveOptions options;
  options.hints.resize(3);
  EXPECT_THROW(solve_rotations(joints, truth.skeleton, options), InvalidArgument);
  options.hints = truth.rotations;
  options.hints[4][kHead] = glm::quat(0, 0, 0, 0);
  EXPECT_THROW(solve_rotations(joints, truth.skeleton, options), DataError);
  options = SolveOptions{};
  options.smoothing = -1.0f;
  EXPECT_THROW(solve_rotations(joints, truth.skeleton, options), InvalidArgument);
  Skeleton flat = truth.skeleton;
  flat.offsets[kLeftElbow] = glm::vec3(0.0f);
  EXPECT_THROW(solve_rotations(joints, flat), InvalidArgument);

  RotationMotion m = truth;
  std::vector<std::array<float, 4>> contacts(m.num_frames() + 3, std::array<float, 4>{0, 0, 0, 0});
  try {
    lock_feet(m, contacts);
    FAIL() << "contacts of the wrong length accepted";
  } catch (const InvalidArgument& e) {
    EXPECT_NE(std::string(e.what()).find("contact rows"), std::string::npos) << e.what();
  }
  contacts.resize(m.num_frames());
  contacts[2][1] = std::nanf("");
  EXPECT_THROW(lock_feet(m, contacts), InvalidArgument);
  contacts.resize(m.num_frames() - 1, std::array<float, 4>{0, 0, 0, 0});
  contacts[2][1] = 1.0f;
  EXPECT_NO_THROW(lock_feet(m, contacts));  // T - 1 rows, as features give
}

// Solve + lock for 10 agents x 300 frames on one thread; median of 5 runs.
TEST(SolveAndLock, DISABLED_SolveBench) {
  struct Agent {
    JointMotion joints;
    std::vector<JointRotations> hints;
    std::vector<std::array<float, 4>> contacts;
  };
  std::vector<Agent> agents;
  for (uint64_t seed = 300; agents.size() < 10; ++seed) {
    RotationMotion truth = generate_single_clip(seed, 30.0f).motion;
    Agent a;
    JointMotion clean = forward_kinematics(truth);
    a.joints.fps = 30.0f;
    for (int t = 0; t < 300; ++t) {
      a.joints.frames.push_back(clean.frames[t % clean.num_frames()]);
      a.hints.push_back(truth.rotations[t % clean.num_frames()]);
    }
    a.joints = noisy_joints(a.joints, static_cast<unsigned>(seed), 0.005f, 0.01f);
    a.contacts = foot_contacts(a.joints);
    agents.push_back(std::move(a));
  }
  for (bool reach : {false, true}) {
    std::vector<double> ms;
    for (int run = 0; run < 5; ++run) {
      auto start = std::chrono::steady_clock::now();
      for (const auto& a : agents) {
        SolveOptions options;
        options.hints = a.hints;
        options.reach_limb_ends = reach;  // as generate and the exporters solve
        RotationMotion m = solve_rotations(a.joints, estimate_skeleton(a.joints), options);
        lock_feet(m, a.contacts);
      }
      ms.push_back(std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count());
    }
    std::sort(ms.begin(), ms.end());
    std::printf("solve%s + lock feet, 10 agents x 300 frames, one thread: median %.2f ms (min %.2f, max %.2f)\n",
                reach ? " with limb IK" : "", ms[2], ms[0], ms[4]);
  }
}

}  // namespace
}  // namespace umf
