#include "umf/retarget/foot_lock.h"

#include <algorithm>
#include <cmath>
#include <string>
#include <utility>

#include <glm/geometric.hpp>

#include "umf/error.h"

namespace umf {
namespace {

// Contact channels in row order and the joint each one plants.
constexpr int kChannelJoint[4] = {kLeftAnkle, kLeftFoot, kRightAnkle, kRightFoot};

struct Leg {
  int hip, knee, ankle, foot;
};
constexpr Leg kLegs[2] = {{kLeftHip, kLeftKnee, kLeftAnkle, kLeftFoot},
                          {kRightHip, kRightKnee, kRightAnkle, kRightFoot}};

float smooth01(float x) {
  x = std::clamp(x, 0.0f, 1.0f);
  return x * x * (3.0f - 2.0f * x);
}

bool usable(const glm::vec3& v) { return glm::length(v) > 1e-7f; }

// The world normal of a limb's bend plane from its current upper and lower
// bones: their own plane where the limb is clearly bent, else the hinge of
// the limb root's global rotation. A slight bend against the hinge is taken
// for an overstretched limb, not a twist of more than 90 degrees.
glm::vec3 limb_plane_normal(const Skeleton& skeleton, int limb_root, const glm::quat& root_global,
                            const glm::vec3& upper, const glm::vec3& lower) {
  const glm::vec3 hinge = root_global * limb_bend_normal(skeleton, limb_root);
  glm::vec3 bend = glm::cross(upper, lower);
  const float lengths = glm::length(upper) * glm::length(lower);
  const float sin_bend = lengths > 1e-12f ? glm::length(bend) / lengths : 0.0f;
  float w = smooth01((sin_bend - 0.01f) / 0.07f);
  if (w > 0.0f) {
    bend = glm::normalize(bend);
    w *= std::max(smooth01((glm::dot(bend, hinge) + 0.5f) / 0.5f), smooth01((sin_bend - 0.15f) / 0.2f));
  }
  return w > 0.0f ? glm::normalize(w * bend + (1.0f - w) * hinge) : hinge;
}

// How strongly one joint is held at each frame (0..1) and where it is wanted.
struct ChannelLock {
  std::vector<float> weight;
  std::vector<glm::vec3> goal;
};

// Runs of planted frames (merged across short gaps), each held at its mean
// position. Around a run the correction it needed at its first or last frame
// is carried on and faded out with smooth weights, so the joint keeps its own
// motion (a foot taking off is not pulled back to the ground) and nothing
// jumps. Inside a run only that run's target counts: a planted joint does not
// move.
ChannelLock plan_channel(const std::vector<char>& planted, const JointMotion& fk, int joint,
                         const FootLockOptions& options) {
  const int frames = static_cast<int>(planted.size());
  std::vector<std::pair<int, int>> runs;
  for (int t = 0; t < frames; ++t) {
    if (!planted[t]) continue;
    if (!runs.empty() && t - runs.back().second - 1 <= options.merge_gap_frames) {
      runs.back().second = t;
    } else {
      runs.emplace_back(t, t);
    }
  }
  ChannelLock lock;
  lock.weight.assign(frames, 0.0f);
  lock.goal.resize(frames);
  std::vector<glm::vec3> offset(frames, glm::vec3(0.0f));
  std::vector<char> inside(frames, 0);
  const int blend = options.blend_frames;
  for (const auto& [first, last] : runs) {
    glm::vec3 mean(0.0f);
    for (int t = first; t <= last; ++t) mean += fk.frames[t][joint];
    mean /= static_cast<float>(last - first + 1);
    float spread = 0.0f;
    for (int t = first; t <= last; ++t) {
      const glm::vec3 d = fk.frames[t][joint] - mean;
      spread = std::max(spread, std::hypot(d.x, d.z));
    }
    if (spread > options.max_plant_spread) continue;  // a glide, not a plant
    mean.y = std::max(mean.y, options.floor_height);
    for (int t = first; t <= last; ++t) {
      inside[t] = 1;
      lock.weight[t] = 1.0f;
      lock.goal[t] = mean;
    }
    const glm::vec3 before = mean - fk.frames[first][joint], after = mean - fk.frames[last][joint];
    for (int d = 1; d <= blend; ++d) {
      float w = smooth01(1.0f - static_cast<float>(d) / static_cast<float>(blend + 1));
      if (first - d >= 0) {
        offset[first - d] += w * before;
        lock.weight[first - d] = std::max(lock.weight[first - d], w);
      }
      if (last + d < frames) {
        offset[last + d] += w * after;
        lock.weight[last + d] = std::max(lock.weight[last + d], w);
      }
    }
  }
  for (int t = 0; t < frames; ++t)
    if (!inside[t]) lock.goal[t] = fk.frames[t][joint] + offset[t];
  return lock;
}

// Moves one leg of one frame so the ankle and foot joints reach their
// weighted goals: analytic two-bone IK for hip-knee-ankle in the knee's bend
// plane, then the ankle turned to put the foot joint on its goal.
void lock_leg(const Skeleton& skeleton, const Leg& leg, const JointPositions& p,
              const std::array<glm::quat, kNumJoints>& g, float ankle_weight, const glm::vec3& ankle_want,
              float foot_weight, const glm::vec3& foot_want, float floor_height, float soft_reach,
              JointRotations& local) {
  const auto& o = skeleton.offsets;
  const float l1 = glm::length(o[leg.knee]), l2 = glm::length(o[leg.ankle]), lf = glm::length(o[leg.foot]);
  const glm::vec3 hip = p[leg.hip], knee = p[leg.knee], ankle = p[leg.ankle], toe = p[leg.foot];

  // Ankle and foot joint are the two ends of one rigid bone: place it between
  // the two wanted points, each end pulled in proportion to its weight.
  float a = ankle_weight + 1e-3f, b = foot_weight + 1e-3f;
  glm::vec3 centre = (a * ankle_want + b * foot_want) / (a + b);
  glm::vec3 along = foot_want - ankle_want;
  along = usable(along) ? glm::normalize(along) : glm::normalize(toe - ankle);
  glm::vec3 ankle_goal = centre - (b / (a + b)) * lf * along;
  glm::vec3 foot_goal = centre + (a / (a + b)) * lf * along;
  // Raising one end onto the floor pulls the other down; lift the whole bone
  // instead, by as much as the locked ends need.
  float lift =
      std::max({0.0f, ankle_weight * (floor_height - ankle_goal.y), foot_weight * (floor_height - foot_goal.y)});
  ankle_goal.y += lift;
  foot_goal.y += lift;

  // The bend plane: the knee's own where it is clearly bent, else the hip's hinge axis.
  const glm::vec3 normal = limb_plane_normal(skeleton, leg.hip, g[leg.hip], knee - hip, ankle - knee);

  glm::vec3 to_goal = ankle_goal - hip;
  float reach = glm::length(to_goal);
  if (!(reach > 1e-6f)) return;
  glm::vec3 dir = to_goal / reach;
  // Soft reach: over the last soft_reach of the leg's length the ankle
  // approaches full extension exponentially, so a target at the edge of reach
  // does not snap the knee straight (the knee moves fastest there).
  const float full = l1 + l2, soft = soft_reach * full, knee_free = full - soft;
  // Eased in with the lock's weight, so the knee does not jump where a lock begins.
  if (soft > 0.0f && reach > knee_free) {
    float eased = knee_free + soft * (1.0f - std::exp(-(reach - knee_free) / soft));
    reach = glm::mix(reach, eased, std::max(ankle_weight, foot_weight));
  }
  const LimbAim aim =
      aim_two_bone_limb(skeleton, leg.hip, knee - hip, g[leg.hip], local[leg.knee], dir, reach, normal);
  const glm::quat hip_global = aim.root_global, knee_global = aim.mid_global;
  glm::vec3 new_ankle = hip + hip_global * o[leg.knee] + knee_global * o[leg.ankle];
  glm::quat ankle_global = g[leg.ankle];
  glm::vec3 foot_dir = foot_goal - new_ankle;
  if (usable(foot_dir))
    ankle_global = glm::normalize(shortest_rotation(ankle_global * o[leg.foot], foot_dir) * ankle_global);

  local[leg.hip] = glm::normalize(glm::inverse(g[smpl_parents()[leg.hip]]) * hip_global);
  local[leg.knee] = glm::normalize(glm::inverse(hip_global) * knee_global);
  local[leg.ankle] = glm::normalize(glm::inverse(knee_global) * ankle_global);
}

}  // namespace

std::vector<std::array<float, 4>> detect_foot_contacts(const JointMotion& motion, const ContactThresholds& rule,
                                                       float floor_height) {
  const int frames = motion.num_frames();
  std::vector<std::array<float, 4>> out(frames, std::array<float, 4>{0, 0, 0, 0});
  const float heights[4] = {rule.ankle_height, rule.foot_height, rule.ankle_height, rule.foot_height};
  for (int t = 0; t + 1 < frames; ++t)
    for (int c = 0; c < 4; ++c) {
      glm::vec3 d = motion.frames[t + 1][kChannelJoint[c]] - motion.frames[t][kChannelJoint[c]];
      bool still = glm::dot(d, d) < rule.velocity_squared;
      bool low = motion.frames[t][kChannelJoint[c]].y - floor_height < heights[c];
      out[t][c] = still && low ? 1.0f : 0.0f;
    }
  if (frames >= 2) out[frames - 1] = out[frames - 2];
  return out;
}

void lock_feet(RotationMotion& motion, const std::vector<std::array<float, 4>>& contacts,
               const FootLockOptions& options) {
  const int frames = motion.num_frames();
  if (static_cast<int>(motion.root_positions.size()) != frames)
    throw InvalidArgument("lock_feet: the motion has " + std::to_string(motion.root_positions.size()) +
                          " root positions for " + std::to_string(frames) + " frames");
  if (options.blend_frames < 0 || options.merge_gap_frames < 0 || !std::isfinite(options.floor_height) ||
      !(options.soft_reach >= 0.0f && options.soft_reach < 0.5f) ||
      !(options.contact_threshold > 0.0f && options.contact_threshold <= 1.0f) ||
      !(options.max_plant_spread > 0.0f) || !(options.max_plant_height_margin >= 0.0f))
    throw InvalidArgument(
        "lock_feet: blend_frames and merge_gap_frames must be >= 0, floor_height finite, soft_reach in [0, 0.5), "
        "contact_threshold in (0, 1], max_plant_spread > 0, max_plant_height_margin >= 0");
  const int rows = static_cast<int>(contacts.size());
  if (rows != 0 && rows != frames && rows != frames - 1)
    throw InvalidArgument("lock_feet: " + std::to_string(rows) + " contact rows for " + std::to_string(frames) +
                          " frames (expected " + std::to_string(frames) + " or " + std::to_string(frames - 1) + ")");
  for (int r = 0; r < rows; ++r)
    for (int c = 0; c < 4; ++c)
      if (!std::isfinite(contacts[r][c]))
        throw InvalidArgument("lock_feet: contact row " + std::to_string(r) + " channel " + std::to_string(c) +
                              " is not finite");
  if (frames == 0) return;

  const JointMotion fk = forward_kinematics(motion);
  const auto detected = rows == 0 ? detect_foot_contacts(fk, options.detection, options.floor_height)
                                  : std::vector<std::array<float, 4>>{};
  const auto& table = rows == 0 ? detected : contacts;
  ChannelLock locks[4];
  for (int c = 0; c < 4; ++c) {
    // A contact at row t holds the joint from frame t to frame t + 1.
    std::vector<char> planted(frames, 0);
    const int joint = kChannelJoint[c];
    const float highest = options.floor_height + options.max_plant_height_margin +
                          (joint == kLeftAnkle || joint == kRightAnkle ? options.detection.ankle_height : options.detection.foot_height);
    for (size_t r = 0; r < table.size(); ++r) {
      if (table[r][c] >= options.contact_threshold && fk.frames[r][joint].y <= highest) {
        planted[r] = 1;
        if (static_cast<int>(r) + 1 < frames) planted[r + 1] = 1;
      }
    }
    locks[c] = plan_channel(planted, fk, joint, options);
  }

  for (int t = 0; t < frames; ++t) {
    JointRotations& local = motion.rotations[t];
    const auto g = global_rotations(local);
    for (int side = 0; side < 2; ++side) {
      const ChannelLock& ankle = locks[2 * side];
      const ChannelLock& foot = locks[2 * side + 1];
      if (ankle.weight[t] <= 0.0f && foot.weight[t] <= 0.0f) continue;
      lock_leg(motion.skeleton, kLegs[side], fk.frames[t], g, ankle.weight[t], ankle.goal[t], foot.weight[t],
               foot.goal[t], options.floor_height, options.soft_reach, local);
    }
  }
  for (int t = 1; t < frames; ++t)
    for (int j = 0; j < kNumJoints; ++j)
      if (glm::dot(motion.rotations[t][j], motion.rotations[t - 1][j]) < 0.0f)
        motion.rotations[t][j] = -motion.rotations[t][j];
}

void lift_above_floor(RotationMotion& motion, float floor_height, float ease_seconds) {
  if (!std::isfinite(floor_height) || !(ease_seconds >= 0.0f) || !(motion.fps > 0.0f))
    throw InvalidArgument("lift_above_floor: the floor must be finite, ease_seconds >= 0 and the motion's fps > 0");
  const JointMotion fk = forward_kinematics(motion);
  const int frames = fk.num_frames();
  std::vector<float> depth(frames, 0.0f);
  for (int t = 0; t < frames; ++t)
    for (const auto& p : fk.frames[t]) depth[t] = std::max(depth[t], floor_height - p.y);
  // A soft dilation: every frame takes the largest nearby depth, weighted down
  // with distance, so the lift is at least the frame's own depth and ramps smoothly.
  const int radius = static_cast<int>(std::lround(ease_seconds * motion.fps));
  for (int t = 0; t < frames; ++t) {
    float lift = 0.0f;
    for (int d = -radius; d <= radius; ++d) {
      const int s = t + d;
      if (s < 0 || s >= frames || depth[s] <= 0.0f) continue;
      lift = std::max(lift, depth[s] * smooth01(1.0f - static_cast<float>(std::abs(d)) / static_cast<float>(radius + 1)));
    }
    motion.root_positions[t].y += lift;
  }
}

}  // namespace umf
