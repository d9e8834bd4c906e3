#include "umf/retarget/rig.h"

#include <cmath>
#include <unordered_set>

#include <glm/gtc/matrix_transform.hpp>

#include "umf/error.h"

namespace umf {

namespace {
bool finite(const glm::vec3& v) { return std::isfinite(v.x) && std::isfinite(v.y) && std::isfinite(v.z); }
bool finite(const glm::quat& q) {
  return std::isfinite(q.w) && std::isfinite(q.x) && std::isfinite(q.y) && std::isfinite(q.z);
}
glm::mat4 local_transform(const glm::vec3& translation, const glm::quat& rotation) {
  return glm::translate(glm::mat4(1.0f), translation) * glm::mat4_cast(rotation);
}
}  // namespace

int Rig::find(const std::string& name) const {
  for (int b = 0; b < bone_count(); ++b)
    if (bone_names[b] == name) return b;
  return -1;
}

void validate_rig(const Rig& rig, const std::string& source) {
  const size_t n = rig.bone_names.size();
  if (n == 0) throw DataError(source, "the rig has no bones");
  if (rig.parents.size() != n || rig.rest_translations.size() != n || rig.rest_rotations.size() != n)
    throw DataError(source, "the rig's name, parent and rest arrays have different sizes");
  std::unordered_set<std::string> seen;
  for (size_t b = 0; b < n; ++b) {
    const std::string& name = rig.bone_names[b];
    if (name.empty()) throw DataError(source, "bone " + std::to_string(b) + " has no name");
    if (!seen.insert(name).second) throw DataError(source, "duplicate bone name '" + name + "'");
    const int p = rig.parents[b];
    if (b == 0 && p != -1) throw DataError(source, "the first bone '" + name + "' must be the root (parent -1)");
    if (b > 0 && p == -1) throw DataError(source, "more than one root bone ('" + rig.bone_names[0] + "', '" + name + "')");
    if (b > 0 && (p < 0 || p >= static_cast<int>(b)))
      throw DataError(source, "bone '" + name + "' has parent " + std::to_string(p) +
                                  ", which is not an earlier bone (cyclic or unordered hierarchy)");
    if (!finite(rig.rest_translations[b]) || !finite(rig.rest_rotations[b]))
      throw DataError(source, "bone '" + name + "' has a non-finite rest transform");
  }
}

std::vector<glm::mat4> rig_world_transforms(const Rig& rig, const glm::vec3& root_translation,
                                            const std::vector<glm::quat>& rotations) {
  std::vector<glm::mat4> world(rig.bone_count());
  for (int b = 0; b < rig.bone_count(); ++b) {
    const glm::vec3& t = b == 0 ? root_translation : rig.rest_translations[b];
    glm::mat4 local = local_transform(t, rotations[b]);
    world[b] = b == 0 ? local : world[rig.parents[b]] * local;
  }
  return world;
}

std::vector<glm::mat4> rig_rest_world_transforms(const Rig& rig) {
  return rig_world_transforms(rig, rig.rest_translations.empty() ? glm::vec3(0.0f) : rig.rest_translations[0],
                              rig.rest_rotations);
}

void validate_animation(const RigAnimation& a, const std::string& source) {
  validate_rig(a.rig, source);
  if (!(a.fps > 0.0f) || !std::isfinite(a.fps)) throw DataError(source, "fps must be positive");
  if (a.rotations.empty()) throw DataError(source, "the animation has no frames");
  if (a.root_translations.size() != a.rotations.size())
    throw DataError(source, "root translations and rotations have different frame counts");
  for (int t = 0; t < a.num_frames(); ++t) {
    if (static_cast<int>(a.rotations[t].size()) != a.rig.bone_count())
      throw DataError(source, "frame " + std::to_string(t) + " has " + std::to_string(a.rotations[t].size()) +
                                  " rotations for " + std::to_string(a.rig.bone_count()) + " bones");
    if (!finite(a.root_translations[t])) throw DataError(source, "frame " + std::to_string(t) + ": non-finite root");
    for (const auto& q : a.rotations[t])
      if (!finite(q)) throw DataError(source, "frame " + std::to_string(t) + ": non-finite rotation");
  }
}

void validate_animations(const std::vector<RigAnimation>& agents, const std::string& source) {
  if (agents.empty()) throw DataError(source, "no agents to write");
  std::unordered_set<std::string> names;
  for (const auto& a : agents) {
    validate_animation(a, source);
    if (a.name.empty()) throw DataError(source, "an agent has no name");
    if (!names.insert(a.name).second) throw DataError(source, "duplicate agent name '" + a.name + "'");
    if (a.fps != agents[0].fps)
      throw DataError(source, "agents have different frame rates (" + std::to_string(agents[0].fps) + " and " +
                                  std::to_string(a.fps) + " fps)");
  }
}

std::vector<std::vector<glm::vec3>> animation_world_positions(const RigAnimation& a) {
  std::vector<std::vector<glm::vec3>> out(a.num_frames());
  for (int t = 0; t < a.num_frames(); ++t) {
    auto world = rig_world_transforms(a.rig, a.root_translations[t], a.rotations[t]);
    out[t].resize(world.size());
    for (size_t b = 0; b < world.size(); ++b) out[t][b] = glm::vec3(world[b][3]);
  }
  return out;
}

Rig smpl_rig(const Skeleton& skeleton) {
  Rig rig;
  const auto& names = smpl_joint_names();
  const auto& parents = smpl_parents();
  for (int j = 0; j < kNumJoints; ++j) {
    rig.bone_names.push_back(names[j]);
    rig.parents.push_back(parents[j]);
    rig.rest_translations.push_back(skeleton.offsets[j]);
    rig.rest_rotations.push_back(glm::quat(1.0f, 0.0f, 0.0f, 0.0f));
  }
  return rig;
}

RigAnimation smpl_rig_animation(const RotationMotion& motion, const std::string& name) {
  // SMPL's local rotation of joint j turns j's children, which is exactly a
  // bone's rotation about its own origin in the rig convention.
  RigAnimation a;
  a.name = name;
  a.fps = motion.fps;
  a.rig = smpl_rig(motion.skeleton);
  a.root_translations = motion.root_positions;
  a.rotations.reserve(motion.rotations.size());
  for (const auto& frame : motion.rotations) a.rotations.emplace_back(frame.begin(), frame.end());
  return a;
}

}  // namespace umf
