#include "umf/retarget/kinematics.h"

#include <algorithm>
#include <cmath>
#include <string>
#include <utility>

#include <glm/geometric.hpp>
#include <glm/gtc/matrix_access.hpp>
#include <glm/gtx/quaternion.hpp>
#include <glm/mat3x3.hpp>

#include "umf/error.h"

namespace umf {
namespace {

// Orthonormal frame whose columns are (a, a x b, a x (a x b)) normalised;
// frames from rest and observed vector pairs give the rotation between them.
glm::mat3 frame_from(const glm::vec3& a, const glm::vec3& b) {
  glm::vec3 x = glm::normalize(a);
  glm::vec3 z = glm::cross(x, b);
  float n = glm::length(z);
  if (n < 1e-8f) z = glm::cross(x, std::abs(x.y) < 0.9f ? glm::vec3(0, 1, 0) : glm::vec3(1, 0, 0));
  z = glm::normalize(z);
  glm::vec3 y = glm::cross(z, x);
  return glm::mat3(x, y, z);
}

}  // namespace

glm::quat rotation_between_frames(const glm::vec3& rest_a, const glm::vec3& rest_b, const glm::vec3& obs_a,
                                  const glm::vec3& obs_b) {
  glm::mat3 r = frame_from(rest_a, rest_b);
  glm::mat3 o = frame_from(obs_a, obs_b);
  return glm::normalize(glm::quat_cast(o * glm::transpose(r)));
}

glm::quat shortest_rotation(const glm::vec3& a, const glm::vec3& b) {
  glm::vec3 an = glm::normalize(a), bn = glm::normalize(b);
  float d = glm::dot(an, bn);
  if (d < -0.999999f) {
    glm::vec3 axis = glm::cross(an, glm::vec3(1, 0, 0));
    if (glm::length(axis) < 1e-6f) axis = glm::cross(an, glm::vec3(0, 1, 0));
    return glm::angleAxis(glm::pi<float>(), glm::normalize(axis));
  }
  return glm::rotation(an, bn);
}

// Knees bend with the shin going back and elbows with the forearm going
// forward, each about the axis perpendicular to the upper bone and the body's
// forward axis (+Z), the way rigs set up these hinges.
glm::vec3 limb_bend_normal(const Skeleton& s, int limb_root) {
  const glm::vec3 forward(0.0f, 0.0f, 1.0f);
  switch (limb_root) {
    case kLeftHip:
    case kRightHip:
      return glm::normalize(glm::cross(forward, s.offsets[limb_root + 3]));  // the knee
    case kLeftShoulder:
    case kRightShoulder:
      return glm::normalize(glm::cross(s.offsets[limb_root + 2], forward));  // the elbow
    default:
      return {0.0f, 0.0f, 0.0f};
  }
}

namespace {

bool usable(const glm::vec3& v) { return glm::length(v) > 1e-7f; }

bool finite(const glm::vec3& v) { return std::isfinite(v.x) && std::isfinite(v.y) && std::isfinite(v.z); }

float wrap_angle(float a) {
  const float two_pi = 2.0f * glm::pi<float>();
  a = std::fmod(a + glm::pi<float>(), two_pi);
  if (a < 0.0f) a += two_pi;
  return a - glm::pi<float>();
}

float smooth01(float x) {
  x = std::clamp(x, 0.0f, 1.0f);
  return x * x * (3.0f - 2.0f * x);
}

// The middle and end joints of the limb rooted at a hip or shoulder.
std::pair<int, int> limb_chain(int limb_root) {
  const int step = limb_root == kLeftHip || limb_root == kRightHip ? 3 : 2;
  return {limb_root + step, limb_root + 2 * step};
}

// The reach a two-bone limb can take (just short of full extension), and the
// cosine of the angle between the upper bone and the root-to-end line there.
float limb_reach_in_range(float l1, float l2, float reach) {
  return std::clamp(reach, std::abs(l1 - l2) + 1e-4f, (l1 + l2) * 0.99999f);
}
float upper_bone_cosine(float l1, float l2, float reach) {
  return std::clamp((l1 * l1 + reach * reach - l2 * l2) / (2.0f * l1 * reach), -1.0f, 1.0f);
}

}  // namespace

LimbAim aim_two_bone_limb(const Skeleton& skeleton, int limb_root, const glm::vec3& upper,
                          const glm::quat& root_global, const glm::quat& mid_local, const glm::vec3& dir,
                          float reach, const glm::vec3& normal) {
  const auto [mid, end] = limb_chain(limb_root);
  const auto& o = skeleton.offsets;
  const float l1 = glm::length(o[mid]), l2 = glm::length(o[end]);
  reach = limb_reach_in_range(l1, l2, reach);
  const float cos_a = upper_bone_cosine(l1, l2, reach);
  const float sin_a = std::sqrt(std::max(0.0f, 1.0f - cos_a * cos_a));
  glm::vec3 plane_normal = normal - glm::dot(normal, dir) * dir;
  if (!usable(plane_normal))
    plane_normal = glm::cross(dir, std::abs(dir.x) < 0.9f ? glm::vec3(1, 0, 0) : glm::vec3(0, 1, 0));
  plane_normal = glm::normalize(plane_normal);
  // cross(upper, lower) along the plane normal puts the middle joint on this side.
  const glm::vec3 mid_side = glm::cross(dir, plane_normal);
  const glm::vec3 new_upper = l1 * (cos_a * dir + sin_a * mid_side);
  LimbAim aim;
  aim.root_global = glm::normalize(rotation_between_frames(upper, normal, new_upper, plane_normal) * root_global);
  aim.mid_global = glm::normalize(aim.root_global * mid_local);
  aim.mid_global =
      glm::normalize(shortest_rotation(aim.mid_global * o[end], reach * dir - new_upper) * aim.mid_global);
  return aim;
}

namespace {

// The one child whose direction a joint's rotation sets; -1 for leaves and
// for the pelvis and chest, which are fitted to all of their children.
const std::array<int, kNumJoints>& aimed_child() {
  static const std::array<int, kNumJoints> table = [] {
    std::array<int, kNumJoints> child{}, count{};
    child.fill(-1);
    const auto& parents = smpl_parents();
    for (int c = 1; c < kNumJoints; ++c) {
      if (count[parents[c]]++ == 0) child[parents[c]] = c;
    }
    for (int j = 0; j < kNumJoints; ++j)
      if (count[j] > 1) child[j] = -1;
    return child;
  }();
  return table;
}

// Least-squares rotation taking the rest vectors onto the observed ones, by
// Newton's method on the rotation started from q: with r = q rest, the fit
// sum(o . R r) has gradient sum(r x o) (the torque) and Hessian
// sum((o r^T + r o^T) / 2) - sum(o . r) I in a small turn. Mueller et al.'s
// fixed-point step (2016), torque / sum(o . r), drops the first part of the
// Hessian: robust, but it gains only a factor of 0.8-0.9 an iteration near
// the fit, and 20 of them left 1e-5 rad. Newton's step is taken where the
// fit curves down in every direction and the step is short, Mueller's
// elsewhere.
constexpr float kLongestNewtonTurn = 0.25f;  // rad: a longer Newton step is not trusted
// rad: settled. Newton's steps then wander at float rounding, 1e-8 to 2e-7.
constexpr float kSettledTurn = 1e-6f;

glm::quat fit_rotation(glm::quat q, const glm::vec3* rest, const glm::vec3* observed, int n) {
  for (int iteration = 0; iteration < 20; ++iteration) {
    glm::vec3 torque(0.0f);
    glm::mat3 spread(0.0f);
    float alignment = 0.0f;
    for (int i = 0; i < n; ++i) {
      const glm::vec3 r = q * rest[i];
      torque += glm::cross(r, observed[i]);
      alignment += glm::dot(r, observed[i]);
      spread += glm::outerProduct(observed[i], r) + glm::outerProduct(r, observed[i]);
    }
    glm::vec3 omega = torque / (std::abs(alignment) + 1e-12f);
    // Newton's step where the fit curves down in every direction (minus the
    // Hessian positive definite, by its leading minors against the fit's
    // own scale), so that the step climbs to the maximum.
    const glm::mat3 bend = alignment * glm::mat3(1.0f) - 0.5f * spread;  // minus the Hessian
    const float scale = std::abs(alignment), minor2 = bend[0][0] * bend[1][1] - bend[0][1] * bend[1][0];
    const float minor3 = glm::determinant(bend);
    if (bend[0][0] > 1e-3f * scale && minor2 > 1e-6f * scale * scale && minor3 > 1e-9f * scale * scale * scale &&
        std::isfinite(minor3)) {
      const glm::vec3 newton = glm::inverse(bend) * torque;
      if (glm::length(newton) < kLongestNewtonTurn) omega = newton;
    }
    float angle = glm::length(omega);
    if (!(angle > kSettledTurn)) break;
    q = glm::normalize(glm::angleAxis(angle, omega / angle) * q);
  }
  return q;
}

// Global rotation of a branching joint (pelvis or chest) fitted to all of its
// children: a frame from the left-right line and the upward child to start,
// then the least-squares fit from `origin`, which is where the joint stands.
glm::quat fit_branching_joint(int joint, const glm::vec3& origin, const JointPositions& p, const Skeleton& s,
                              const glm::quat& fallback) {
  const int left = joint == kPelvis ? kLeftHip : kLeftCollar;
  const int right = joint == kPelvis ? kRightHip : kRightCollar;
  const int up = joint == kPelvis ? kSpine1 : kNeck;
  const auto& o = s.offsets;
  glm::quat start = fallback;
  glm::vec3 across = p[left] - p[right], upward = p[up] - origin;
  if (usable(across) && usable(upward) && usable(glm::cross(across, upward)))
    start = rotation_between_frames(o[left] - o[right], o[up], across, upward);
  const glm::vec3 rest[3] = {o[left], o[right], o[up]};
  const glm::vec3 observed[3] = {p[left] - origin, p[right] - origin, p[up] - origin};
  return fit_rotation(start, rest, observed, 3);
}

bool is_limb_root(int j) { return j == kLeftHip || j == kRightHip || j == kLeftShoulder || j == kRightShoulder; }

// g turned about `axis` (unit, world) so that g * lateral is level: the
// solution nearest to no turn. Fades out where the axis is near vertical and
// the level condition says nothing.
glm::quat level_about_axis(const glm::quat& g, const glm::vec3& axis, const glm::vec3& lateral) {
  glm::vec3 v = g * lateral;
  glm::vec3 along = glm::dot(v, axis) * axis;
  glm::vec3 across = v - along;
  glm::vec3 side = glm::cross(axis, across);
  // Height of the turned lateral axis: along.y + cos(a) across.y + sin(a) side.y.
  float c = along.y, a = across.y, b = side.y;
  float r = std::sqrt(a * a + b * b);
  float weight = smooth01((r - 0.05f) / 0.15f);
  if (weight <= 0.0f) return g;
  float phase = std::atan2(b, a);
  float ratio = -c / r;
  float angle;
  if (ratio >= 1.0f) {
    angle = phase;
  } else if (ratio <= -1.0f) {
    angle = phase + glm::pi<float>();
  } else {
    float spread = std::acos(ratio);
    float a1 = wrap_angle(phase + spread), a2 = wrap_angle(phase - spread);
    angle = std::abs(a1) < std::abs(a2) ? a1 : a2;
  }
  return glm::normalize(glm::angleAxis(weight * wrap_angle(angle), axis) * g);
}

// How much of a limb's length its end eases over into full extension when
// reach_limb_ends pulls it towards a joint beyond the limb's reach.
constexpr float kLimbSoftReach = 0.02f;
// How far a limb that must bend more than aiming bent it leans its middle
// joint to the hinge's side, as a fraction of the extra bend (a straight
// observed limb says nothing about the side).
constexpr float kHingeLean = 0.5f;

// reach_limb_ends for one limb of a solved frame (q: its joints, g: its
// global rotations): two-bone IK onto the observed end joint p[end]. Past
// the farther of where aiming put the end and the soft zone's start, the
// pull eases out before full extension, so a limb the observed joints
// stretch does not snap straight. The middle joint takes the point of its
// circle about the root-end axis nearest where aiming put it, so joints that
// fit the skeleton stay exact. The end keeps its global rotation; an ankle is
// turned back onto the observed foot joint.
void reach_limb_end(int root, const JointPositions& p, const Skeleton& skeleton, const JointPositions& q,
                    std::array<glm::quat, kNumJoints>& g) {
  const auto [mid, end] = limb_chain(root);
  const auto& o = skeleton.offsets;
  const glm::vec3 to_end = p[end] - q[root];
  float reach = glm::length(to_end);
  if (!(reach > 1e-6f)) return;
  const glm::vec3 dir = to_end / reach;
  const float l1 = glm::length(o[mid]), l2 = glm::length(o[end]), full = l1 + l2;
  const float ease_from = std::max(glm::length(q[end] - q[root]), (1.0f - kLimbSoftReach) * full);
  const float room = full - ease_from;
  if (reach > ease_from)
    reach = room > 1e-6f ? ease_from + room * (1.0f - std::exp(-(reach - ease_from) / room)) : ease_from;
  reach = limb_reach_in_range(l1, l2, reach);

  const glm::vec3 upper = q[mid] - q[root];
  glm::vec3 side = upper - glm::dot(upper, dir) * dir;
  const float cos_a = upper_bone_cosine(l1, l2, reach);
  const float radius = l1 * std::sqrt(std::max(0.0f, 1.0f - cos_a * cos_a));  // of the middle joint's circle
  glm::vec3 hinge_side = glm::cross(dir, g[root] * limb_bend_normal(skeleton, root));
  hinge_side -= glm::dot(hinge_side, dir) * dir;
  if (usable(hinge_side))
    side += kHingeLean * std::max(0.0f, radius - glm::length(side)) * glm::normalize(hinge_side);
  if (!usable(side)) return;
  const glm::vec3 normal = glm::normalize(glm::cross(side, dir));  // cross(dir, normal) is the side
  const glm::quat mid_local = glm::inverse(g[root]) * g[mid];
  const LimbAim aim = aim_two_bone_limb(skeleton, root, upper, g[root], mid_local, dir, reach, normal);
  g[root] = aim.root_global;
  g[mid] = aim.mid_global;
  if (root == kLeftHip || root == kRightHip) {
    const int foot = end + 3;
    const glm::vec3 new_end = q[root] + aim.root_global * o[mid] + aim.mid_global * o[end];
    const glm::vec3 to_foot = p[foot] - new_end;
    if (usable(to_foot)) g[end] = glm::normalize(shortest_rotation(g[end] * o[foot], to_foot) * g[end]);
  }
}

// Local rotations of one frame. `hint` (may be null) supplies what positions
// leave open; positions win wherever they determine a rotation.
JointRotations solve_frame(const JointPositions& p, const Skeleton& skeleton, const JointRotations* hint,
                           bool level_feet, bool reach_limb_ends = false) {
  const auto& o = skeleton.offsets;
  const auto& parents = smpl_parents();
  const auto& aim = aimed_child();
  const glm::quat identity(1, 0, 0, 0);
  std::array<glm::quat, kNumJoints> g{};  // global rotations solved so far
  JointPositions q{};                      // where the solved skeleton puts each joint
  q[kPelvis] = p[kPelvis];
  g[kPelvis] = fit_branching_joint(kPelvis, p[kPelvis], p, skeleton, identity);
  // The chest from the observed joints, for spreading the spine twist; it is
  // refitted from the solved spine's end below.
  const glm::quat chest_guess = fit_branching_joint(kSpine3, p[kSpine3], p, skeleton, g[kPelvis]);

  for (int j = 1; j < kNumJoints; ++j) {
    const int parent = parents[j];
    q[j] = q[parent] + g[parent] * o[j];
    if (j == kSpine3) {
      g[j] = fit_branching_joint(kSpine3, q[j], p, skeleton, chest_guess);
      continue;
    }
    glm::quat prior = glm::normalize(g[parent] * (hint ? (*hint)[j] : identity));
    const int child = aim[j];
    if (child < 0) {  // leaf: nothing in the positions sets it
      g[j] = prior;
      continue;
    }
    // Without hints the spine twist is spread evenly between pelvis and chest.
    if (!hint && (j == kSpine1 || j == kSpine2))
      prior = glm::slerp(g[kPelvis], chest_guess, j == kSpine1 ? 1.0f / 3.0f : 2.0f / 3.0f);
    // Aim from where the joint stands at the observed child, so errors do not
    // accumulate down the chain.
    glm::vec3 dir = p[child] - q[j];
    glm::vec3 rest_dir = prior * o[child];
    if (!usable(dir) || !usable(rest_dir)) {
      g[j] = prior;
      continue;
    }
    glm::quat aimed = glm::normalize(shortest_rotation(rest_dir, dir) * prior);
    if (is_limb_root(j)) {
      // Hip and shoulder twist from the knee and elbow bend plane, where the
      // bend is clear enough to define it.
      glm::vec3 lower = p[aim[child]] - p[child];
      glm::vec3 bend = glm::cross(dir, lower);
      float sin_bend = usable(lower) ? glm::length(bend) / (glm::length(dir) * glm::length(lower)) : 0.0f;
      float w = smooth01((sin_bend - 0.01f) / 0.07f);
      // A slight bend against the prior's hinge is more likely an
      // overstretched, nearly straight limb than a twist of more than 90
      // degrees, and trusting it would flip the limb round; a clear bend
      // (over about 20 degrees) is trusted whatever the prior says.
      glm::vec3 hinge = aimed * limb_bend_normal(skeleton, j);
      if (w > 0.0f) {
        float agreement = smooth01((glm::dot(glm::normalize(bend), hinge) + 0.5f) / 0.5f);
        w *= std::max(agreement, smooth01((sin_bend - 0.15f) / 0.2f));
      }
      if (w > 0.0f) {
        glm::quat hinged = rotation_between_frames(o[child], limb_bend_normal(skeleton, j), dir, bend);
        if (glm::dot(hinged, aimed) < 0.0f) hinged = -hinged;
        aimed = glm::normalize(glm::slerp(aimed, hinged, w));
      }
    } else if (!hint && level_feet && (j == kLeftAnkle || j == kRightAnkle)) {
      aimed = level_about_axis(aimed, glm::normalize(dir), glm::vec3(1, 0, 0));
    }
    g[j] = aimed;
  }
  if (reach_limb_ends)
    for (int root : {kLeftHip, kRightHip, kLeftShoulder, kRightShoulder}) reach_limb_end(root, p, skeleton, q, g);

  JointRotations local{};
  local[0] = g[0];
  for (int j = 1; j < kNumJoints; ++j) local[j] = glm::normalize(glm::inverse(g[parents[j]]) * g[j]);
  return local;
}

// Consecutive frames in the same quaternion hemisphere, joint by joint.
void align_hemispheres(std::vector<JointRotations>& rotations) {
  for (size_t t = 1; t < rotations.size(); ++t)
    for (int j = 0; j < kNumJoints; ++j)
      if (glm::dot(rotations[t][j], rotations[t - 1][j]) < 0.0f) rotations[t][j] = -rotations[t][j];
}

// Zero-phase Gaussian filter of the rotations (normalised weighted sums of
// hemisphere-aligned quaternions) and of the root; the kernel is cut at the
// ends and renormalised, so nothing lags or shrinks towards zero.
void smooth_motion(RotationMotion& m, float sigma) {
  const int frames = m.num_frames();
  if (!(sigma > 0.0f) || frames < 3) return;
  const int radius = std::max(1, static_cast<int>(std::ceil(3.0f * sigma)));
  std::vector<float> kernel(radius + 1);
  for (int k = 0; k <= radius; ++k) kernel[k] = std::exp(-0.5f * k * k / (sigma * sigma));
  const std::vector<JointRotations> rotations = m.rotations;
  const std::vector<glm::vec3> roots = m.root_positions;
  for (int t = 0; t < frames; ++t) {
    const int lo = std::max(0, t - radius), hi = std::min(frames - 1, t + radius);
    glm::vec3 root(0.0f);
    float total = 0.0f;
    for (int u = lo; u <= hi; ++u) {
      root += kernel[std::abs(u - t)] * roots[u];
      total += kernel[std::abs(u - t)];
    }
    m.root_positions[t] = root / total;
    for (int j = 0; j < kNumJoints; ++j) {
      const glm::quat& centre = rotations[t][j];
      glm::quat sum(0, 0, 0, 0);
      for (int u = lo; u <= hi; ++u) {
        glm::quat q = rotations[u][j];
        if (glm::dot(q, centre) < 0.0f) q = -q;
        float w = kernel[std::abs(u - t)];
        sum = glm::quat(sum.w + w * q.w, sum.x + w * q.x, sum.y + w * q.y, sum.z + w * q.z);
      }
      m.rotations[t][j] = glm::normalize(sum);
    }
  }
}

}  // namespace

std::array<glm::quat, kNumJoints> global_rotations(const JointRotations& local) {
  std::array<glm::quat, kNumJoints> g{};
  const auto& parents = smpl_parents();
  for (int j = 0; j < kNumJoints; ++j) g[j] = parents[j] < 0 ? local[j] : g[parents[j]] * local[j];
  return g;
}

JointPositions forward_kinematics(const Skeleton& skeleton, const glm::vec3& root, const JointRotations& local) {
  JointPositions p{};
  auto g = global_rotations(local);
  const auto& parents = smpl_parents();
  p[0] = root;
  for (int j = 1; j < kNumJoints; ++j) p[j] = p[parents[j]] + g[parents[j]] * skeleton.offsets[j];
  return p;
}

JointMotion forward_kinematics(const RotationMotion& motion) {
  JointMotion out;
  out.fps = motion.fps;
  out.frames.reserve(motion.rotations.size());
  for (int t = 0; t < motion.num_frames(); ++t)
    out.frames.push_back(forward_kinematics(motion.skeleton, motion.root_positions[t], motion.rotations[t]));
  return out;
}

std::array<float, 6> rotation_to_6d(const glm::quat& q) {
  glm::mat3 m = glm::mat3_cast(q);  // column-major: m[c] is column c
  return {m[0][0], m[0][1], m[0][2], m[1][0], m[1][1], m[1][2]};
}

glm::quat rotation_from_6d(const float* six) {
  glm::vec3 a(six[0], six[1], six[2]), b(six[3], six[4], six[5]);
  glm::vec3 c0 = glm::normalize(a);
  glm::vec3 c1 = b - glm::dot(c0, b) * c0;
  c1 = glm::normalize(c1);
  glm::vec3 c2 = glm::cross(c0, c1);
  return glm::normalize(glm::quat_cast(glm::mat3(c0, c1, c2)));
}

Skeleton estimate_skeleton(const JointMotion& motion) {
  Skeleton s = smpl_reference_skeleton();
  if (motion.frames.empty()) return s;
  const auto& parents = smpl_parents();
  std::vector<float> lengths(motion.frames.size());
  for (int j = 1; j < kNumJoints; ++j) {
    for (size_t t = 0; t < motion.frames.size(); ++t)
      lengths[t] = glm::length(motion.frames[t][j] - motion.frames[t][parents[j]]);
    std::nth_element(lengths.begin(), lengths.begin() + lengths.size() / 2, lengths.end());
    float median = lengths[lengths.size() / 2];
    s.offsets[j] = glm::normalize(s.offsets[j]) * median;
  }
  s.offsets[0] = {0, 0, 0};
  auto rest = s.rest_positions();
  s.offsets[0].y = 0.02f - std::min(rest[kLeftFoot].y, rest[kRightFoot].y);
  return s;
}

JointRotations rotations_from_positions(const JointPositions& p, const Skeleton& skeleton) {
  return solve_frame(p, skeleton, nullptr, true);
}

RotationMotion rotations_from_positions(const JointMotion& motion, const Skeleton& skeleton) {
  RotationMotion out;
  out.fps = motion.fps;
  out.skeleton = skeleton;
  out.root_positions.reserve(motion.frames.size());
  out.rotations.reserve(motion.frames.size());
  for (const auto& frame : motion.frames) {
    out.root_positions.push_back(frame[kPelvis]);
    out.rotations.push_back(solve_frame(frame, skeleton, nullptr, true));
  }
  align_hemispheres(out.rotations);
  return out;
}

RotationMotion solve_rotations(const JointMotion& joints, const Skeleton& skeleton, const SolveOptions& options) {
  const auto& names = smpl_joint_names();
  for (int j = 0; j < kNumJoints; ++j) {
    if (!finite(skeleton.offsets[j]))
      throw InvalidArgument("solve_rotations: skeleton offset of " + names[j] + " is not finite");
    if (j > 0 && !(skeleton.bone_length(j) > 1e-6f))
      throw InvalidArgument("solve_rotations: skeleton bone ending at " + names[j] + " has zero length");
  }
  if (!std::isfinite(options.smoothing) || options.smoothing < 0.0f)
    throw InvalidArgument("solve_rotations: smoothing must be a finite number >= 0, got " +
                          std::to_string(options.smoothing));
  const int frames = joints.num_frames();
  if (!options.hints.empty() && static_cast<int>(options.hints.size()) != frames)
    throw InvalidArgument("solve_rotations: " + std::to_string(options.hints.size()) + " hint frames for " +
                          std::to_string(frames) + " joint frames");
  for (int t = 0; t < frames; ++t)
    for (int j = 0; j < kNumJoints; ++j)
      if (!finite(joints.frames[t][j]))
        throw DataError("joint positions", "frame " + std::to_string(t) + ", joint " + names[j] + " is not finite");
  std::vector<JointRotations> hints = options.hints;
  for (size_t t = 0; t < hints.size(); ++t)
    for (int j = 0; j < kNumJoints; ++j) {
      glm::quat& h = hints[t][j];
      float n = std::sqrt(h.w * h.w + h.x * h.x + h.y * h.y + h.z * h.z);
      if (!std::isfinite(n) || n < 1e-6f)
        throw DataError("hint rotations", "frame " + std::to_string(t) + ", joint " + names[j] +
                                              " is not a finite rotation");
      h = glm::quat(h.w / n, h.x / n, h.y / n, h.z / n);
    }

  RotationMotion out;
  out.fps = joints.fps;
  out.skeleton = skeleton;
  out.root_positions.reserve(frames);
  out.rotations.reserve(frames);
  for (int t = 0; t < frames; ++t) {
    out.root_positions.push_back(joints.frames[t][kPelvis]);
    out.rotations.push_back(
        solve_frame(joints.frames[t], skeleton, hints.empty() ? nullptr : &hints[t], options.level_feet,
                    options.reach_limb_ends));
  }
  align_hemispheres(out.rotations);
  smooth_motion(out, options.smoothing);
  align_hemispheres(out.rotations);
  return out;
}

glm::vec3 facing_direction(const JointPositions& p) {
  glm::vec3 across = (p[kFacingJoints[0]] - p[kFacingJoints[1]]) + (p[kFacingJoints[2]] - p[kFacingJoints[3]]);
  glm::vec3 forward = glm::cross(glm::vec3(0, 1, 0), across);
  forward.y = 0.0f;
  float n = glm::length(forward);
  return n > 1e-8f ? forward / n : glm::vec3(0, 0, 1);
}

glm::quat facing_to_z(const JointPositions& p) {
  glm::vec3 f = facing_direction(p);
  float angle = std::atan2(f.x, f.z);  // heading measured from +Z towards +X
  return glm::angleAxis(-angle, glm::vec3(0, 1, 0));
}

}  // namespace umf
