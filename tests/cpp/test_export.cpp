// FBX and glTF export: real CMU motion on SMPL-22 rigs (and a rig whose bone
// frames are turned arbitrarily, like rigs with bone rolls) written as FBX,
// GLB and .gltf, imported back with Assimp, and every bone's world position
// at every frame composed from the imported node animation and compared with
// the rig's own forward kinematics. Plus the errors bad input gives, and the
// time to write a 10-agent scene.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <limits>
#include <map>
#include <random>
#include <set>
#include <stdexcept>

#include <unistd.h>

#include <assimp/DefaultLogger.hpp>
#include <assimp/Importer.hpp>
#include <assimp/LogStream.hpp>
#include <assimp/metadata.h>
#include <assimp/scene.h>
#include <gtest/gtest.h>
#include <glm/geometric.hpp>
#include <glm/gtc/matrix_transform.hpp>
#include <glm/gtx/quaternion.hpp>

#include "test_util.h"
#include "umf/error.h"
#include "umf/retarget/bvh.h"
#include "umf/retarget/export.h"
#include "umf/retarget/foot_lock.h"
#include "umf/retarget/fbx.h"
#include "umf/retarget/gltf.h"
#include "umf/retarget/rig.h"

using namespace umf;
namespace fs = std::filesystem;

namespace {

const std::string kCmuClip = "/usr/share/assimp/models/BVH/01_01.bvh";

fs::path temp_dir() { return umf::test::scratch_dir("export"); }

std::string temp_path(const std::string& name) { return (temp_dir() / name).string(); }

// CMU 01_01 (120 fps) mapped to SMPL-22 and taken at 30 fps from `first`.
JointMotion cmu_window(int first, int count) {
  static const JointMotion full = map_to_smpl22(read_bvh(kCmuClip));
  const int step = std::max(1, static_cast<int>(std::lround(full.fps / 30.0f)));
  JointMotion m;
  m.fps = full.fps / step;
  for (int i = 0; i < count; ++i) m.frames.push_back(full.frames.at(first + i * step));
  return m;
}

// A CMU window solved to rotations on a skeleton, moved by `offset`.
RigAnimation cmu_agent(const std::string& name, int first, int count, const glm::vec3& offset,
                       const Skeleton* skeleton = nullptr) {
  JointMotion m = cmu_window(first, count);
  for (auto& frame : m.frames)
    for (auto& p : frame) p += offset;
  RotationMotion r = rotations_from_positions(m, skeleton ? *skeleton : estimate_skeleton(m));
  return smpl_rig_animation(r, name);
}

glm::quat random_rotation(std::mt19937& rng) {
  std::normal_distribution<float> n;
  return glm::normalize(glm::quat(n(rng), n(rng), n(rng), n(rng)));
}

// The same motion on a rig whose every bone frame is turned by a random
// rotation F_b: world'_b = world_b * F_b, so the rest translations become
// F_parent^-1 t and the rotations F_parent^-1 q F_b; bone origins (the world
// positions) do not move. Exercises rest rotations and large Euler angles.
RigAnimation with_turned_bone_frames(RigAnimation a, unsigned seed) {
  std::mt19937 rng(seed);
  std::vector<glm::quat> turn(a.rig.bone_count());
  for (auto& f : turn) f = random_rotation(rng);
  auto parent_inverse = [&](int b) {
    return a.rig.parents[b] < 0 ? glm::quat(1, 0, 0, 0) : glm::inverse(turn[a.rig.parents[b]]);
  };
  for (int b = 0; b < a.rig.bone_count(); ++b) {
    if (b > 0) a.rig.rest_translations[b] = parent_inverse(b) * a.rig.rest_translations[b];
    a.rig.rest_rotations[b] = parent_inverse(b) * a.rig.rest_rotations[b] * turn[b];
    for (auto& frame : a.rotations) frame[b] = parent_inverse(b) * frame[b] * turn[b];
  }
  return a;
}

std::vector<RigAnimation> two_cmu_agents() {
  Skeleton small = make_skeleton({0.9f, 1.0f, 1.0f, 1.0f, 1.0f, 1.0f});
  return {cmu_agent("agent_1", 0, 60, glm::vec3(0.0f)),
          cmu_agent("agent_2", 1200, 60, glm::vec3(1.5f, 0.0f, -0.5f), &small)};
}

// ---- Evaluating an Assimp scene ------------------------------------------

glm::mat4 to_glm(const aiMatrix4x4& m) {
  glm::mat4 out;
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 4; ++c) out[c][r] = m[r][c];
  return out;
}

// Keys bracketing `time` and the blend between them (keys are sorted).
template <typename Key>
std::pair<const Key*, float> bracket(const Key* keys, unsigned n, double time, const Key** next) {
  unsigned i = 0;
  while (i + 1 < n && keys[i + 1].mTime <= time) ++i;
  *next = &keys[std::min(i + 1, n - 1)];
  const double span = (*next)->mTime - keys[i].mTime;
  float blend = span > 0.0 ? static_cast<float>(std::clamp((time - keys[i].mTime) / span, 0.0, 1.0)) : 0.0f;
  return {&keys[i], blend};
}

glm::vec3 sample(const aiVectorKey* keys, unsigned n, double time) {
  const aiVectorKey* next;
  auto [key, blend] = bracket(keys, n, time, &next);
  glm::vec3 a(key->mValue.x, key->mValue.y, key->mValue.z), b(next->mValue.x, next->mValue.y, next->mValue.z);
  return glm::mix(a, b, blend);
}

glm::quat sample(const aiQuatKey* keys, unsigned n, double time) {
  const aiQuatKey* next;
  auto [key, blend] = bracket(keys, n, time, &next);
  glm::quat a(key->mValue.w, key->mValue.x, key->mValue.y, key->mValue.z);
  glm::quat b(next->mValue.w, next->mValue.x, next->mValue.y, next->mValue.z);
  return glm::slerp(a, b, blend);
}

// World origin of every node at `seconds`, composed from the node tree and
// the first animation's channels (position, rotation, scaling keys).
std::map<std::string, glm::vec3> node_origins(const aiScene* scene, double seconds) {
  std::map<std::string, const aiNodeAnim*> channels;
  double ticks = seconds;
  if (scene->mNumAnimations > 0) {
    const aiAnimation* anim = scene->mAnimations[0];
    ticks = seconds * (anim->mTicksPerSecond > 0.0 ? anim->mTicksPerSecond : 1.0);
    for (unsigned c = 0; c < anim->mNumChannels; ++c) channels[anim->mChannels[c]->mNodeName.C_Str()] = anim->mChannels[c];
  }
  std::map<std::string, glm::vec3> out;
  std::function<void(const aiNode*, const glm::mat4&)> visit = [&](const aiNode* node, const glm::mat4& parent) {
    glm::mat4 local = to_glm(node->mTransformation);
    auto found = channels.find(node->mName.C_Str());
    if (found != channels.end()) {
      const aiNodeAnim* ch = found->second;
      // Start from the static transform so channels missing a kind keep it.
      glm::vec3 t(local[3]), s(glm::length(glm::vec3(local[0])), glm::length(glm::vec3(local[1])),
                               glm::length(glm::vec3(local[2])));
      glm::quat r = glm::quat_cast(glm::mat3(glm::vec3(local[0]) / s.x, glm::vec3(local[1]) / s.y,
                                             glm::vec3(local[2]) / s.z));
      if (ch->mNumPositionKeys) t = sample(ch->mPositionKeys, ch->mNumPositionKeys, ticks);
      if (ch->mNumRotationKeys) r = sample(ch->mRotationKeys, ch->mNumRotationKeys, ticks);
      if (ch->mNumScalingKeys) s = sample(ch->mScalingKeys, ch->mNumScalingKeys, ticks);
      local = glm::translate(glm::mat4(1.0f), t) * glm::mat4_cast(r) * glm::scale(glm::mat4(1.0f), s);
    }
    glm::mat4 world = parent * local;
    out[node->mName.C_Str()] = glm::vec3(world[3]);
    for (unsigned c = 0; c < node->mNumChildren; ++c) visit(node->mChildren[c], world);
  };
  visit(scene->mRootNode, glm::mat4(1.0f));
  return out;
}

// Centimetres per file unit as Assimp reports it (FBX UnitScaleFactor), 100
// (metres) when the file says nothing (glTF).
double unit_scale_factor(const aiScene* scene) {
  if (!scene->mMetaData) return 100.0;
  for (unsigned i = 0; i < scene->mMetaData->mNumProperties; ++i) {
    if (std::string(scene->mMetaData->mKeys[i].C_Str()) != "UnitScaleFactor") continue;
    const aiMetadataEntry& e = scene->mMetaData->mValues[i];
    if (e.mType == AI_FLOAT) return *static_cast<float*>(e.mData);
    if (e.mType == AI_DOUBLE) return *static_cast<double*>(e.mData);
    if (e.mType == AI_INT32) return *static_cast<int32_t*>(e.mData);
  }
  return 100.0;
}

// Collects what Assimp's importers warn about while reading a file.
class WarningCollector : public Assimp::LogStream {
 public:
  WarningCollector() {
    Assimp::DefaultLogger::create("", Assimp::Logger::NORMAL, 0);
    Assimp::DefaultLogger::get()->attachStream(this, Assimp::Logger::Warn | Assimp::Logger::Err);
  }
  ~WarningCollector() override {
    Assimp::DefaultLogger::get()->detachStream(this, Assimp::Logger::Warn | Assimp::Logger::Err);
    Assimp::DefaultLogger::kill();
  }
  void write(const char* message) override { messages += message; }
  std::string messages;
};

struct Comparison {
  double max_error = 0.0;  // metres
  int checked = 0;
  std::string worst;
};

// Imports `path` with Assimp and compares every bone's world position at
// every frame with the rig's forward kinematics. `to_y_up` maps the file's
// axes (already in metres) back to Y up.
Comparison compare_with_assimp(const std::string& path, const std::vector<RigAnimation>& agents,
                               const std::function<glm::vec3(const glm::vec3&)>& to_y_up = {},
                               bool namespaced_bones = true) {
  Assimp::Importer importer;
  WarningCollector warnings;
  const aiScene* scene = importer.ReadFile(path, 0);
  EXPECT_EQ(warnings.messages, "") << path << ": Assimp warned while reading the file";
  if (!scene) {
    ADD_FAILURE() << path << ": Assimp: " << importer.GetErrorString();
    return {};
  }
  EXPECT_EQ(scene->mNumAnimations, 1u) << path;
  const double metres_per_unit = unit_scale_factor(scene) / 100.0;
  Comparison result;
  const double fps = agents[0].fps;
  int frames = 0;
  for (const auto& a : agents) frames = std::max(frames, a.num_frames());
  std::vector<std::vector<std::vector<glm::vec3>>> expected;
  for (const auto& a : agents) expected.push_back(animation_world_positions(a));
  for (int f = 0; f < frames; ++f) {
    auto origins = node_origins(scene, f / fps);
    for (size_t i = 0; i < agents.size(); ++i) {
      const RigAnimation& a = agents[i];
      if (f >= a.num_frames()) continue;
      for (int b = 0; b < a.rig.bone_count(); ++b) {
        const std::string name = (namespaced_bones ? a.name + ":" : "") + a.rig.bone_names[b];
        auto found = origins.find(name);
        if (found == origins.end()) {
          ADD_FAILURE() << path << ": no node named " << name;
          return result;
        }
        glm::vec3 p = found->second * static_cast<float>(metres_per_unit);
        if (to_y_up) p = to_y_up(p);
        const double error = glm::length(p - expected[i][f][b]);
        ++result.checked;
        if (error > result.max_error) {
          result.max_error = error;
          result.worst = name + " at frame " + std::to_string(f);
        }
      }
    }
  }
  return result;
}

void expect_within_1cm(const Comparison& c, const std::string& what) {
  EXPECT_GT(c.checked, 0) << what;
  EXPECT_LT(c.max_error, 0.01) << what << ": worst " << c.worst;
  std::printf("[ measured ] %s: %d bone positions, max error %.3f mm (%s)\n", what.c_str(), c.checked,
              c.max_error * 1000.0, c.worst.c_str());
}

std::string read_bytes(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), {});
}

// Nothing named like `path` (the file or a temporary beside it) exists.
bool nothing_left(const std::string& path) {
  fs::path p(path);
  std::error_code ec;
  if (fs::exists(p, ec)) return false;
  if (!fs::is_directory(p.parent_path(), ec)) return true;
  for (const auto& entry : fs::directory_iterator(p.parent_path()))
    if (entry.path().filename().string().rfind(p.filename().string(), 0) == 0) return false;
  return true;
}

template <typename Write>
std::string error_of(Write write) {
  try {
    write();
  } catch (const Error& e) {
    return e.what();
  }
  return "";
}

// ---- A minimal binary FBX reader (checks the layout independently) -------

struct FbxProperty {
  char type = 0;
  int64_t integer = 0;
  double number = 0.0;
  std::string text;
  std::vector<double> array;
};

struct FbxNode {
  std::string name;
  std::vector<FbxProperty> properties;
  std::vector<FbxNode> children;
  const FbxNode* child(const std::string& n) const {
    for (const auto& c : children)
      if (c.name == n) return &c;
    return nullptr;
  }
};

class FbxReader {
 public:
  explicit FbxReader(std::string bytes) : b_(std::move(bytes)) {}

  // Top-level nodes of a version 7400 file; throws on any inconsistency.
  std::vector<FbxNode> read() {
    pos_ = 27;
    std::vector<FbxNode> nodes;
    FbxNode node;
    while (next(node)) nodes.push_back(std::move(node));
    return nodes;
  }

 private:
  template <typename T>
  T get() {
    if (pos_ + sizeof(T) > b_.size()) throw std::runtime_error("truncated at " + std::to_string(pos_));
    T v;
    std::memcpy(&v, b_.data() + pos_, sizeof(T));
    pos_ += sizeof(T);
    return v;
  }

  template <typename T>
  void array(FbxProperty& p) {
    const uint32_t n = get<uint32_t>(), encoding = get<uint32_t>(), bytes = get<uint32_t>();
    if (encoding != 0 || bytes != n * sizeof(T)) throw std::runtime_error("bad array at " + std::to_string(pos_));
    for (uint32_t i = 0; i < n; ++i) p.array.push_back(static_cast<double>(get<T>()));
  }

  // Reads one node record; false for the null record ending a list.
  bool next(FbxNode& node) {
    const uint32_t end = get<uint32_t>(), count = get<uint32_t>(), length = get<uint32_t>();
    const uint8_t name_length = get<uint8_t>();
    if (end == 0) {
      if (count != 0 || length != 0 || name_length != 0) throw std::runtime_error("bad null record");
      return false;
    }
    node = FbxNode();
    node.name = b_.substr(pos_, name_length);
    pos_ += name_length;
    const size_t properties_begin = pos_;
    for (uint32_t i = 0; i < count; ++i) {
      FbxProperty p;
      p.type = get<char>();
      switch (p.type) {
        case 'C': p.integer = get<uint8_t>(); break;
        case 'Y': p.integer = get<int16_t>(); break;
        case 'I': p.integer = get<int32_t>(); break;
        case 'L': p.integer = get<int64_t>(); break;
        case 'F': p.number = get<float>(); break;
        case 'D': p.number = get<double>(); break;
        case 'S':
        case 'R': {
          const uint32_t n = get<uint32_t>();
          p.text = b_.substr(pos_, n);
          pos_ += n;
          break;
        }
        case 'f': array<float>(p); break;
        case 'd': array<double>(p); break;
        case 'i': array<int32_t>(p); break;
        case 'l': array<int64_t>(p); break;
        default: throw std::runtime_error(std::string("unknown property type ") + p.type);
      }
      node.properties.push_back(std::move(p));
    }
    if (pos_ - properties_begin != length) throw std::runtime_error(node.name + ": property length mismatch");
    if (pos_ < end) {
      FbxNode child;
      while (next(child)) node.children.push_back(std::move(child));  // ends at the 13-byte sentinel
    }
    if (pos_ != end) throw std::runtime_error(node.name + ": end offset mismatch");
    return true;
  }

  std::string b_;
  size_t pos_ = 0;
};

const FbxNode& top(const std::vector<FbxNode>& nodes, const std::string& name) {
  for (const auto& n : nodes)
    if (n.name == name) return n;
  throw std::runtime_error("no top-level " + name);
}

// "name\x00\x01Class" -> "name".
std::string plain_name(const std::string& s) { return s.substr(0, s.find('\0')); }

// An agent turning on the spot by `degrees_per_frame` about +Y on top of its
// CMU motion: a Y-up root facing sideways is gimbal lock for Euler XYZ.
RigAnimation spinning_agent(const std::string& name, float degrees_per_frame) {
  RigAnimation a = cmu_agent(name, 0, 60, glm::vec3(0.0f));
  for (int f = 0; f < a.num_frames(); ++f)
    a.rotations[f][0] = glm::angleAxis(glm::radians(degrees_per_frame * f), glm::vec3(0, 1, 0)) * a.rotations[f][0];
  return a;
}

}  // namespace

// ---- Round trips through Assimp ------------------------------------------

// The warning check in compare_with_assimp only means something if the
// collector sees what Assimp logs.
TEST(AssimpHarness, CollectsImporterErrors) {
  Assimp::Importer importer;
  WarningCollector warnings;
  EXPECT_EQ(importer.ReadFile(temp_path("does_not_exist.fbx"), 0), nullptr);
  EXPECT_NE(warnings.messages, "");
}

TEST(FbxExport, TwoCmuAgentsReimportInAssimp) {
  auto agents = two_cmu_agents();
  const std::string path = temp_path("two_agents.fbx");
  write_fbx(path, agents);
  expect_within_1cm(compare_with_assimp(path, agents), "FBX (Y up, metres) in Assimp");
}

TEST(FbxExport, ZUpAndCentimetresReimportInAssimp) {
  auto agents = two_cmu_agents();
  const std::string zup = temp_path("zup.fbx");
  FbxWriteOptions z_up;
  z_up.up_axis = FbxUpAxis::kZ;
  write_fbx(zup, agents, z_up);
  // Z-up stores a Y-up point (x, y, z) as (x, -z, y).
  expect_within_1cm(compare_with_assimp(zup, agents, [](const glm::vec3& p) { return glm::vec3(p.x, p.z, -p.y); }),
                    "FBX (Z up) in Assimp");
  const std::string cm = temp_path("cm.fbx");
  FbxWriteOptions options;
  options.units = FbxUnits::kCentimetres;
  write_fbx(cm, agents, options);
  expect_within_1cm(compare_with_assimp(cm, agents), "FBX (centimetres) in Assimp");
}

TEST(FbxExport, TurnedBoneFramesReimportInAssimp) {
  std::vector<RigAnimation> agents = {with_turned_bone_frames(cmu_agent("rolled", 600, 60, glm::vec3(0.0f)), 7)};
  const std::string path = temp_path("turned.fbx");
  write_fbx(path, agents);
  expect_within_1cm(compare_with_assimp(path, agents), "FBX (turned bone frames) in Assimp");
}

TEST(FbxExport, SpinningRootAvoidsGimbalLockAndKeepsEulerCurvesContinuous) {
  std::vector<RigAnimation> agents = {spinning_agent("spinner", 9.0f),
                                      with_turned_bone_frames(spinning_agent("rolled", -7.0f), 3)};
  const std::string path = temp_path("spinning.fbx");
  write_fbx(path, agents);
  expect_within_1cm(compare_with_assimp(path, agents), "FBX (spinning root, rotation orders) in Assimp");

  const std::vector<FbxNode> file = FbxReader(read_bytes(path)).read();
  const FbxNode& objects = top(file, "Objects");
  // The spinning root does not use XYZ (its middle angle would pass 90 degrees).
  bool root_checked = false;
  for (const auto& model : objects.children) {
    if (model.name != "Model" || plain_name(model.properties[1].text) != "spinner:pelvis") continue;
    for (const auto& p : model.child("Properties70")->children)
      if (p.properties[0].text == "RotationOrder") {
        EXPECT_NE(p.properties[4].integer, 0);
        root_checked = true;
      }
  }
  EXPECT_TRUE(root_checked) << "spinner:pelvis has no RotationOrder";
    std::set<int64_t> rotation_nodes;
  for (const auto& n : objects.children)
    if (n.name == "AnimationCurveNode" && plain_name(n.properties[1].text) == "R") rotation_nodes.insert(n.properties[0].integer);
  std::map<int64_t, std::string> model_names;
  for (const auto& n : objects.children)
    if (n.name == "Model") model_names[n.properties[0].integer] = plain_name(n.properties[1].text);
  std::map<int64_t, std::string> node_models, curve_channels;  // curve node -> model, curve -> "model d|X"
  for (const auto& c : top(file, "Connections").children)
    if (c.properties[0].text == "OP" && rotation_nodes.count(c.properties[1].integer))
      node_models[c.properties[1].integer] = model_names[c.properties[2].integer];
  for (const auto& c : top(file, "Connections").children)
    if (c.properties[0].text == "OP" && rotation_nodes.count(c.properties[2].integer))
      curve_channels[c.properties[1].integer] = node_models[c.properties[2].integer] + " " + c.properties[3].text;
  // A key-to-key Euler step may exceed the rotation's own change only by the
  // amplification near gimbal lock that the chosen order keeps small; a flip
  // between the two Euler solutions or a wrap would add 180 or 360 degrees.
  auto true_step = [&](const std::string& model, int key) {
    const size_t colon = model.find(':');
    for (const auto& a : agents)
      if (a.name == model.substr(0, colon)) {
        const int b = a.rig.find(model.substr(colon + 1));
        const float d = std::min(1.0f, std::abs(glm::dot(a.rotations[key - 1][b], a.rotations[key][b])));
        return static_cast<double>(glm::degrees(2.0f * std::acos(d)));
      }
    ADD_FAILURE() << "no bone for " << model;
    return 0.0;
  };
  double largest_step = 0.0, worst_excess = -1e9;
  std::string where;
  int curves = 0;
  for (const auto& n : objects.children) {
    if (n.name != "AnimationCurve" || !curve_channels.count(n.properties[0].integer)) continue;
    const std::string& channel = curve_channels[n.properties[0].integer];
    const std::string model = channel.substr(0, channel.find(' '));
    const auto& values = n.child("KeyValueFloat")->properties[0].array;
    for (size_t k = 1; k < values.size(); ++k) {
      const double step = std::abs(values[k] - values[k - 1]);
      largest_step = std::max(largest_step, step);
      const double excess = step - (3.0 * true_step(model, static_cast<int>(k)) + 1.0);
      if (excess > worst_excess) {
        worst_excess = excess;
        where = channel + " at key " + std::to_string(k) + ": " + std::to_string(step) + " degrees, rotation changed " +
                std::to_string(true_step(model, static_cast<int>(k)));
      }
    }
    ++curves;
  }
  EXPECT_EQ(curves, 3 * 2 * 22);
  EXPECT_LE(worst_excess, 0.0) << where;
  std::printf("[ measured ] Euler steps between keys over %d curves: largest %.1f degrees; closest to the bound: %s\n",
              curves, largest_step, where.c_str());
}

TEST(FbxExport, EveryNodeRecordIsConsistent) {
  const std::string path = temp_path("records.fbx");
  write_fbx(path, two_cmu_agents());
  std::vector<FbxNode> file;
  ASSERT_NO_THROW(file = FbxReader(read_bytes(path)).read());
  std::vector<std::string> names;
  for (const auto& n : file) names.push_back(n.name);
  for (const char* required : {"FBXHeaderExtension", "GlobalSettings", "Documents", "Definitions", "Objects", "Connections"})
    EXPECT_NE(std::find(names.begin(), names.end(), required), names.end()) << required;
  // One Null per agent, 22 LimbNodes each, and 2 x (1 T + 22 R) curve nodes.
  int nulls = 0, limbs = 0, curve_nodes = 0;
  for (const auto& n : top(file, "Objects").children) {
    if (n.name == "Model") (n.properties[2].text == "Null" ? nulls : limbs) += 1;
    if (n.name == "AnimationCurveNode") ++curve_nodes;
  }
  EXPECT_EQ(nulls, 2);
  EXPECT_EQ(limbs, 44);
  EXPECT_EQ(curve_nodes, 46);
}

TEST(FbxExport, PlainBoneNamesForASingleAgent) {
  std::vector<RigAnimation> agents = {cmu_agent("solo", 0, 30, glm::vec3(0.0f))};
  FbxWriteOptions options;
  options.namespace_bones = false;
  options.take_name = "walk";
  const std::string path = temp_path("plain.fbx");
  write_fbx(path, agents, options);
  expect_within_1cm(compare_with_assimp(path, agents, {}, /*namespaced_bones=*/false), "FBX (plain bone names) in Assimp");
  Assimp::Importer importer;
  const aiScene* scene = importer.ReadFile(path, 0);
  ASSERT_NE(scene, nullptr);
  ASSERT_EQ(scene->mNumAnimations, 1u);
  EXPECT_NE(std::string(scene->mAnimations[0]->mName.C_Str()).find("walk"), std::string::npos);
}

TEST(FbxExport, AgentsOfDifferentLengthsAndOtherFrameRates) {
  std::vector<RigAnimation> agents = {cmu_agent("long", 0, 50, glm::vec3(0.0f)),
                                      cmu_agent("short", 400, 17, glm::vec3(1.0f, 0.0f, 0.0f))};
  for (auto& a : agents) a.fps = 24.0f;  // a standard FBX time mode other than 30
  const std::string fbx = temp_path("lengths.fbx"), glb = temp_path("lengths.glb");
  write_fbx(fbx, agents);
  expect_within_1cm(compare_with_assimp(fbx, agents), "FBX (50 + 17 frames, 24 fps) in Assimp");
  write_gltf(glb, agents);
  expect_within_1cm(compare_with_assimp(glb, agents), "GLB (50 + 17 frames, 24 fps) in Assimp");
}

TEST(FbxExport, FileLayoutIsBinary7400WithFooter) {
  const std::string path = temp_path("layout.fbx");
  write_fbx(path, {cmu_agent("agent_1", 0, 10, glm::vec3(0.0f))});
  const std::string bytes = read_bytes(path);
  ASSERT_GT(bytes.size(), 200u);
  EXPECT_EQ(bytes.substr(0, 23), std::string("Kaydara FBX Binary  \0\x1a\0", 23));
  uint32_t version = 0;
  std::memcpy(&version, bytes.data() + 23, 4);
  EXPECT_EQ(version, 7400u);
  // Footer: footer id, zeros up to a 16-byte boundary, version, 120 zero
  // bytes, 16-byte magic.
  const size_t version_at = bytes.size() - 16 - 120 - 4;
  uint32_t footer_version = 0;
  std::memcpy(&footer_version, bytes.data() + version_at, 4);
  EXPECT_EQ(footer_version, 7400u);
  EXPECT_EQ(version_at % 16, 0u);
  EXPECT_EQ(bytes.substr(version_at + 4, 120), std::string(120, '\0'));
  // Deterministic: the same input gives the same bytes.
  write_fbx(path, {cmu_agent("agent_1", 0, 10, glm::vec3(0.0f))});
  EXPECT_EQ(read_bytes(path), bytes);
}

TEST(GltfExport, TwoCmuAgentsReimportInAssimpAsGlbAndGltf) {
  auto agents = two_cmu_agents();
  const std::string glb = temp_path("two_agents.glb");
  write_gltf(glb, agents);
  expect_within_1cm(compare_with_assimp(glb, agents), "GLB in Assimp");
  const std::string gltf = temp_path("two_agents.gltf");
  write_gltf(gltf, agents);
  expect_within_1cm(compare_with_assimp(gltf, agents), "glTF (embedded buffer) in Assimp");

  const std::string bytes = read_bytes(glb);
  ASSERT_GT(bytes.size(), 20u);
  EXPECT_EQ(bytes.substr(0, 4), "glTF");
  uint32_t length = 0;
  std::memcpy(&length, bytes.data() + 8, 4);
  EXPECT_EQ(length, bytes.size());
  EXPECT_NE(read_bytes(gltf).find("data:application/octet-stream;base64,"), std::string::npos);
}

TEST(GltfExport, TurnedBoneFramesReimportInAssimp) {
  std::vector<RigAnimation> agents = {with_turned_bone_frames(cmu_agent("rolled", 600, 60, glm::vec3(0.0f)), 11)};
  const std::string path = temp_path("turned.glb");
  write_gltf(path, agents);
  expect_within_1cm(compare_with_assimp(path, agents), "GLB (turned bone frames) in Assimp");
}

TEST(GltfExport, ExtensionIsCaseInsensitive) {
  const std::string path = temp_path("UPPER.GLB");
  write_gltf(path, {cmu_agent("agent_1", 0, 5, glm::vec3(0.0f))});
  EXPECT_EQ(read_bytes(path).substr(0, 4), "glTF");
}

// ---- Bad input -------------------------------------------------------------

// A scene from `umf generate` is already solved and foot-locked: exporting
// it keeps its joints (not smoothed a second time), while joints that no
// rotations reproduce are still solved onto one skeleton.
TEST(SceneExport, SolvedAgentsAreTakenAsTheyAre) {
  JointMotion raw = cmu_window(0, 120);
  SolveOptions solve;
  solve.smoothing = 1.0f;
  RotationMotion solved = solve_rotations(raw, estimate_skeleton(raw), solve);
  lock_feet(solved, {});
  Scene scene;
  scene.fps = raw.fps;
  AgentMotion generated;
  generated.name = "generated";
  generated.joints = forward_kinematics(solved);
  generated.rotations = solved.rotations;
  AgentMotion jittered = generated;  // the same rotations no longer reproduce these joints
  jittered.name = "jittered";
  std::mt19937 rng(3);
  std::normal_distribution<float> noise(0.0f, 0.01f);
  for (auto& frame : jittered.joints.frames)
    for (auto& p : frame) p += glm::vec3(noise(rng), noise(rng), noise(rng));
  scene.agents = {generated, jittered};

  auto animations = scene_animations(scene, ExportOptions{});
  ASSERT_EQ(animations.size(), 2u);
  auto largest_miss = [](const RigAnimation& a, const JointMotion& joints) {
    auto world = animation_world_positions(a);
    double worst = 0.0;
    for (size_t t = 0; t < world.size(); ++t)
      for (int j = 0; j < kNumJoints; ++j)
        worst = std::max(worst, static_cast<double>(glm::distance(world[t][j], joints.frames[t][j])));
    return worst;
  };
  ASSERT_EQ(animations[0].rig.bone_count(), kNumJoints);
  EXPECT_LT(largest_miss(animations[0], generated.joints), 1e-5);
  // Solved again, on the median bone lengths and smoothed: off the jittered
  // joints by about the noise, not through them.
  const double jittered_miss = largest_miss(animations[1], jittered.joints);
  EXPECT_GT(jittered_miss, 0.01);
  EXPECT_LT(jittered_miss, 0.15);
}

TEST(ExportErrors, EmptyAgentListIsADataErrorAndWritesNothing) {
  for (const std::string name : {"empty.fbx", "empty.glb"}) {
    const std::string path = temp_path(name);
    std::string error = error_of([&] {
      if (name.back() == 'x') write_fbx(path, {});
      else write_gltf(path, {});
    });
    EXPECT_NE(error.find(path), std::string::npos) << error;
    EXPECT_NE(error.find("no agents"), std::string::npos) << error;
    EXPECT_TRUE(nothing_left(path));
    EXPECT_THROW(name.back() == 'x' ? write_fbx(path, {}) : write_gltf(path, {}), DataError);
  }
}

TEST(ExportErrors, NanRotationIsADataErrorAndWritesNothing) {
  RigAnimation a = cmu_agent("agent_1", 0, 5, glm::vec3(0.0f));
  a.rotations[3][4].x = std::numeric_limits<float>::quiet_NaN();
  for (const std::string name : {"nan.fbx", "nan.glb", "nan.gltf"}) {
    const std::string path = temp_path(name);
    try {
      if (name.back() == 'x') write_fbx(path, {a});
      else write_gltf(path, {a});
      ADD_FAILURE() << name << ": no error";
    } catch (const DataError& e) {
      EXPECT_NE(std::string(e.what()).find("non-finite rotation"), std::string::npos) << e.what();
      EXPECT_NE(std::string(e.what()).find(path), std::string::npos) << e.what();
    }
    EXPECT_TRUE(nothing_left(path));
  }
}

TEST(ExportErrors, MixedFrameRatesAndDuplicateNamesAreDataErrors) {
  RigAnimation a = cmu_agent("agent_1", 0, 5, glm::vec3(0.0f));
  RigAnimation b = a;
  b.name = "agent_2";
  b.fps = 24.0f;
  EXPECT_THROW(write_fbx(temp_path("fps.fbx"), {a, b}), DataError);
  EXPECT_THROW(write_gltf(temp_path("fps.glb"), {a, b}), DataError);
  EXPECT_TRUE(nothing_left(temp_path("fps.fbx")));
  b.fps = a.fps;
  b.name = a.name;
  EXPECT_THROW(write_fbx(temp_path("dup.fbx"), {a, b}), DataError);
  EXPECT_THROW(write_gltf(temp_path("dup.glb"), {a, b}), DataError);
}

TEST(ExportErrors, NamesThatShareAFileNameStillGetAFileEach) {
  Scene scene;
  scene.fps = 20.0f;
  AgentMotion a;
  a.joints = cmu_window(0, 20);
  a.joints.fps = scene.fps;
  a.name = "a b";
  AgentMotion b = a;
  b.name = "a_b";
  scene.agents = {a, b};
  const auto dir = fs::temp_directory_path() / ("umf_names_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  auto files = export_scene(scene, (dir / "set.bvh").string(), ExportOptions{});
  ASSERT_EQ(files.size(), 2u);
  EXPECT_NE(files[0], files[1]);
  EXPECT_TRUE(fs::exists(files[0]) && fs::exists(files[1]));
  fs::remove_all(dir);
}

TEST(ExportErrors, WrongGltfExtensionIsAnInvalidArgument) {
  RigAnimation a = cmu_agent("agent_1", 0, 5, glm::vec3(0.0f));
  for (const std::string name : {"scene.obj", "scene", "scene.gltf.bak", "scene.fbx"}) {
    const std::string path = temp_path(name);
    EXPECT_THROW(write_gltf(path, {a}), InvalidArgument) << name;
    EXPECT_TRUE(nothing_left(path)) << name;
  }
}

TEST(ExportErrors, UnwritableFolderIsADataErrorNamingThePathAndLeavesNothing) {
  RigAnimation a = cmu_agent("agent_1", 0, 5, glm::vec3(0.0f));
  // A missing folder, and a "folder" that is a regular file (unwritable even for root).
  const std::string blocker = temp_path("not_a_folder");
  std::ofstream(blocker) << "x";
  for (const std::string& folder : {(temp_dir() / "missing" / "deeper").string(), blocker}) {
    for (const std::string name : {"scene.fbx", "scene.glb", "scene.gltf"}) {
      const std::string path = folder + "/" + name;
      try {
        if (name == "scene.fbx") write_fbx(path, {a});
        else write_gltf(path, {a});
        ADD_FAILURE() << path << ": no error";
      } catch (const DataError& e) {
        EXPECT_NE(std::string(e.what()).find(path), std::string::npos) << e.what();
      }
      EXPECT_TRUE(nothing_left(path)) << path;
    }
  }
  EXPECT_FALSE(fs::exists(temp_dir() / "missing"));
}

// ---- Speed -----------------------------------------------------------------

TEST(ExportTiming, TenAgentsOfThreeHundredFrames) {
  RigAnimation base = cmu_agent("agent", 0, 300, glm::vec3(0.0f));
  std::vector<RigAnimation> agents;
  for (int i = 0; i < 10; ++i) {
    RigAnimation a = base;
    a.name = "agent_" + std::to_string(i + 1);
    for (auto& t : a.root_translations) t.x += 1.0f * i;
    agents.push_back(std::move(a));
  }
  auto median_seconds = [&](const std::function<void()>& write) {
    std::vector<double> runs;
    for (int r = 0; r < 5; ++r) {
      auto start = std::chrono::steady_clock::now();
      write();
      runs.push_back(std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count());
    }
    std::sort(runs.begin(), runs.end());
    return runs[2];
  };
  const std::string fbx = temp_path("ten.fbx"), glb = temp_path("ten.glb");
  const double fbx_s = median_seconds([&] { write_fbx(fbx, agents); });
  const double glb_s = median_seconds([&] { write_gltf(glb, agents); });
  std::printf("[ measured ] 10 agents x 300 frames x 22 bones: FBX %.1f ms (%.2f MB), GLB %.1f ms (%.2f MB), median of 5\n",
              fbx_s * 1000, fs::file_size(fbx) / 1e6, glb_s * 1000, fs::file_size(glb) / 1e6);
  EXPECT_LT(fbx_s, 5.0);
  EXPECT_LT(glb_s, 5.0);
}
