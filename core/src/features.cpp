#include "umf/core/features.h"

#include <algorithm>
#include <cmath>

#include <glm/geometric.hpp>
#include <glm/gtx/quaternion.hpp>

#include "umf/core/error.h"

namespace umf {
namespace {

FloatArray make_rows(int64_t rows, int64_t cols) {
  FloatArray a;
  a.shape = {rows, cols};
  a.data.assign(static_cast<size_t>(rows * cols), 0.0f);
  return a;
}

void put(float* dst, const glm::vec3& v) {
  dst[0] = v.x;
  dst[1] = v.y;
  dst[2] = v.z;
}

// Rows shared by both feature paths: positions, velocities, contacts.
void fill_positions_and_contacts(const JointMotion& motion, const FootContactRule& rule, FloatArray& out) {
  auto contacts = foot_contacts(motion, rule);
  for (int t = 0; t + 1 < motion.num_frames(); ++t) {
    float* row = out.row(t);
    for (int j = 0; j < kNumJoints; ++j) {
      put(row + kPositionsOffset + 3 * j, motion.frames[t][j]);
      put(row + kVelocitiesOffset + 3 * j, motion.frames[t + 1][j] - motion.frames[t][j]);
    }
    for (int c = 0; c < 4; ++c) row[kContactsOffset + c] = contacts[t][c];
  }
}

void fill_rotations(const std::vector<JointRotations>& rotations, FloatArray& out) {
  for (int64_t t = 0; t < out.rows(); ++t) {
    float* row = out.row(t) + kRotationsOffset;
    for (int j = 1; j < kNumJoints; ++j) {
      auto six = rotation_to_6d(rotations[t][j]);
      std::copy(six.begin(), six.end(), row + 6 * (j - 1));
    }
  }
}

void require_frames(const JointMotion& motion) {
  if (motion.num_frames() < 2) throw InvalidArgument("a motion needs at least 2 frames to have velocities");
}

void require_features(const FloatArray& f, int64_t dim) {
  if (f.shape.size() != 2 || f.shape[1] != dim)
    throw InvalidArgument("feature matrix must be T x " + std::to_string(dim));
}

}  // namespace

std::vector<std::array<float, 4>> foot_contacts(const JointMotion& motion, const FootContactRule& rule) {
  std::vector<std::array<float, 4>> out;
  const int joints[4] = {kLeftFootJoints[0], kLeftFootJoints[1], kRightFootJoints[0], kRightFootJoints[1]};
  const float heights[4] = {rule.ankle_height, rule.foot_height, rule.ankle_height, rule.foot_height};
  for (int t = 0; t + 1 < motion.num_frames(); ++t) {
    std::array<float, 4> c{};
    for (int k = 0; k < 4; ++k) {
      glm::vec3 d = motion.frames[t + 1][joints[k]] - motion.frames[t][joints[k]];
      bool still = glm::dot(d, d) < rule.velocity_squared;
      bool low = motion.frames[t][joints[k]].y < heights[k];
      c[k] = still && low ? 1.0f : 0.0f;
    }
    out.push_back(c);
  }
  return out;
}

FloatArray features_from_rotations(const RotationMotion& motion, const FootContactRule& rule) {
  JointMotion positions = forward_kinematics(motion);
  require_frames(positions);
  FloatArray out = make_rows(positions.num_frames() - 1, kFeatureDim);
  fill_positions_and_contacts(positions, rule, out);
  fill_rotations(motion.rotations, out);
  return out;
}

FloatArray features_from_positions(const JointMotion& motion, const FootContactRule& rule) {
  require_frames(motion);
  RotationMotion solved = rotations_from_positions(motion, estimate_skeleton(motion));
  FloatArray out = make_rows(motion.num_frames() - 1, kFeatureDim);
  fill_positions_and_contacts(motion, rule, out);
  fill_rotations(solved.rotations, out);
  return out;
}

JointMotion positions_from_features(const FloatArray& features, float fps) {
  require_features(features, kFeatureDim);
  JointMotion m;
  m.fps = fps;
  m.frames.resize(static_cast<size_t>(features.rows()));
  for (int64_t t = 0; t < features.rows(); ++t) {
    const float* row = features.row(t) + kPositionsOffset;
    for (int j = 0; j < kNumJoints; ++j) m.frames[t][j] = {row[3 * j], row[3 * j + 1], row[3 * j + 2]};
  }
  return m;
}

std::vector<JointRotations> rotations_from_features(const FloatArray& features) {
  require_features(features, kFeatureDim);
  std::vector<JointRotations> out(static_cast<size_t>(features.rows()));
  for (int64_t t = 0; t < features.rows(); ++t) {
    const float* row = features.row(t) + kRotationsOffset;
    out[t][0] = glm::quat(1, 0, 0, 0);
    for (int j = 1; j < kNumJoints; ++j) out[t][j] = rotation_from_6d(row + 6 * (j - 1));
  }
  return out;
}

JointMotion canonicalize(const JointMotion& motion) {
  if (motion.frames.empty()) return motion;
  float floor = motion.frames[0][0].y;
  for (const auto& f : motion.frames)
    for (const auto& p : f) floor = std::min(floor, p.y);
  glm::vec3 origin(motion.frames[0][kPelvis].x, floor, motion.frames[0][kPelvis].z);
  glm::quat r = facing_to_z(motion.frames[0]);
  JointMotion out = motion;
  for (auto& f : out.frames)
    for (auto& p : f) p = r * (p - origin);
  return out;
}

FloatArray humanml3d_features(const JointMotion& motion) {
  require_frames(motion);
  const int T = motion.num_frames();
  std::vector<glm::quat> facing(T);
  for (int t = 0; t < T; ++t) facing[t] = facing_to_z(motion.frames[t]);
  RotationMotion solved = rotations_from_positions(motion, estimate_skeleton(motion));
  // HumanML3D's own thresholds (positions in metres at 20 fps).
  FootContactRule rule{0.002f, 3.0f, 2.0f};
  auto contacts = foot_contacts(motion, rule);

  FloatArray out = make_rows(T - 1, kHumanML3DFeatureDim);
  for (int t = 0; t + 1 < T; ++t) {
    float* row = out.row(t);
    const auto& p = motion.frames[t];
    glm::quat relative = facing[t + 1] * glm::inverse(facing[t]);
    if (relative.w < 0) relative = -relative;
    row[0] = std::asin(std::clamp(relative.y, -1.0f, 1.0f));
    glm::vec3 root_velocity = facing[t + 1] * (motion.frames[t + 1][kPelvis] - p[kPelvis]);
    row[1] = root_velocity.x;
    row[2] = root_velocity.z;
    row[3] = p[kPelvis].y;
    glm::vec3 root_xz(p[kPelvis].x, 0.0f, p[kPelvis].z);
    for (int j = 1; j < kNumJoints; ++j) put(row + 4 + 3 * (j - 1), facing[t] * (p[j] - root_xz));
    for (int j = 1; j < kNumJoints; ++j) {
      auto six = rotation_to_6d(solved.rotations[t][j]);
      std::copy(six.begin(), six.end(), row + 67 + 6 * (j - 1));
    }
    for (int j = 0; j < kNumJoints; ++j) put(row + 193 + 3 * j, facing[t] * (motion.frames[t + 1][j] - p[j]));
    for (int c = 0; c < 4; ++c) row[259 + c] = contacts[t][c];
  }
  return out;
}

namespace {
// sign +1: from the global layout to the root-relative view; -1: back.
void shift_by_pelvis(FloatArray& f, float sign) {
  if (f.row_size() != kFeatureDim) throw InvalidArgument("root-relative features need 262-d rows");
  for (int64_t t = 0; t < f.rows(); ++t) {
    float* row = f.row(t);
    for (int offset : {kPositionsOffset, kVelocitiesOffset}) {
      const float x = row[offset], z = row[offset + 2];
      for (int j = 1; j < kNumJoints; ++j) {
        row[offset + 3 * j] -= sign * x;
        row[offset + 3 * j + 2] -= sign * z;
      }
    }
  }
}
}  // namespace

void to_root_relative(FloatArray& f) { shift_by_pelvis(f, 1.0f); }
void from_root_relative(FloatArray& f) { shift_by_pelvis(f, -1.0f); }

void NormalizationStats::normalize(FloatArray& f) const {
  const int64_t d = f.row_size();
  if (static_cast<int64_t>(mean.size()) != d) throw InvalidArgument("normalisation statistics do not match the features");
  for (int64_t t = 0; t < f.rows(); ++t) {
    float* row = f.row(t);
    for (int64_t i = 0; i < d; ++i) row[i] = (row[i] - mean[i]) / std[i];
  }
}

void NormalizationStats::denormalize(FloatArray& f) const {
  const int64_t d = f.row_size();
  if (static_cast<int64_t>(mean.size()) != d) throw InvalidArgument("normalisation statistics do not match the features");
  for (int64_t t = 0; t < f.rows(); ++t) {
    float* row = f.row(t);
    for (int64_t i = 0; i < d; ++i) row[i] = row[i] * std[i] + mean[i];
  }
}

void NormalizationStats::save(const std::string& mean_path, const std::string& std_path) const {
  FloatArray m{{static_cast<int64_t>(mean.size())}, mean};
  FloatArray s{{static_cast<int64_t>(std.size())}, std};
  write_npy(mean_path, m);
  write_npy(std_path, s);
}

NormalizationStats NormalizationStats::load(const std::string& mean_path, const std::string& std_path) {
  FloatArray m = read_npy(mean_path), s = read_npy(std_path);
  if (m.shape.size() != 1) throw DataError(mean_path, "mean must be a 1-D array");
  if (s.shape != m.shape) throw DataError(std_path, "std must have the same shape as " + mean_path);
  for (float v : s.data)
    if (!(v > 0.0f)) throw DataError(std_path, "std has a zero, negative or NaN entry");
  return {m.data, s.data};
}

NormalizationStats compute_normalization(const std::vector<FloatArray>& features, float min_std) {
  if (features.empty()) throw InvalidArgument("cannot compute normalisation statistics of an empty set");
  const int64_t d = features[0].row_size();
  std::vector<double> sum(d, 0.0), sq(d, 0.0);
  double n = 0;
  for (const auto& f : features) {
    if (f.row_size() != d) throw InvalidArgument("feature matrices of different widths");
    for (int64_t t = 0; t < f.rows(); ++t) {
      const float* row = f.row(t);
      for (int64_t i = 0; i < d; ++i) {
        sum[i] += row[i];
        sq[i] += static_cast<double>(row[i]) * row[i];
      }
    }
    n += static_cast<double>(f.rows());
  }
  NormalizationStats s;
  s.mean.resize(d);
  s.std.resize(d);
  for (int64_t i = 0; i < d; ++i) {
    double mean = sum[i] / std::max(n, 1.0);
    double var = std::max(0.0, sq[i] / std::max(n, 1.0) - mean * mean);
    s.mean[i] = static_cast<float>(mean);
    s.std[i] = std::max(static_cast<float>(std::sqrt(var)), min_std);
  }
  return s;
}

}  // namespace umf
