#include "umf/core/motion_ops.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <unordered_map>

#include <glm/gtx/quaternion.hpp>

#include "umf/core/error.h"
#include "umf/core/features.h"

namespace umf {
namespace {

// Sample times of the output: t_k = k / target_fps while t_k <= duration.
int resampled_count(int frames, float fps, float target_fps) {
  if (!(fps > 0.0f) || !(target_fps > 0.0f)) throw InvalidArgument("frame rates must be positive");
  if (frames <= 1) return frames;
  double duration = (frames - 1) / static_cast<double>(fps);
  return static_cast<int>(std::floor(duration * target_fps + 1e-6)) + 1;
}

void source_index(int k, float fps, float target_fps, int frames, int& i0, float& w) {
  double s = k * static_cast<double>(fps) / target_fps;
  i0 = std::min(static_cast<int>(std::floor(s)), frames - 1);
  w = static_cast<float>(s - i0);
  if (i0 == frames - 1) w = 0.0f;
}

glm::vec3 mirror_point(const glm::vec3& p) { return {-p.x, p.y, p.z}; }
// A reflection x -> -x conjugates a rotation: axis (x, y, z) becomes (x, -y, -z).
glm::quat mirror_rotation(const glm::quat& q) { return glm::quat(q.w, q.x, -q.y, -q.z); }

}  // namespace

JointMotion resample(const JointMotion& motion, float target_fps) {
  int n = resampled_count(motion.num_frames(), motion.fps, target_fps);
  JointMotion out;
  out.fps = target_fps;
  out.frames.resize(n);
  for (int k = 0; k < n; ++k) {
    int i0;
    float w;
    source_index(k, motion.fps, target_fps, motion.num_frames(), i0, w);
    int i1 = std::min(i0 + 1, motion.num_frames() - 1);
    for (int j = 0; j < kNumJoints; ++j)
      out.frames[k][j] = glm::mix(motion.frames[i0][j], motion.frames[i1][j], w);
  }
  return out;
}

JointMotion resample_keeping_bones(const JointMotion& motion, float target_fps) {
  if (motion.num_frames() < 2 || motion.fps == target_fps) return resample(motion, target_fps);
  RotationMotion solved = rotations_from_positions(motion, estimate_skeleton(motion));
  return forward_kinematics(resample(solved, target_fps));
}

RotationMotion resample(const RotationMotion& motion, float target_fps) {
  int n = resampled_count(motion.num_frames(), motion.fps, target_fps);
  RotationMotion out;
  out.fps = target_fps;
  out.skeleton = motion.skeleton;
  out.root_positions.resize(n);
  out.rotations.resize(n);
  for (int k = 0; k < n; ++k) {
    int i0;
    float w;
    source_index(k, motion.fps, target_fps, motion.num_frames(), i0, w);
    int i1 = std::min(i0 + 1, motion.num_frames() - 1);
    out.root_positions[k] = glm::mix(motion.root_positions[i0], motion.root_positions[i1], w);
    for (int j = 0; j < kNumJoints; ++j)
      out.rotations[k][j] = glm::normalize(glm::slerp(motion.rotations[i0][j], motion.rotations[i1][j], w));
  }
  return out;
}

JointMotion mirror(const JointMotion& motion) {
  const auto& m = smpl_mirror_joints();
  JointMotion out = motion;
  for (size_t t = 0; t < motion.frames.size(); ++t)
    for (int j = 0; j < kNumJoints; ++j) out.frames[t][j] = mirror_point(motion.frames[t][m[j]]);
  return out;
}

RotationMotion mirror(const RotationMotion& motion) {
  const auto& m = smpl_mirror_joints();
  RotationMotion out = motion;
  for (int j = 0; j < kNumJoints; ++j) out.skeleton.offsets[j] = mirror_point(motion.skeleton.offsets[m[j]]);
  for (size_t t = 0; t < motion.rotations.size(); ++t) {
    out.root_positions[t] = mirror_point(motion.root_positions[t]);
    for (int j = 0; j < kNumJoints; ++j) out.rotations[t][j] = mirror_rotation(motion.rotations[t][m[j]]);
  }
  return out;
}

FloatArray mirror_features(const FloatArray& features) {
  if (features.shape.size() != 2 || features.shape[1] != kFeatureDim)
    throw InvalidArgument("mirror_features needs a T x 262 matrix");
  const auto& m = smpl_mirror_joints();
  FloatArray out = features;
  for (int64_t t = 0; t < features.rows(); ++t) {
    const float* src = features.row(t);
    float* dst = out.row(t);
    for (int j = 0; j < kNumJoints; ++j) {
      for (int off : {kPositionsOffset, kVelocitiesOffset}) {
        const float* s = src + off + 3 * m[j];
        dst[off + 3 * j] = -s[0];
        dst[off + 3 * j + 1] = s[1];
        dst[off + 3 * j + 2] = s[2];
      }
    }
    for (int j = 1; j < kNumJoints; ++j) {
      glm::quat q = mirror_rotation(rotation_from_6d(src + kRotationsOffset + 6 * (m[j] - 1)));
      auto six = rotation_to_6d(q);
      std::copy(six.begin(), six.end(), dst + kRotationsOffset + 6 * (j - 1));
    }
    // contacts: left (ankle, foot) <-> right (ankle, foot)
    for (int c = 0; c < 4; ++c) dst[kContactsOffset + c] = src[kContactsOffset + (c + 2) % 4];
  }
  return out;
}

std::string mirror_caption(const std::string& caption) {
  static const std::unordered_map<std::string, std::string> swaps = {
      {"left", "right"},          {"right", "left"},
      {"leftward", "rightward"},  {"rightward", "leftward"},
      {"leftwards", "rightwards"}, {"rightwards", "leftwards"},
      {"clockwise", "counterclockwise"}, {"counterclockwise", "clockwise"},
      {"anticlockwise", "clockwise"}};
  std::string out;
  size_t i = 0;
  while (i < caption.size()) {
    if (!std::isalpha(static_cast<unsigned char>(caption[i]))) {
      out += caption[i++];
      continue;
    }
    size_t j = i;
    while (j < caption.size() && std::isalpha(static_cast<unsigned char>(caption[j]))) ++j;
    std::string word = caption.substr(i, j - i), lower = word;
    for (auto& c : lower) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
    auto it = swaps.find(lower);
    if (it == swaps.end()) {
      out += word;
    } else {
      std::string rep = it->second;
      bool all_upper = word.size() > 1 && std::all_of(word.begin(), word.end(), [](char c) { return std::isupper(static_cast<unsigned char>(c)); });
      if (all_upper) {
        for (auto& c : rep) c = static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
      } else if (std::isupper(static_cast<unsigned char>(word[0]))) {
        rep[0] = static_cast<char>(std::toupper(static_cast<unsigned char>(rep[0])));
      }
      out += rep;
    }
    i = j;
  }
  return out;
}

JointMotion transform(const JointMotion& motion, const glm::quat& rotation, const glm::vec3& translation) {
  JointMotion out = motion;
  for (auto& f : out.frames)
    for (auto& p : f) p = rotation * p + translation;
  return out;
}

}  // namespace umf
