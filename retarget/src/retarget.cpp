#include "umf/retarget/retarget.h"

#include <algorithm>
#include <cmath>
#include <set>

#include <glm/geometric.hpp>
#include <glm/gtx/quaternion.hpp>
#include <glm/mat3x3.hpp>

#include "umf/error.h"

namespace umf {
namespace {

// The SMPL joint whose position fixes joint j's bone direction, -1 for leaves.
// The pelvis is oriented by a frame instead; the chest points at the neck.
constexpr std::array<int, kNumJoints> kDirectionChild = {
    -1, kLeftKnee, kRightKnee, kSpine2, kLeftAnkle, kRightAnkle, kSpine3, kLeftFoot, kRightFoot, kNeck, -1, -1,
    kHead, kLeftShoulder, kRightShoulder, -1, kLeftElbow, kRightElbow, kLeftWrist, kRightWrist, -1, -1};

// Orthonormal frame with a along x and b in the xy plane.
glm::mat3 frame_from(const glm::vec3& a, const glm::vec3& b) {
  glm::vec3 x = glm::normalize(a);
  glm::vec3 z = glm::cross(x, b);
  if (glm::length(z) < 1e-8f) z = glm::cross(x, std::abs(x.y) < 0.9f ? glm::vec3(0, 1, 0) : glm::vec3(1, 0, 0));
  z = glm::normalize(z);
  return glm::mat3(x, glm::cross(z, x), z);
}

// Shortest rotation taking direction a onto direction b (any axis when opposite).
glm::quat swing(const glm::vec3& a, const glm::vec3& b) {
  const glm::vec3 an = glm::normalize(a), bn = glm::normalize(b);
  if (glm::dot(an, bn) < -0.999999f) {
    glm::vec3 axis = glm::cross(an, glm::vec3(1, 0, 0));
    if (glm::length(axis) < 1e-6f) axis = glm::cross(an, glm::vec3(0, 1, 0));
    return glm::angleAxis(glm::pi<float>(), glm::normalize(axis));
  }
  return glm::rotation(an, bn);
}

std::string joint_list(const std::vector<int>& joints) {
  std::string s;
  for (int j : joints) s += (s.empty() ? "" : ", ") + smpl_joint_names()[j];
  return s;
}

}  // namespace

RigAnimation retarget(const RotationMotion& source, const Rig& target, const BoneMap& map,
                      const RetargetOptions& options, RetargetReport* report) {
  if (source.num_frames() < 1) throw InvalidArgument("retarget: the source motion has no frames");
  if (source.root_positions.size() != source.rotations.size())
    throw InvalidArgument("retarget: the source motion's root positions and rotations differ in length");
  if (!(source.fps > 0.0f)) throw InvalidArgument("retarget: the source motion's fps must be positive");
  // A rig has no name of its own: it is named by its root bone.
  const std::string rig_name = "with root bone '" + (target.bone_names.empty() ? "(none)" : target.bone_names.front()) + "'";
  validate_rig(target, "retarget target rig " + rig_name);
  const int n = target.bone_count();

  // Bones of the map on this rig.
  std::array<int, kNumJoints> idx;
  idx.fill(-1);
  std::vector<int> joint_of(n, -1);
  for (int j = 0; j < kNumJoints; ++j) {
    if (!map.mapped(j)) continue;
    const int b = find_bone(target, map.bones[j]);
    if (b < 0)
      throw InvalidArgument("retarget: the bone map gives '" + map.bones[j] + "' for " + smpl_joint_names()[j] +
                            ", which the rig " + rig_name + " does not have");
    if (joint_of[b] >= 0)
      throw InvalidArgument("retarget: bone '" + target.bone_names[b] + "' is mapped to both " +
                            smpl_joint_names()[joint_of[b]] + " and " + smpl_joint_names()[j]);
    idx[j] = b;
    joint_of[b] = j;
  }
  std::vector<int> missing;
  for (int j : {kPelvis, kLeftHip, kRightHip, kLeftKnee, kRightKnee, kLeftAnkle, kRightAnkle})
    if (idx[j] < 0) missing.push_back(j);
  if (!missing.empty())
    throw InvalidArgument("retarget onto the rig " + rig_name + ": the bone map leaves " + joint_list(missing) +
                          " unmapped (the pelvis, both hips, knees and ankles are required)");

  // Rest poses: the target's world frames, the source's T-pose positions.
  std::vector<glm::quat> rest_rot(n);
  std::vector<glm::vec3> rest_pos(n);
  for (int b = 0; b < n; ++b) {
    const int p = target.parents[b];
    rest_rot[b] = p < 0 ? target.rest_rotations[b] : glm::normalize(rest_rot[p] * target.rest_rotations[b]);
    rest_pos[b] = p < 0 ? target.rest_translations[b] : rest_pos[p] + rest_rot[p] * target.rest_translations[b];
  }
  const Skeleton& skeleton = source.skeleton;
  const auto source_rest = skeleton.rest_positions();
  const auto& smpl_parent = smpl_parents();

  // Whole-body alignment: target pelvis frame onto the source's.
  glm::vec3 up_t(0, 1, 0), up_s(0, 1, 0);
  for (int j : {kNeck, kSpine3, kSpine2, kSpine1, kHead})
    if (idx[j] >= 0 && glm::length(rest_pos[idx[j]] - rest_pos[idx[kPelvis]]) > 1e-4f) {
      up_t = rest_pos[idx[j]] - rest_pos[idx[kPelvis]];
      up_s = source_rest[j] - source_rest[kPelvis];
      break;
    }
  const glm::vec3 across_t = rest_pos[idx[kLeftHip]] - rest_pos[idx[kRightHip]];
  const glm::vec3 across_s = source_rest[kLeftHip] - source_rest[kRightHip];
  if (glm::length(across_t) < 1e-5f)
    throw InvalidArgument("retarget onto the rig " + rig_name + ": the two hip bones sit at the same point");
  const glm::quat body = glm::normalize(
      glm::quat_cast(frame_from(across_s, up_s) * glm::transpose(frame_from(across_t, up_t))));

  // Per joint: the rest alignment A_j (target rest world -> source rest world).
  std::array<glm::quat, kNumJoints> align;
  for (int j = 0; j < kNumJoints; ++j) {
    align[j] = j == 0 ? body : align[smpl_parent[j]];
    const int c = kDirectionChild[j];
    if (j == 0 || c < 0 || idx[j] < 0 || idx[c] < 0) continue;
    const glm::vec3 dir_t = body * (rest_pos[idx[c]] - rest_pos[idx[j]]);
    const glm::vec3 dir_s = skeleton.offsets[c];
    if (glm::length(dir_t) < 1e-5f || glm::length(dir_s) < 1e-6f) continue;  // coincident origins
    align[j] = glm::normalize(swing(dir_t, dir_s) * body);
  }

  // Root placement. Hip height is measured with the legs straightened (pelvis
  // above the hip joints + thigh + shin + ankle above the lowest foot joint), so
  // rest poses with splayed or bent legs (CMU's) still scale correctly.
  auto straight_leg_height = [](const glm::vec3& pelvis, const glm::vec3 hip[2], const glm::vec3 knee[2],
                                const glm::vec3 ankle[2], float lowest_foot) {
    float h = 0.0f;
    for (int side = 0; side < 2; ++side)
      h += 0.5f * ((pelvis.y - hip[side].y) + glm::length(knee[side] - hip[side]) +
                   glm::length(ankle[side] - knee[side]) + (ankle[side].y - lowest_foot));
    return h;
  };
  const float source_feet = std::min({source_rest[kLeftAnkle].y, source_rest[kRightAnkle].y,
                                      source_rest[kLeftFoot].y, source_rest[kRightFoot].y});
  std::vector<int> foot_bones;
  for (int j : {kLeftAnkle, kRightAnkle, kLeftFoot, kRightFoot})
    if (idx[j] >= 0) foot_bones.push_back(idx[j]);
  float target_feet = 1e30f;
  for (int b : foot_bones) target_feet = std::min(target_feet, rest_pos[b].y);
  const glm::vec3 s_hip[2] = {source_rest[kLeftHip], source_rest[kRightHip]};
  const glm::vec3 s_knee[2] = {source_rest[kLeftKnee], source_rest[kRightKnee]};
  const glm::vec3 s_ankle[2] = {source_rest[kLeftAnkle], source_rest[kRightAnkle]};
  const glm::vec3 t_hip[2] = {rest_pos[idx[kLeftHip]], rest_pos[idx[kRightHip]]};
  const glm::vec3 t_knee[2] = {rest_pos[idx[kLeftKnee]], rest_pos[idx[kRightKnee]]};
  const glm::vec3 t_ankle[2] = {rest_pos[idx[kLeftAnkle]], rest_pos[idx[kRightAnkle]]};
  const float source_hip = straight_leg_height(source_rest[kPelvis], s_hip, s_knee, s_ankle, source_feet);
  const float target_hip = straight_leg_height(rest_pos[idx[kPelvis]], t_hip, t_knee, t_ankle, target_feet);
  if (!(source_hip > 0.0f)) throw InvalidArgument("retarget: the source skeleton's pelvis is not above its feet");
  if (!(target_hip > 0.0f) || !(rest_pos[idx[kPelvis]].y > target_feet))
    throw InvalidArgument("retarget onto the rig " + rig_name + ": the pelvis is not above the feet in the rest pose");
  const float scale = target_hip / source_hip;
  // Floor: the lowest rest point of the feet (ankle subtrees), unless the rig already stands on y = 0.
  std::vector<char> in_feet(n, 0);
  for (int b = 0; b < n; ++b) {
    const int p = target.parents[b];
    in_feet[b] = (b == idx[kLeftAnkle] || b == idx[kRightAnkle] || (p >= 0 && in_feet[p])) ? 1 : 0;
  }
  float floor = target_feet;
  for (int b = 0; b < n; ++b)
    if (in_feet[b]) floor = std::min(floor, rest_pos[b].y);
  if (std::abs(floor) < 0.1f * target_hip) floor = 0.0f;
  const float clearance = target_feet - floor;
  const float horizontal_scale = options.scale_root_motion ? scale : 1.0f;
  const glm::vec3 pelvis_rest = rest_pos[idx[kPelvis]];

  // Bones from the root down to the pelvis: the root translation puts the pelvis in place.
  std::vector<int> to_pelvis;
  for (int b = idx[kPelvis]; b > 0; b = target.parents[b]) to_pelvis.push_back(b);

  RigAnimation out;
  out.name = options.name;
  out.fps = source.fps;
  out.rig = target;
  const int frames = source.num_frames();
  out.root_translations.resize(frames);
  out.rotations.assign(frames, std::vector<glm::quat>(n));
  std::vector<glm::quat> world(n);
  std::vector<glm::vec3> position(n);
  float lowest_foot = 1e30f;
  for (int t = 0; t < frames; ++t) {
    const auto global = global_rotations(source.rotations[t]);
    auto& local = out.rotations[t];
    for (int b = 0; b < n; ++b) {
      const int p = target.parents[b];
      const int j = joint_of[b];
      world[b] = j >= 0 ? glm::normalize(global[j] * align[j] * rest_rot[b])
                        : (p < 0 ? target.rest_rotations[b] : glm::normalize(world[p] * target.rest_rotations[b]));
      local[b] = p < 0 ? world[b] : glm::normalize(glm::inverse(world[p]) * world[b]);
      if (t > 0 && glm::dot(local[b], out.rotations[t - 1][b]) < 0.0f) local[b] = -local[b];
    }
    const glm::vec3& src = source.root_positions[t];
    glm::vec3 pelvis;
    pelvis.y = scale * (src.y - source_feet) + clearance;
    pelvis.x = options.in_place ? pelvis_rest.x : pelvis_rest.x + horizontal_scale * (src.x - source_rest[kPelvis].x);
    pelvis.z = options.in_place ? pelvis_rest.z : pelvis_rest.z + horizontal_scale * (src.z - source_rest[kPelvis].z);
    glm::vec3 offset(0.0f);
    for (int b : to_pelvis) offset += world[target.parents[b]] * target.rest_translations[b];
    out.root_translations[t] = pelvis - offset;

    position[0] = out.root_translations[t];
    for (int b = 1; b < n; ++b) position[b] = position[target.parents[b]] + world[target.parents[b]] * target.rest_translations[b];
    for (int b : foot_bones) lowest_foot = std::min(lowest_foot, position[b].y);
  }

  if (report) {
    report->root_scale = scale;
    report->source_hip_height = source_hip;
    report->target_hip_height = target_hip;
    report->floor_shift = -floor;
    report->rest_foot_clearance = clearance;
    report->lowest_foot_height = lowest_foot;
    report->mapped_bones = 0;
    for (int b = 0; b < n; ++b) report->mapped_bones += joint_of[b] >= 0 ? 1 : 0;
    report->unmapped_bones = n - report->mapped_bones;
  }
  return out;
}

}  // namespace umf
