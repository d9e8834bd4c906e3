// Pose building blocks: random source, ease curves, the body description,
// pose blending, two-bone IK, look-at, and solving a controller pose into
// joint rotations.
#include <algorithm>
#include <cmath>

#include <glm/geometric.hpp>
#include <glm/gtc/quaternion.hpp>
#include <glm/mat3x3.hpp>

#include "choreography_detail.h"

namespace umf::choreo {

uint64_t Rng::next() {
  uint64_t z = (state_ += 0x9E3779B97F4A7C15ull);
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}

float Rng::uniform(float lo, float hi) {
  double u = static_cast<double>(next() >> 11) * (1.0 / 9007199254740992.0);
  return lo + static_cast<float>(u) * (hi - lo);
}

int Rng::integer(int lo, int hi) {
  if (hi <= lo) return lo;
  return lo + static_cast<int>(next() % static_cast<uint64_t>(hi - lo + 1));
}

uint64_t mix_seed(uint64_t a, uint64_t b) {
  Rng r(a ^ (b * 0xD1B54A32D192ED03ull + 0x2545F4914F6CDD1Dull));
  r.next();
  return r.next();
}

float smoothstep(float x) {
  x = std::clamp(x, 0.0f, 1.0f);
  return x * x * (3.0f - 2.0f * x);
}

float ease_in_out(float x) {
  x = std::clamp(x, 0.0f, 1.0f);
  return x * x * x * (x * (6.0f * x - 15.0f) + 10.0f);
}

float envelope(float t, float a, float rise, float b, float fall) {
  if (t <= a || t >= b) return 0.0f;
  float up = rise > 0 ? ease_in_out((t - a) / rise) : 1.0f;
  float down = fall > 0 ? ease_in_out((b - t) / fall) : 1.0f;
  return std::min(up, down);
}

Body make_body(const Skeleton& skeleton) {
  Body b;
  b.skeleton = skeleton;
  b.rest = skeleton.rest_positions();
  b.thigh = skeleton.bone_length(kLeftKnee);
  b.shin = skeleton.bone_length(kLeftAnkle);
  b.leg = glm::length(b.rest[kLeftAnkle] - b.rest[kLeftHip]);
  b.upper_arm = skeleton.bone_length(kLeftElbow);
  b.forearm = skeleton.bone_length(kLeftWrist);
  b.arm = b.upper_arm + b.forearm;
  b.ankle_height = b.rest[kLeftAnkle].y;
  b.pelvis_height = b.rest[kPelvis].y;
  b.foot_half_width = b.rest[kLeftAnkle].x;
  b.ankle_z = b.rest[kLeftAnkle].z - b.rest[kPelvis].z;
  b.shoulder_height = b.rest[kLeftShoulder].y;
  b.shoulder_half_width = b.rest[kLeftShoulder].x;
  b.stature = b.rest[kHead].y;
  return b;
}

BodyProportions random_proportions(Rng& rng) {
  BodyProportions p;
  p.height = rng.uniform(0.88f, 1.12f);
  p.leg = rng.uniform(0.93f, 1.07f);
  p.torso = rng.uniform(0.93f, 1.07f);
  p.arm = rng.uniform(0.93f, 1.07f);
  p.shoulder_width = rng.uniform(0.9f, 1.12f);
  p.hip_width = rng.uniform(0.9f, 1.12f);
  return p;
}

glm::quat yaw_quat(float yaw) { return glm::angleAxis(yaw, glm::vec3(0, 1, 0)); }

glm::quat euler_quat(const glm::vec3& e) {
  // Roll about -Z so that positive roll tips the top of the body to its right (-X).
  return glm::angleAxis(e.y, glm::vec3(0, 1, 0)) * glm::angleAxis(e.x, glm::vec3(1, 0, 0)) *
         glm::angleAxis(e.z, glm::vec3(0, 0, -1));
}

namespace {
LegPose mix(const LegPose& a, const LegPose& b, float w) {
  LegPose o;
  o.ankle = glm::mix(a.ankle, b.ankle, w);
  o.foot_pitch = a.foot_pitch + (b.foot_pitch - a.foot_pitch) * w;
  o.knee_out = a.knee_out + (b.knee_out - a.knee_out) * w;
  // A foot is planted through a blend only if both sides plant it.
  if (w <= 0.02f) o.planted = a.planted;
  else if (w >= 0.98f) o.planted = b.planted;
  else o.planted = std::min(a.planted, b.planted);
  return o;
}
ArmPose mix(const ArmPose& a, const ArmPose& b, float w) {
  ArmPose o;
  o.wrist = arc_mix(a.wrist, b.wrist, w);
  o.reach = glm::mix(a.reach, b.reach, w);
  o.reach_weight = a.reach_weight + (b.reach_weight - a.reach_weight) * w;
  o.pole = glm::mix(a.pole, b.pole, w);
  return o;
}
}  // namespace

glm::vec3 arc_mix(const glm::vec3& a, const glm::vec3& b, float w) {
  float la = glm::length(a), lb = glm::length(b);
  if (la < 1e-4f || lb < 1e-4f) return glm::mix(a, b, w);
  glm::vec3 da = a / la, db = b / lb;
  float c = std::clamp(glm::dot(da, db), -1.0f, 1.0f);
  float theta = std::acos(c);
  if (theta < 1e-3f || std::sin(theta) < 1e-3f) return glm::mix(a, b, w);
  glm::vec3 d = (std::sin((1.0f - w) * theta) * da + std::sin(w * theta) * db) / std::sin(theta);
  return d * (la + (lb - la) * w);
}

Pose blend(const Pose& a, const Pose& b, float w) {
  Pose o;
  o.heading = a.heading + (b.heading - a.heading) * w;
  o.pelvis = glm::mix(a.pelvis, b.pelvis, w);
  o.pelvis_tilt = glm::mix(a.pelvis_tilt, b.pelvis_tilt, w);
  o.spine = glm::mix(a.spine, b.spine, w);
  o.neck = glm::mix(a.neck, b.neck, w);
  for (int i = 0; i < 2; ++i) {
    o.collar[i] = glm::mix(a.collar[i], b.collar[i], w);
    o.leg[i] = mix(a.leg[i], b.leg[i], w);
    o.arm[i] = mix(a.arm[i], b.arm[i], w);
  }
  o.free_velocity = glm::mix(a.free_velocity, b.free_velocity, w);
  return o;
}

glm::vec3 hanging_wrist(const Body& body) { return {0.07f, -0.955f * body.arm, 0.04f}; }

glm::vec3 hanging_wrist(const Body& body, float chest_pitch) {
  // The chest pitches by chest_pitch about +X; undoing that turn keeps the
  // wrist target pointing at the ground in the heading frame.
  return glm::angleAxis(-chest_pitch, glm::vec3(1, 0, 0)) * hanging_wrist(body);
}

Pose stand_pose(const Body& body) {
  Pose p;
  p.pelvis = {0.0f, body.pelvis_height - 0.012f, 0.0f};
  for (int i = 0; i < 2; ++i) {
    p.leg[i].ankle = {side_sign(i) * (body.foot_half_width + 0.01f), body.ankle_height, body.ankle_z + 0.02f};
    p.leg[i].planted = 1.0f;
    p.arm[i].wrist = hanging_wrist(body);
  }
  return p;
}

// Fists up in front of the face, knees slightly bent: the fighting stance.
Pose guard_pose(const Body& body) {
  Pose p = stand_pose(body);
  for (int i = 0; i < 2; ++i) {
    p.arm[i].wrist = {-0.1f, 0.02f, 0.28f};
    p.arm[i].pole = {0.6f, -1.0f, -0.2f};
  }
  p.pelvis.y -= 0.04f;
  p.spine.x = 0.1f;
  return p;
}

namespace {
glm::vec3 any_perpendicular(const glm::vec3& v) {
  glm::vec3 a = std::abs(v.x) < 0.9f ? glm::vec3(1, 0, 0) : glm::vec3(0, 1, 0);
  return glm::normalize(glm::cross(v, a));
}

// Rotation taking the orthonormal frame (u0, n0) onto (u1, n1).
glm::quat align_frames(const glm::vec3& u0, const glm::vec3& n0, const glm::vec3& u1, const glm::vec3& n1) {
  glm::mat3 a(u0, n0, glm::cross(u0, n0));
  glm::mat3 b(u1, n1, glm::cross(u1, n1));
  return glm::normalize(glm::quat_cast(b * glm::transpose(a)));
}

// Shortest rotation taking unit vector a onto unit vector b.
glm::quat swing(const glm::vec3& a, const glm::vec3& b) {
  float c = glm::dot(a, b);
  if (c > 0.999999f) return glm::quat(1, 0, 0, 0);
  if (c < -0.999999f) return glm::angleAxis(kPi, any_perpendicular(a));
  glm::vec3 axis = glm::normalize(glm::cross(a, b));
  return glm::angleAxis(std::acos(std::clamp(c, -1.0f, 1.0f)), axis);
}

glm::vec3 orthogonal_part(const glm::vec3& v, const glm::vec3& axis, const glm::vec3& fallback) {
  glm::vec3 p = v - glm::dot(v, axis) * axis;
  float l = glm::length(p);
  if (l < 1e-5f) {
    p = fallback - glm::dot(fallback, axis) * axis;
    l = glm::length(p);
    if (l < 1e-5f) return any_perpendicular(axis);
  }
  return p / l;
}
}  // namespace

void two_bone_ik(const glm::vec3& root, const glm::quat& parent_global, const glm::vec3& offset_mid,
                 const glm::vec3& offset_end, const glm::vec3& target, const glm::vec3& pole,
                 const glm::vec3& rest_pole, glm::quat& local_root, glm::quat& local_mid) {
  const float l1 = glm::length(offset_mid), l2 = glm::length(offset_end);
  glm::vec3 d = target - root;
  float dist = glm::length(d);
  glm::vec3 dir = dist > 1e-6f ? d / dist : glm::normalize(parent_global * offset_mid);
  dist = std::clamp(dist, std::abs(l1 - l2) + 1e-4f, (l1 + l2) * 0.9995f);
  // Law of cosines for the angle at the root between the chain line and the first bone.
  float cos_a = std::clamp((l1 * l1 + dist * dist - l2 * l2) / (2.0f * l1 * dist), -1.0f, 1.0f);
  float sin_a = std::sqrt(std::max(0.0f, 1.0f - cos_a * cos_a));
  glm::vec3 rest_bone = glm::normalize(parent_global * offset_mid);
  glm::vec3 bend = orthogonal_part(pole, dir, parent_global * rest_pole);
  glm::vec3 mid = root + l1 * (cos_a * dir + sin_a * bend);
  glm::vec3 end = root + dist * dir;

  glm::vec3 u1 = glm::normalize(mid - root);
  glm::vec3 n1 = orthogonal_part(bend, u1, pole);
  glm::vec3 n0 = orthogonal_part(parent_global * rest_pole, rest_bone, pole);
  glm::quat g_root = align_frames(rest_bone, n0, u1, n1) * parent_global;
  glm::vec3 shin_now = glm::normalize(g_root * offset_end);
  glm::quat g_mid = swing(shin_now, glm::normalize(end - mid)) * g_root;
  local_root = glm::normalize(glm::inverse(parent_global) * g_root);
  local_mid = glm::normalize(glm::inverse(g_root) * g_mid);
}

glm::vec3 look_at_angles(const glm::vec3& d) {
  float yaw = std::atan2(d.x, d.z);
  float pitch = -std::atan2(d.y, std::sqrt(d.x * d.x + d.z * d.z));
  return {std::clamp(pitch, -0.9f, 0.9f), std::clamp(yaw, -1.2f, 1.2f), 0.0f};
}

SolvedPose solve_pose(const Body& body, const Pose& pose, const float foot_yaw[2]) {
  const Skeleton& sk = body.skeleton;
  SolvedPose s;
  JointRotations& L = s.local;
  for (auto& q : L) q = glm::quat(1, 0, 0, 0);
  const glm::quat qh = yaw_quat(pose.heading);
  const glm::quat qp = qh * euler_quat(pose.pelvis_tilt);
  L[kPelvis] = qp;
  const glm::quat spine = euler_quat(pose.spine / 3.0f);
  L[kSpine1] = L[kSpine2] = L[kSpine3] = spine;
  L[kNeck] = euler_quat(pose.neck);
  L[kLeftCollar] = glm::angleAxis(pose.collar[kLeft].z, glm::vec3(0, 0, 1));
  L[kRightCollar] = glm::angleAxis(-pose.collar[kRight].z, glm::vec3(0, 0, 1));

  glm::vec3 root = qh * glm::vec3(pose.pelvis.x, 0.0f, pose.pelvis.z) + glm::vec3(0.0f, pose.pelvis.y, 0.0f);
  // Lower the pelvis when a weight-bearing foot could not be reached otherwise.
  const int hips[2] = {kLeftHip, kRightHip}, knees[2] = {kLeftKnee, kRightKnee}, ankles[2] = {kLeftAnkle, kRightAnkle};
  const float reach = 0.993f * (body.thigh + body.shin);
  float drop = 0.0f;
  glm::vec3 leg_target[2];
  for (int i = 0; i < 2; ++i) {
    leg_target[i] = qh * pose.leg[i].ankle;
    glm::vec3 hip = root + qp * sk.offsets[hips[i]];
    glm::vec3 d = leg_target[i] - hip;
    float horizontal = std::sqrt(d.x * d.x + d.z * d.z);
    if (glm::length(d) > reach && horizontal < reach) {
      float needed = leg_target[i].y + std::sqrt(reach * reach - horizontal * horizontal);
      drop = std::max(drop, std::clamp(pose.leg[i].planted, 0.0f, 1.0f) * (hip.y - needed));
    }
  }
  root.y -= drop;
  s.root = root;

  auto g = global_rotations(L);
  JointPositions p = forward_kinematics(sk, root, L);
  for (int i = 0; i < 2; ++i) {
    glm::vec3 pole = qp * glm::normalize(glm::vec3(side_sign(i) * pose.leg[i].knee_out, 0.0f, 1.0f));
    two_bone_ik(p[hips[i]], qp, sk.offsets[knees[i]], sk.offsets[ankles[i]], leg_target[i], pole,
                glm::vec3(0, 0, 1), L[hips[i]], L[knees[i]]);
    glm::quat g_knee = qp * L[hips[i]] * L[knees[i]];
    glm::quat foot = yaw_quat(foot_yaw[i]) * glm::angleAxis(pose.leg[i].foot_pitch, glm::vec3(1, 0, 0));
    L[ankles[i]] = glm::normalize(glm::inverse(g_knee) * foot);
  }
  const int collars[2] = {kLeftCollar, kRightCollar}, shoulders[2] = {kLeftShoulder, kRightShoulder},
            elbows[2] = {kLeftElbow, kRightElbow}, wrists[2] = {kLeftWrist, kRightWrist};
  const glm::quat chest = g[kSpine3];
  for (int i = 0; i < 2; ++i) {
    const ArmPose& a = pose.arm[i];
    const float sx = side_sign(i);
    glm::vec3 gesture = a.wrist;
    gesture.x *= sx;
    glm::vec3 pole = a.pole;
    pole.x *= sx;
    glm::vec3 target = glm::mix(p[shoulders[i]] + chest * gesture, qh * a.reach, std::clamp(a.reach_weight, 0.0f, 1.0f));
    two_bone_ik(p[shoulders[i]], g[collars[i]], sk.offsets[elbows[i]], sk.offsets[wrists[i]], target,
                chest * glm::normalize(pole), glm::vec3(0, 0, -1), L[shoulders[i]], L[elbows[i]]);
  }
  return s;
}

}  // namespace umf::choreo
