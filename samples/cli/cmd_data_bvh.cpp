// `umf data bvh --clip SOURCE --out FILE.bvh`: writes one clip as a BVH on the
// SMPL-22 skeleton. SOURCE is a HumanML3D new_joints .npy (T x 22 x 3, 20 fps),
// an InterHuman person .npy (T x 262, 30 fps), a data-set folder with --id
// (and --person for InterHuman), or any BVH file Assimp reads (mapped by
// joint name). Joint positions become rotations on the clip's own median
// skeleton (estimate_skeleton + rotations_from_positions).
#include <cctype>
#include <cmath>
#include <filesystem>
#include <iostream>
#include <memory>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "commands.h"
#include "number_checks.h"
#include "umf/atomic_file.h"
#include "umf/core/error.h"
#include "umf/core/features.h"
#include "umf/core/motion_ops.h"
#include "umf/core/npy.h"
#include "umf/retarget/bvh.h"

namespace umf::cli {
namespace {

namespace fs = std::filesystem;

struct BvhOptions {
  std::string clip;
  std::string id;
  int person = 1;
  float source_fps = 0.0f;  // 0: 20 for HumanML3D joints, 30 for InterHuman features
  float fps = 0.0f;         // 0: keep the source's frame rate
  std::string units = "m";
  std::string out;
  std::string positions_json;
};

JointMotion motion_from_npy(const std::string& path, float source_fps) {
  FloatArray a = read_npy(path);
  for (float v : a.data)
    if (!std::isfinite(v)) throw DataError(path, "contains NaN or Inf values");
  if (a.shape.size() == 3 && a.shape[1] == kNumJoints && a.shape[2] == 3) {
    JointMotion m;
    m.fps = source_fps > 0.0f ? source_fps : 20.0f;
    for (int64_t t = 0; t < a.rows(); ++t) {
      JointPositions p{};
      for (int j = 0; j < kNumJoints; ++j) p[j] = {a.row(t)[3 * j], a.row(t)[3 * j + 1], a.row(t)[3 * j + 2]};
      m.frames.push_back(p);
    }
    return m;
  }
  if (a.shape.size() == 2 && a.shape[1] == kFeatureDim) return positions_from_features(a, source_fps > 0.0f ? source_fps : 30.0f);
  std::string shape;
  for (size_t i = 0; i < a.shape.size(); ++i) shape += (i ? " x " : "") + std::to_string(a.shape[i]);
  throw DataError(path, "expected HumanML3D joints (T x 22 x 3) or InterHuman features (T x 262), found " + shape);
}

JointMotion load_source(const BvhOptions& o) {
  const fs::path src(o.clip);
  if (fs::is_directory(src)) {
    if (o.id.empty()) throw InvalidArgument("--clip " + o.clip + " is a folder: give the clip with --id");
    if (fs::is_directory(src / "new_joints")) return motion_from_npy((src / "new_joints" / (o.id + ".npy")).string(), o.source_fps);
    fs::path p = src / "motions_processed" / ("person" + std::to_string(o.person)) / (o.id + ".npy");
    if (fs::is_directory(src / "motions_processed")) return motion_from_npy(p.string(), o.source_fps);
    throw DataError(o.clip, "not a HumanML3D (new_joints/) or InterHuman (motions_processed/) folder");
  }
  if (!fs::exists(src)) throw DataError(o.clip, "no such file or folder");
  std::string ext = src.extension().string();
  for (auto& c : ext) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  if (ext == ".bvh") {
    BvhMapReport report;
    JointMotion m = map_to_smpl22(read_bvh(o.clip), {}, &report);
    std::cerr << o.clip << ": " << m.num_frames() << " frames at " << m.fps << " fps, units " << report.unit
              << ", standing height " << report.standing_height << " m\n";
    return m;
  }
  if (ext == ".npy") return motion_from_npy(o.clip, o.source_fps);
  throw DataError(o.clip, "unknown clip type (expected .bvh, .npy or a data-set folder)");
}

// The written file as read back through the BVH reader: joint world
// positions in metres, for inspection and for tests in other programs.
void write_positions_json(const std::string& bvh_path, float metres_per_unit, const std::string& json_path) {
  BvhClip clip = read_bvh(bvh_path);
  nlohmann::json j;
  j["fps"] = clip.fps;
  j["frames"] = clip.num_frames();
  const auto& names = smpl_joint_names();
  j["joints"] = names;
  nlohmann::json frames = nlohmann::json::array();
  for (int t = 0; t < clip.num_frames(); ++t) {
    nlohmann::json f = nlohmann::json::array();
    for (const auto& name : names) {
      const glm::vec3 p = clip.positions[t][clip.find(name)] * metres_per_unit;
      f.push_back({p.x, p.y, p.z});
    }
    frames.push_back(f);
  }
  j["positions"] = frames;
  write_file_atomic(json_path, j.dump());
}

void run_bvh(const BvhOptions& o) {
  JointMotion m = load_source(o);
  if (m.num_frames() < 2) throw DataError(o.clip, "clip has fewer than 2 frames");
  if (o.fps > 0.0f && o.fps != m.fps) m = resample(m, o.fps);
  RotationMotion r = rotations_from_positions(m, estimate_skeleton(m));
  BvhWriteOptions w;
  w.units = o.units == "cm" ? BvhUnits::kCentimetres : BvhUnits::kMetres;
  write_bvh(o.out, r, w);
  std::cout << "wrote " << o.out << ": " << r.num_frames() << " frames at " << r.fps << " fps, SMPL-22 skeleton "
            << r.skeleton.rest_height() << " m to the head joint, units " << o.units << "\n";
  if (!o.positions_json.empty()) write_positions_json(o.out, o.units == "cm" ? 0.01f : 1.0f, o.positions_json);
}

}  // namespace

void add_data_bvh_command(CLI::App& data) {
  auto o = std::make_shared<BvhOptions>();
  CLI::App* cmd = data.add_subcommand("bvh", "Write a clip (HumanML3D/InterHuman npy, data-set clip, or BVH) as an SMPL-22 BVH");
  cmd->add_option("--clip", o->clip, "Source: .npy (T x 22 x 3 or T x 262), .bvh, or a data-set folder with --id")
      ->required();
  cmd->add_option("--out", o->out, "Output .bvh file")->required();
  cmd->add_option("--id", o->id, "Clip ID when --clip is a data-set folder");
  cmd->add_option("--person", o->person, "InterHuman person number")->capture_default_str()->check(at_least(1));
  cmd->add_option("--source-fps", o->source_fps, "Frame rate of an .npy source (default 20 for joints, 30 for features)")
      ->check(at_least(0));
  cmd->add_option("--fps", o->fps, "Output frame rate (default: the source's)")->check(at_least(0));
  cmd->add_option("--units", o->units, "Output length unit")->capture_default_str()->check(CLI::IsMember({"m", "cm"}));
  cmd->add_option("--positions-json", o->positions_json,
                  "Also write the output's joint world positions (metres) as read back by the BVH reader");
  cmd->callback([o] { run_bvh(*o); });
}

}  // namespace umf::cli
