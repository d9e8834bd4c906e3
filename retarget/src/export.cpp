#include "umf/retarget/export.h"

#include <algorithm>
#include <cctype>
#include <filesystem>
#include <set>
#include <optional>

#include "umf/error.h"
#include "umf/retarget/bone_map.h"
#include "umf/retarget/bvh.h"
#include "umf/retarget/fbx.h"
#include "umf/retarget/foot_lock.h"
#include "umf/retarget/gltf.h"
#include "umf/retarget/retarget.h"
#include "umf/retarget/rig_io.h"

namespace umf {

namespace fs = std::filesystem;

namespace {
std::string lower_extension(const std::string& path) {
  std::string ext = fs::path(path).extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return std::tolower(c); });
  return ext;
}

BoneMap resolve_bone_map(const Rig& rig, const ExportOptions& o) {
  if (o.bone_map.empty() || o.bone_map == "auto") return detect_bone_map(rig, nullptr, o.rig.empty() ? "rig" : o.rig);
  if (lower_extension(o.bone_map) == ".json") return bone_map_from_json(o.bone_map);
  return match_bone_map_preset(rig, o.bone_map);
}

// File-system safe agent name for per-agent BVH files.
std::string file_part(const std::string& name) {
  std::string out;
  for (char c : name) out += std::isalnum(static_cast<unsigned char>(c)) || c == '-' || c == '_' ? c : '_';
  return out.empty() ? "agent" : out;
}

// The largest distance, over all frames, at which an agent's own rotations
// may miss its joints and still be taken as they are (JSON rounding is far below).
constexpr float kGivenRotationsTolerance = 1e-3f;  // metres

// An agent whose rotations already reproduce its joints on one fixed
// skeleton, as `umf generate` writes them after its solve: its motion as it
// is. Solving it again would smooth it and lock its feet a second time.
std::optional<RotationMotion> motion_as_given(const AgentMotion& agent, const Skeleton& skeleton) {
  const auto& frames = agent.joints.frames;
  if (frames.empty() || agent.rotations.size() != frames.size()) return std::nullopt;
  RotationMotion m;
  m.fps = agent.joints.fps;
  m.skeleton = skeleton;
  m.rotations = agent.rotations;
  m.root_positions.reserve(frames.size());
  for (size_t t = 0; t < frames.size(); ++t) {
    JointPositions fk = forward_kinematics(m.skeleton, frames[t][0], agent.rotations[t]);
    for (int j = 0; j < kNumJoints; ++j)
      if (glm::distance(fk[j], frames[t][j]) > kGivenRotationsTolerance) return std::nullopt;
    m.root_positions.push_back(frames[t][0]);
  }
  return m;
}

}  // namespace

RotationMotion export_motion(const AgentMotion& agent, const ExportOptions& o) {
  const Skeleton skeleton = estimate_skeleton(agent.joints);
  if (auto given = motion_as_given(agent, skeleton)) return *given;
  SolveOptions solve;
  solve.hints = agent.rotations;
  solve.smoothing = o.smoothing;
  solve.reach_limb_ends = true;
  RotationMotion motion = solve_rotations(agent.joints, skeleton, solve);
  if (o.lock_feet) lock_feet(motion, agent.contacts);
  return motion;
}

ExportFormat export_format_for(const std::string& path) {
  const std::string ext = lower_extension(path);
  if (ext == ".json") return ExportFormat::kJson;
  if (ext == ".bvh") return ExportFormat::kBvh;
  if (ext == ".fbx") return ExportFormat::kFbx;
  if (ext == ".gltf" || ext == ".glb") return ExportFormat::kGltf;
  throw InvalidArgument("cannot tell the export format of '" + path +
                        "': use .json, .bvh, .fbx, .gltf or .glb");
}

std::vector<RigAnimation> scene_animations(const Scene& scene, const ExportOptions& o) {
  validate_scene(scene, "scene");
  Rig rig;
  BoneMap map;
  const bool retargeting = o.rig_data || !o.rig.empty();
  if (retargeting) {
    rig = o.rig_data ? *o.rig_data : read_rig(o.rig);
    map = resolve_bone_map(rig, o);
  }
  std::vector<RigAnimation> out;
  for (const auto& agent : scene.agents) {
    RotationMotion motion = export_motion(agent, o);
    if (!retargeting) {
      RigAnimation a = smpl_rig_animation(motion, agent.name);
      if (o.in_place)
        for (auto& root : a.root_translations) root.x = root.z = 0.0f;
      out.push_back(std::move(a));
    } else {
      RetargetOptions r;
      r.in_place = o.in_place;
      r.name = agent.name;
      out.push_back(retarget(motion, rig, map, r));
    }
  }
  return out;
}

ExportOptions checked_export_options(const std::string& path, ExportOptions o) {
  const ExportFormat format = export_format_for(path);
  if (format == ExportFormat::kGltf && o.z_up)
    throw InvalidArgument("glTF is Y-up by definition: drop the Z-up option for " + path);
  if (format != ExportFormat::kJson && (o.rig_data || !o.rig.empty())) {
    if (!o.rig_data) o.rig_data = std::make_shared<const Rig>(read_rig(o.rig));
    resolve_bone_map(*o.rig_data, o);
  }
  return o;
}

std::vector<std::string> export_scene(const Scene& scene, const std::string& path, const ExportOptions& options) {
  const ExportFormat format = export_format_for(path);
  const ExportOptions o = checked_export_options(path, options);
  const fs::path target(path);
  const fs::path dir = target.has_parent_path() ? target.parent_path() : fs::path(".");
  if (!fs::is_directory(dir)) throw DataError(path, "output folder does not exist");
  if (format == ExportFormat::kJson) {
    write_scene_json(path, scene);
    return {path};
  }
  std::vector<RigAnimation> agents = scene_animations(scene, o);
  if (format == ExportFormat::kFbx) {
    FbxWriteOptions f;
    f.up_axis = o.z_up ? FbxUpAxis::kZ : FbxUpAxis::kY;
    write_fbx(path, agents, f);
    return {path};
  }
  if (format == ExportFormat::kGltf) {
    write_gltf(path, agents);
    return {path};
  }
  BvhWriteOptions b;
  b.up = o.z_up ? BvhUpAxis::kZ : BvhUpAxis::kY;
  b.units = o.bvh_centimetres ? BvhUnits::kCentimetres : BvhUnits::kMetres;
  validate_animations(agents, path);
  std::vector<std::string> paths;
  std::set<std::string> taken;
  for (size_t i = 0; i < agents.size(); ++i) {
    if (agents.size() == 1) {
      paths.push_back(path);
      break;
    }
    // Names that differ only in characters a file name cannot hold ("a b",
    // "a_b") get the person's number too, so that no file overwrites another.
    std::string stem = target.stem().string() + "_" + file_part(agents[i].name);
    if (taken.count(stem)) stem += "_" + std::to_string(i + 1);
    taken.insert(stem);
    paths.push_back((dir / (stem + target.extension().string())).string());
  }
  std::vector<std::string> written;
  try {
    for (size_t i = 0; i < agents.size(); ++i) {
      write_bvh(paths[i], agents[i], b);
      written.push_back(paths[i]);
    }
  } catch (...) {
    // One scene, one outcome: the agents written before the failure go too.
    for (const auto& p : written) fs::remove(p);
    throw;
  }
  return written;
}

}  // namespace umf
