// Root motion: the ground origin follows the planted foot, body paths give
// gaits their footholds, and timelines blend actions into one pose stream.
#include <algorithm>
#include <cmath>

#include <glm/geometric.hpp>

#include "choreography_detail.h"

namespace umf::choreo {

RotationMotion integrate_motion(const Body& body, const std::vector<Pose>& poses, float fps,
                                const glm::vec3& start_origin, float start_heading) {
  RotationMotion out;
  out.fps = fps;
  out.skeleton = body.skeleton;
  out.root_positions.reserve(poses.size());
  out.rotations.reserve(poses.size());
  const float dt = 1.0f / fps;
  const int ankles[2] = {kLeftAnkle, kRightAnkle};
  // Unplanted feet turn toward the heading with this time constant.
  const float follow = 1.0f - std::exp(-dt / 0.07f);

  glm::vec3 origin(start_origin.x, 0.0f, start_origin.z);
  float foot_yaw[2] = {start_heading, start_heading};
  bool was_planted[2] = {false, false};
  int planted_for[2] = {0, 0};
  glm::vec3 world_ankle[2];
  for (size_t t = 0; t < poses.size(); ++t) {
    Pose pose = poses[t];
    pose.heading += start_heading;
    bool planted[2];
    for (int i = 0; i < 2; ++i) {
      planted[i] = pose.leg[i].planted > 0.5f;
      if (t == 0) foot_yaw[i] = pose.heading;
      else if (!(planted[i] && was_planted[i])) foot_yaw[i] += (pose.heading - foot_yaw[i]) * follow;
    }
    SolvedPose solved = solve_pose(body, pose, foot_yaw);
    JointPositions local = forward_kinematics(body.skeleton, solved.root, solved.local);
    // No joint goes below the ground: lifting is vertical, so planted feet keep their place.
    float lowest = 0.0f;
    for (const auto& q : local) lowest = std::min(lowest, q.y);
    if (lowest < 0.0f) {
      solved.root.y -= lowest;
      for (auto& q : local) q.y -= lowest;
    }

    // The foot planted longest is the anchor: it keeps its world position.
    int anchor = -1;
    for (int i = 0; i < 2; ++i)
      if (t > 0 && planted[i] && was_planted[i] && (anchor < 0 || planted_for[i] > planted_for[anchor])) anchor = i;
    if (anchor >= 0) {
      glm::vec3 a = local[ankles[anchor]];
      origin.x = world_ankle[anchor].x - a.x;
      origin.z = world_ankle[anchor].z - a.z;
    } else if (t > 0) {
      origin += yaw_quat(pose.heading) * glm::vec3(pose.free_velocity.x, 0.0f, pose.free_velocity.z) * dt;
    }
    for (int i = 0; i < 2; ++i) {
      world_ankle[i] = origin + local[ankles[i]];
      planted_for[i] = planted[i] ? planted_for[i] + 1 : 0;
      was_planted[i] = planted[i];
    }
    out.root_positions.push_back(origin + solved.root);
    out.rotations.push_back(solved.local);
  }
  return out;
}

void place_motion(RotationMotion& motion, float yaw, const glm::vec3& translation) {
  glm::quat q = yaw_quat(yaw);
  for (auto& r : motion.root_positions) r = q * r + translation;
  for (auto& rot : motion.rotations) rot[kPelvis] = glm::normalize(q * rot[kPelvis]);
}

BodyPath::BodyPath(std::function<glm::vec3(float)> velocity, std::function<float(float)> yaw_rate, float t0, float t1)
    : t0_(t0), dt_(1.0f / 240.0f) {
  const int n = std::max(2, static_cast<int>(std::ceil((t1 - t0) / dt_)) + 2);
  positions_.resize(n);
  headings_.resize(n);
  glm::vec3 x(0.0f);
  float h = 0.0f;
  for (int i = 0; i < n; ++i) {
    positions_[i] = x;
    headings_[i] = h;
    // Midpoint rule over each step.
    float tm = t0_ + (i + 0.5f) * dt_;
    float hm = h + 0.5f * dt_ * yaw_rate(tm);
    x += yaw_quat(hm) * velocity(tm) * dt_;
    h += yaw_rate(tm) * dt_;
  }
}

glm::vec3 BodyPath::position(float t) const {
  float u = std::clamp((t - t0_) / dt_, 0.0f, static_cast<float>(positions_.size() - 1));
  size_t i = std::min(static_cast<size_t>(u), positions_.size() - 2);
  float f = u - static_cast<float>(i);
  return glm::mix(positions_[i], positions_[i + 1], f);
}

float BodyPath::heading(float t) const {
  float u = std::clamp((t - t0_) / dt_, 0.0f, static_cast<float>(headings_.size() - 1));
  size_t i = std::min(static_cast<size_t>(u), headings_.size() - 2);
  float f = u - static_cast<float>(i);
  return headings_[i] + (headings_[i + 1] - headings_[i]) * f;
}

glm::vec3 BodyPath::to_local(const glm::vec3& world, float t) const {
  return glm::inverse(yaw_quat(heading(t))) * (world - position(t));
}

glm::vec3 BodyPath::to_world(const glm::vec3& local, float t) const { return position(t) + yaw_quat(heading(t)) * local; }

float Timeline::duration() const {
  float d = 0.0f;
  for (const auto& a : actions) d += a.duration;
  return d;
}

int frame_count(float seconds, float fps) { return std::max(2, static_cast<int>(std::lround(seconds * fps))); }

std::vector<Pose> sample_timeline(const Timeline& timeline, float fps, int frames) {
  const auto& acts = timeline.actions;
  const size_t n = acts.size();
  std::vector<float> start(n, 0.0f), heading(n, 0.0f);
  for (size_t k = 1; k < n; ++k) {
    start[k] = start[k - 1] + acts[k - 1].duration;
    heading[k] = heading[k - 1] + acts[k - 1].pose(acts[k - 1].duration).heading;
  }
  auto eval = [&](size_t k, float t) {
    Pose p = acts[k].pose(t - start[k]);
    p.heading += heading[k];
    return p;
  };
  const float half = 0.5f * timeline.blend;
  std::vector<Pose> out;
  out.reserve(static_cast<size_t>(frames));
  for (int f = 0; f < frames; ++f) {
    float t = static_cast<float>(f) / fps;
    size_t k = 0;
    while (k + 1 < n && t >= start[k + 1]) ++k;
    Pose p = eval(k, t);
    if (k + 1 < n && t > start[k + 1] - half) {
      p = blend(p, eval(k + 1, t), smoothstep((t - (start[k + 1] - half)) / timeline.blend));
    } else if (k > 0 && t < start[k] + half) {
      p = blend(eval(k - 1, t), p, smoothstep((t - (start[k] - half)) / timeline.blend));
    }
    out.push_back(p);
  }
  return out;
}

}  // namespace umf::choreo
