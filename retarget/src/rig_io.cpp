#include "umf/retarget/rig_io.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <functional>
#include <map>
#include <set>
#include <unordered_map>

#include <assimp/Importer.hpp>
#include <assimp/config.h>
#include <assimp/scene.h>
#include <glm/geometric.hpp>
#include <glm/gtx/quaternion.hpp>

#include "umf/error.h"
#include "umf/json_limits.h"

namespace umf {
namespace {

std::string lower_extension(const std::string& path) {
  std::string ext = std::filesystem::path(path).extension().string();
  for (char& c : ext) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return ext;
}

// A node's world pose in file units and axes, scale removed.
struct NodePose {
  glm::vec3 position{0.0f};
  glm::quat rotation{1.0f, 0.0f, 0.0f, 0.0f};
};

NodePose decompose(const aiMatrix4x4& m) {
  aiVector3D scale, position;
  aiQuaternion rotation;
  m.Decompose(scale, rotation, position);
  NodePose p;
  p.position = {position.x, position.y, position.z};
  p.rotation = glm::normalize(glm::quat(rotation.w, rotation.x, rotation.y, rotation.z));
  return p;
}

bool metadata_number(const aiScene* scene, const char* key, double& out) {
  if (!scene->mMetaData) return false;
  const aiMetadata* md = scene->mMetaData;
  for (unsigned i = 0; i < md->mNumProperties; ++i) {
    if (std::string(md->mKeys[i].C_Str()) != key) continue;
    const aiMetadataEntry& e = md->mValues[i];
    switch (e.mType) {
      case AI_INT32: out = *static_cast<const int32_t*>(e.mData); return true;
      case AI_UINT64: out = static_cast<double>(*static_cast<const uint64_t*>(e.mData)); return true;
      case AI_FLOAT: out = *static_cast<const float*>(e.mData); return true;
      case AI_DOUBLE: out = *static_cast<const double*>(e.mData); return true;
      default: return false;
    }
  }
  return false;
}

const char* axis_name(int axis, int sign) {
  static const char* names[2][3] = {{"-X", "-Y", "-Z"}, {"+X", "+Y", "+Z"}};
  return names[sign > 0 ? 1 : 0][std::clamp(axis, 0, 2)];
}

// Rotation taking the FBX file's axis system to X right, Y up, Z front. Falls
// back to the shortest rotation of the up axis onto +Y when the axes given do
// not form a right-handed system.
glm::quat fbx_axes_to_y_up(const aiScene* scene, std::string& up_name) {
  double up = 1, up_sign = 1, front = 2, front_sign = 1, coord = 0, coord_sign = 1;
  metadata_number(scene, "UpAxis", up);
  metadata_number(scene, "UpAxisSign", up_sign);
  metadata_number(scene, "FrontAxis", front);
  metadata_number(scene, "FrontAxisSign", front_sign);
  metadata_number(scene, "CoordAxis", coord);
  metadata_number(scene, "CoordAxisSign", coord_sign);
  const int u = static_cast<int>(up), f = static_cast<int>(front), c = static_cast<int>(coord);
  up_name = axis_name(u, up_sign > 0 ? 1 : -1);
  auto unit = [](int axis, double sign) {
    glm::vec3 v(0.0f);
    if (axis >= 0 && axis < 3) v[axis] = sign >= 0 ? 1.0f : -1.0f;
    return v;
  };
  // Rows of the conversion: new x = file coord axis, new y = up, new z = front.
  glm::vec3 rx = unit(c, coord_sign), ry = unit(u, up_sign), rz = unit(f, front_sign);
  glm::mat3 m = glm::transpose(glm::mat3(rx, ry, rz));
  if (std::abs(glm::determinant(m) - 1.0f) < 1e-4f) return glm::normalize(glm::quat_cast(m));
  glm::vec3 file_up = ry;
  if (glm::length(file_up) < 0.5f) return glm::quat(1, 0, 0, 0);
  return glm::rotation(file_up, glm::vec3(0, 1, 0));
}

// Builds the rig from an Assimp scene: picks the skeleton root, collapses
// helpers, converts units and axes.
Rig rig_from_scene(const std::string& path, const aiScene* scene, const std::string& format, RigReadReport& report) {
  const aiNode* scene_root = scene->mRootNode;
  if (!scene_root) throw DataError(path, "the file has no nodes");

  std::set<std::string> skin_bones;
  for (unsigned m = 0; m < scene->mNumMeshes; ++m)
    for (unsigned b = 0; b < scene->mMeshes[m]->mNumBones; ++b) skin_bones.insert(scene->mMeshes[m]->mBones[b]->mName.C_Str());
  std::set<std::string> non_skeleton;  // cameras and lights
  for (unsigned i = 0; i < scene->mNumCameras; ++i) non_skeleton.insert(scene->mCameras[i]->mName.C_Str());
  for (unsigned i = 0; i < scene->mNumLights; ++i) non_skeleton.insert(scene->mLights[i]->mName.C_Str());

  auto is_helper = [](const aiNode* n) { return std::string(n->mName.C_Str()).find("$AssimpFbx$") != std::string::npos; };
  // A node that can never be a bone: a mesh, camera or light without children.
  auto is_leaf_object = [&](const aiNode* n) {
    return n->mNumChildren == 0 && (n->mNumMeshes > 0 || non_skeleton.count(n->mName.C_Str()) > 0);
  };
  std::function<bool(const aiNode*)> has_skeleton = [&](const aiNode* n) {
    if (!is_leaf_object(n) && !is_helper(n)) return true;
    for (unsigned c = 0; c < n->mNumChildren; ++c)
      if (has_skeleton(n->mChildren[c])) return true;
    return false;
  };

  // World matrices of every node (file units and axes, all ancestors included).
  std::unordered_map<const aiNode*, aiMatrix4x4> world;
  std::function<void(const aiNode*, const aiMatrix4x4&)> compose = [&](const aiNode* n, const aiMatrix4x4& parent) {
    world[n] = parent * n->mTransformation;
    for (unsigned c = 0; c < n->mNumChildren; ++c) compose(n->mChildren[c], world[n]);
  };
  compose(scene_root, aiMatrix4x4());

  // Skeleton root: the common ancestor of the skin's bones, else the scene root;
  // then down through single-child containers.
  const aiNode* root = scene_root;
  if (!skin_bones.empty()) {
    std::vector<const aiNode*> path_to_first;
    bool first = true;
    for (const std::string& name : skin_bones) {
      const aiNode* n = scene_root->FindNode(name.c_str());
      if (!n) continue;
      std::vector<const aiNode*> chain;
      for (const aiNode* p = n; p; p = p->mParent) chain.insert(chain.begin(), p);
      if (first) {
        path_to_first = chain;
        first = false;
      } else {
        size_t k = 0;
        while (k < chain.size() && k < path_to_first.size() && chain[k] == path_to_first[k]) ++k;
        path_to_first.resize(k);
      }
    }
    if (!path_to_first.empty()) root = path_to_first.back();
  }
  int dropped = 0;
  while (!skin_bones.count(root->mName.C_Str()) || root == scene_root) {
    const aiNode* only = nullptr;
    int count = 0;
    for (unsigned c = 0; c < root->mNumChildren; ++c)
      if (has_skeleton(root->mChildren[c])) only = root->mChildren[c], ++count;
    if (count != 1 || only->mNumChildren == 0) break;
    root = only;
    ++dropped;
  }
  if (is_leaf_object(root) || (root == scene_root && !has_skeleton(root)) ||
      (root->mNumChildren == 0 && root == scene_root))
    throw DataError(path, "the file has no skeleton nodes (only meshes, cameras or lights)");

  // Kept nodes in depth-first order (parents first), each with its kept parent.
  std::vector<const aiNode*> nodes;
  std::vector<int> parents;
  std::function<void(const aiNode*, int)> collect = [&](const aiNode* n, int parent) {
    if (is_leaf_object(n)) {
      ++dropped;
      return;
    }
    int self = parent;
    if (is_helper(n) && n != root) {
      ++dropped;
    } else {
      self = static_cast<int>(nodes.size());
      nodes.push_back(n);
      parents.push_back(parent);
    }
    for (unsigned c = 0; c < n->mNumChildren; ++c) collect(n->mChildren[c], self);
  };
  collect(root, -1);
  if (nodes.size() < 2) throw DataError(path, "the file has no skeleton nodes (only meshes, cameras or lights)");

  // Units and axes.
  glm::quat to_y_up(1, 0, 0, 0);
  float metres = 1.0f;
  std::string up = "+Y", unit_source;
  std::vector<NodePose> pose(nodes.size());
  for (size_t k = 0; k < nodes.size(); ++k) pose[k] = decompose(world[nodes[k]]);
  if (format == "fbx") {
    double cm_per_unit = 1.0;
    unit_source = metadata_number(scene, "UnitScaleFactor", cm_per_unit) ? "FBX UnitScaleFactor"
                                                                         : "FBX default (centimetres)";
    metres = static_cast<float>(cm_per_unit * 0.01);
    to_y_up = fbx_axes_to_y_up(scene, up);
  } else if (format == "bvh") {
    glm::vec3 lo(1e30f), hi(-1e30f);
    for (const auto& p : pose) lo = glm::min(lo, p.position), hi = glm::max(hi, p.position);
    const glm::vec3 extent = hi - lo;
    float height = extent.y;
    if (extent.z > 1.5f * extent.y) {
      up = "+Z";
      to_y_up = glm::rotation(glm::vec3(0, 0, 1), glm::vec3(0, 1, 0));
      height = extent.z;
    }
    const float candidates[] = {1.0f, 0.01f, 0.0254f, 0.056444f};
    float best = 1e30f;
    for (float c : candidates) {
      const float h = height * c;
      const float score = h > 0.0f ? std::abs(std::log(h / 1.7f)) : 1e30f;
      if (score < best) best = score, metres = c;
    }
    unit_source = "BVH height heuristic (rest pose closest to 1.7 m)";
  } else if (format == "gltf") {
    unit_source = "glTF (metres by definition)";
  } else {
    unit_source = "applied by Assimp's importer";
  }
  for (auto& p : pose) {
    p.position = (to_y_up * p.position) * metres;
    p.rotation = glm::normalize(to_y_up * p.rotation);
  }

  Rig rig;
  std::set<std::string> used;
  for (size_t k = 0; k < nodes.size(); ++k) {
    std::string name = nodes[k]->mName.C_Str();
    if (name.empty()) name = "node_" + std::to_string(k);
    rig.bone_names.push_back(name);
    rig.parents.push_back(parents[k]);
    if (parents[k] < 0) {
      rig.rest_translations.push_back(pose[k].position);
      rig.rest_rotations.push_back(pose[k].rotation);
    } else {
      const NodePose& p = pose[parents[k]];
      const glm::quat inv = glm::inverse(p.rotation);
      rig.rest_translations.push_back(inv * (pose[k].position - p.position));
      rig.rest_rotations.push_back(glm::normalize(inv * pose[k].rotation));
    }
  }
  validate_rig(rig, path);

  report.format = format;
  report.metres_per_unit = metres;
  report.unit_source = unit_source;
  report.up_axis = up;
  report.dropped_nodes = dropped;
  return rig;
}

float number(const nlohmann::json& j, const std::string& source, const std::string& what) {
  if (!j.is_number()) throw DataError(source, what + " is not a number");
  const double v = j.get<double>();
  if (!std::isfinite(v)) throw DataError(source, what + " is not finite");
  return static_cast<float>(v);
}

}  // namespace

Rig read_rig(const std::string& path, RigReadReport* report) {
  std::error_code ec;
  if (!std::filesystem::exists(path, ec)) throw DataError(path, "rig file does not exist");
  if (!std::filesystem::is_regular_file(path, ec)) throw DataError(path, "rig path is not a regular file");
  const std::string ext = lower_extension(path);
  RigReadReport local;
  RigReadReport& r = report ? *report : local;

  if (ext == ".json") {
    std::ifstream in(path, std::ios::binary);
    if (!in) throw DataError(path, "cannot open rig file");
    const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    check_json_nesting(text, path);
    nlohmann::json j;
    try {
      j = nlohmann::json::parse(text);
    } catch (const nlohmann::json::exception& e) {
      throw DataError(path, std::string("not valid JSON: ") + e.what());
    }
    Rig rig = rig_from_json(j, path);
    r = RigReadReport{"json", 1.0f, "rig JSON (metres)", "+Y", 0};
    return rig;
  }
  std::string format;
  if (ext == ".bvh") format = "bvh";
  else if (ext == ".fbx") format = "fbx";
  else if (ext == ".gltf" || ext == ".glb") format = "gltf";
  else if (ext == ".dae") format = "dae";
  else
    throw DataError(path, "unsupported rig format '" + ext + "' (expected .bvh, .fbx, .gltf, .glb, .dae or .json)");

  Assimp::Importer importer;
  // Fold FBX pivots and pre-rotations into the node transforms instead of helper nodes.
  importer.SetPropertyBool(AI_CONFIG_IMPORT_FBX_PRESERVE_PIVOTS, false);
  importer.SetPropertyBool(AI_CONFIG_IMPORT_FBX_READ_ANIMATIONS, false);
  // Collada: bone names from the name attribute ("spine.001"), not the id ("metarig_spine_001").
  importer.SetPropertyBool(AI_CONFIG_IMPORT_COLLADA_USE_COLLADA_NAMES, true);
  const aiScene* scene = importer.ReadFile(path, 0);
  if (!scene) throw DataError(path, std::string("Assimp cannot read it: ") + importer.GetErrorString());
  return rig_from_scene(path, scene, format, r);
}

namespace {
constexpr size_t kMaxRigBones = 100000;
}  // namespace

Rig rig_from_json(const nlohmann::json& j, const std::string& source) {
  if (!j.is_object()) throw DataError(source, "rig JSON must be an object with a \"bones\" array");
  if (j.contains("format") && j["format"] != "umf-rig")
    throw DataError(source, "rig JSON \"format\" is " + j["format"].dump() + ", expected \"umf-rig\"");
  if (j.contains("units") && j["units"] != "metres")
    throw DataError(source, "rig JSON \"units\" is " + j["units"].dump() + ", only \"metres\" is supported");
  if (j.contains("up") && j["up"] != "+Y")
    throw DataError(source, "rig JSON \"up\" is " + j["up"].dump() + ", only \"+Y\" is supported");
  if (!j.contains("bones") || !j["bones"].is_array()) throw DataError(source, "rig JSON has no \"bones\" array");
  const auto& bones = j["bones"];
  if (bones.empty()) throw DataError(source, "the rig has no bones");

  const size_t n = bones.size();
  if (n > kMaxRigBones) throw DataError(source, "the rig has " + std::to_string(n) + " bones, more than " +
                                                    std::to_string(kMaxRigBones));
  std::vector<std::string> names(n);
  std::vector<glm::vec3> translations(n);
  std::vector<glm::quat> rotations(n);
  std::map<std::string, size_t> index;
  for (size_t i = 0; i < n; ++i) {
    const auto& b = bones[i];
    const std::string where = "bone " + std::to_string(i);
    if (!b.is_object() || !b.contains("name") || !b["name"].is_string())
      throw DataError(source, where + " has no \"name\" string");
    names[i] = b["name"].get<std::string>();
    if (names[i].empty()) throw DataError(source, where + " has an empty name");
    if (!index.emplace(names[i], i).second) throw DataError(source, "duplicate bone name '" + names[i] + "'");
    const std::string who = "bone '" + names[i] + "'";
    const auto& t = b.value("translation", nlohmann::json());
    if (!t.is_array() || t.size() != 3) throw DataError(source, who + ": \"translation\" must be [x, y, z]");
    translations[i] = {number(t[0], source, who + " translation"), number(t[1], source, who + " translation"),
                       number(t[2], source, who + " translation")};
    const auto& q = b.value("rotation", nlohmann::json::array({1, 0, 0, 0}));
    if (!q.is_array() || q.size() != 4) throw DataError(source, who + ": \"rotation\" must be [w, x, y, z]");
    glm::quat rot(number(q[0], source, who + " rotation"), number(q[1], source, who + " rotation"),
                  number(q[2], source, who + " rotation"), number(q[3], source, who + " rotation"));
    if (glm::length(rot) < 1e-6f) throw DataError(source, who + ": \"rotation\" is a zero quaternion");
    rotations[i] = glm::normalize(rot);
  }
  // Parents as indices into the JSON order.
  std::vector<int> parent(n, -1);
  for (size_t i = 0; i < n; ++i) {
    const auto& p = bones[i].value("parent", nlohmann::json());
    const std::string who = "bone '" + names[i] + "'";
    if (p.is_null()) continue;
    if (p.is_string()) {
      auto it = index.find(p.get<std::string>());
      if (it == index.end()) throw DataError(source, who + " has parent '" + p.get<std::string>() + "', which is not a bone");
      parent[i] = static_cast<int>(it->second);
    } else if (p.is_number_integer()) {
      const long long v = p.get<long long>();
      if (v < -1 || v >= static_cast<long long>(n)) throw DataError(source, who + " has parent index " + p.dump() + " out of range");
      parent[i] = static_cast<int>(v);
    } else {
      throw DataError(source, who + ": \"parent\" must be a bone name, an index or null");
    }
    if (parent[i] == static_cast<int>(i)) throw DataError(source, "cyclic hierarchy: " + who + " is its own parent");
  }
  // A bone whose ancestors loop back to it is a cycle.
  std::vector<int> state(n, 0);  // 0 unseen, 1 on the current walk, 2 done
  for (size_t start = 0; start < n; ++start) {
    std::vector<int> walk;
    int b = static_cast<int>(start);
    while (b >= 0 && state[b] == 0) {
      state[b] = 1;
      walk.push_back(b);
      b = parent[b];
    }
    if (b >= 0 && state[b] == 1) {
      std::string loop = names[b];
      for (int k = parent[b]; k != b; k = parent[k]) loop += " -> " + names[k];
      throw DataError(source, "cyclic hierarchy: " + loop + " -> " + names[b]);
    }
    for (int k : walk) state[k] = 2;
  }
  // Parents first: the file's order when it already is, else depth first with
  // roots in file order (validate_rig rejects several roots).
  bool ordered = true;
  for (size_t b = 0; b < n; ++b) ordered = ordered && parent[b] < static_cast<int>(b);
  std::vector<std::vector<int>> children(n);
  for (size_t b = 0; b < n; ++b)
    if (parent[b] >= 0) children[parent[b]].push_back(static_cast<int>(b));
  std::vector<int> sorted;
  // Depth first without recursion: a chain of any length cannot exhaust the stack.
  auto emit = [&](int root) {
    std::vector<int> stack = {root};
    while (!stack.empty()) {
      const int b = stack.back();
      stack.pop_back();
      sorted.push_back(b);
      for (auto c = children[b].rbegin(); c != children[b].rend(); ++c) stack.push_back(*c);
    }
  };
  if (ordered) {
    for (size_t b = 0; b < n; ++b) sorted.push_back(static_cast<int>(b));
  } else {
    for (size_t b = 0; b < n; ++b)
      if (parent[b] < 0) emit(static_cast<int>(b));
  }

  std::vector<int> new_index(n);
  Rig rig;
  for (size_t k = 0; k < n; ++k) new_index[sorted[k]] = static_cast<int>(k);
  for (int b : sorted) {
    rig.bone_names.push_back(names[b]);
    rig.parents.push_back(parent[b] < 0 ? -1 : new_index[parent[b]]);
    rig.rest_translations.push_back(translations[b]);
    rig.rest_rotations.push_back(rotations[b]);
  }
  validate_rig(rig, source);
  return rig;
}

nlohmann::json rig_to_json(const Rig& rig) {
  nlohmann::json bones = nlohmann::json::array();
  for (int b = 0; b < rig.bone_count(); ++b) {
    const glm::vec3& t = rig.rest_translations[b];
    const glm::quat& q = rig.rest_rotations[b];
    bones.push_back({{"name", rig.bone_names[b]},
                     {"parent", rig.parents[b] < 0 ? nlohmann::json() : nlohmann::json(rig.bone_names[rig.parents[b]])},
                     {"translation", {t.x, t.y, t.z}},
                     {"rotation", {q.w, q.x, q.y, q.z}}});
  }
  return {{"format", "umf-rig"}, {"version", 1}, {"units", "metres"}, {"up", "+Y"}, {"bones", bones}};
}

}  // namespace umf
