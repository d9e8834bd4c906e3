// glTF 2.0 writer for animated skeletons (.gltf with an embedded base64
// buffer, or .glb).
//
// Format choices:
// - glTF's own axes and units (Y up, metres), which are the rig's: values are
//   written unchanged.
// - Nodes: per agent an unrotated node named after the agent (Blender makes it
//   the armature object), under it the bone hierarchy with each bone's rest
//   translation and rotation; bone names "<agent>:<bone>".
// - One skin per agent over its bones, `skeleton` = the root bone, inverse
//   bind matrices = inverse rest world transforms. No mesh: Blender's importer
//   builds armatures from skins alone, and a skeleton needs no geometry.
// - One animation for all agents: LINEAR samplers, a key per frame at
//   frame / fps seconds (one time accessor per distinct frame count),
//   translation of each root bone, rotation of every bone as unit quaternions
//   kept in one hemisphere over time so interpolation takes the short way.
// - Binary layout: one buffer, one buffer view per accessor, every view
//   4-byte aligned (all data is float).
#include "umf/retarget/gltf.h"

#include <algorithm>
#include <cctype>
#include <cstdint>
#include <cstring>
#include <map>
#include <set>

#include <glm/gtc/matrix_transform.hpp>
#include <glm/gtc/type_ptr.hpp>
#include <nlohmann/json.hpp>

#include "umf/atomic_file.h"
#include "umf/error.h"

namespace umf {

namespace {

using nlohmann::json;

constexpr int kFloat = 5126;  // glTF componentType FLOAT

// The binary buffer and the accessors/buffer views that describe it.
class BufferBuilder {
 public:
  // Appends floats as one accessor; returns its index. min/max are recorded
  // when `bounds` is set (glTF requires them on animation inputs).
  int add(const std::vector<float>& values, const char* type, int components, bool bounds = false) {
    const size_t offset = bytes_.size();
    bytes_.append(reinterpret_cast<const char*>(values.data()), values.size() * sizeof(float));
    views_.push_back({{"buffer", 0}, {"byteOffset", offset}, {"byteLength", values.size() * sizeof(float)}});
    json accessor = {{"bufferView", views_.size() - 1},
                     {"componentType", kFloat},
                     {"count", values.size() / components},
                     {"type", type}};
    if (bounds) {
      std::vector<float> lo(values.begin(), values.begin() + components), hi = lo;
      for (size_t i = 0; i < values.size(); ++i) {
        lo[i % components] = std::min(lo[i % components], values[i]);
        hi[i % components] = std::max(hi[i % components], values[i]);
      }
      accessor["min"] = lo;
      accessor["max"] = hi;
    }
    accessors_.push_back(std::move(accessor));
    return static_cast<int>(accessors_.size() - 1);
  }

  const std::string& bytes() const { return bytes_; }
  json& accessors() { return accessors_; }
  json& views() { return views_; }

 private:
  std::string bytes_;
  json accessors_ = json::array();
  json views_ = json::array();
};

void push(std::vector<float>& out, const glm::vec3& v) { out.insert(out.end(), {v.x, v.y, v.z}); }
void push(std::vector<float>& out, const glm::quat& q) { out.insert(out.end(), {q.x, q.y, q.z, q.w}); }

json rest_node(const std::string& name, const glm::vec3& t, const glm::quat& r) {
  glm::quat q = glm::normalize(r);
  json node = {{"name", name}};
  node["translation"] = json::array({t.x, t.y, t.z});
  node["rotation"] = json::array({q.x, q.y, q.z, q.w});
  return node;
}

json channel(int sampler, int node, const char* path) {
  json target = {{"node", node}, {"path", path}};
  json c = {{"sampler", sampler}};
  c["target"] = std::move(target);
  return c;
}

// The glTF document (JSON) and its binary buffer.
struct GltfDocument {
  json gltf;
  std::string buffer;
};

GltfDocument build_document(const std::vector<RigAnimation>& agents) {
  BufferBuilder data;
  json nodes = json::array(), skins = json::array(), scene_nodes = json::array();
  json channels = json::array(), samplers = json::array();
  std::map<int, int> time_accessors;  // frame count -> accessor
  const float fps = agents[0].fps;

  auto sampler = [&](int input, int output) {
    samplers.push_back({{"input", input}, {"output", output}, {"interpolation", "LINEAR"}});
    return static_cast<int>(samplers.size() - 1);
  };

  for (const auto& a : agents) {
    const int bones = a.rig.bone_count();
    const int frames = a.num_frames();
    const int agent_node = static_cast<int>(nodes.size());
    const int first_bone = agent_node + 1;
    json agent = {{"name", a.name}};
    agent["children"] = json::array({first_bone});
    nodes.push_back(std::move(agent));
    scene_nodes.push_back(agent_node);
    for (int b = 0; b < bones; ++b)
      nodes.push_back(rest_node(a.name + ":" + a.rig.bone_names[b], a.rig.rest_translations[b], a.rig.rest_rotations[b]));
    for (int b = 1; b < bones; ++b) {
      json& children = nodes[first_bone + a.rig.parents[b]]["children"];
      if (children.is_null()) children = json::array();
      children.push_back(first_bone + b);
    }

    // Skin: joints in rig order, inverse bind = inverse rest world transform.
    std::vector<float> inverse_binds;
    json joints = json::array();
    auto rest_world = rig_rest_world_transforms(a.rig);
    for (int b = 0; b < bones; ++b) {
      glm::mat4 inverse = glm::inverse(rest_world[b]);
      const float* m = glm::value_ptr(inverse);  // column-major, as glTF
      inverse_binds.insert(inverse_binds.end(), m, m + 16);
      joints.push_back(first_bone + b);
    }
    skins.push_back({{"name", a.name},
                     {"joints", joints},
                     {"skeleton", first_bone},
                     {"inverseBindMatrices", data.add(inverse_binds, "MAT4", 16)}});

    // Animation: shared times, root translation, every bone's rotation.
    auto found = time_accessors.find(frames);
    if (found == time_accessors.end()) {
      std::vector<float> times(frames);
      for (int f = 0; f < frames; ++f) times[f] = static_cast<float>(f / static_cast<double>(fps));
      found = time_accessors.emplace(frames, data.add(times, "SCALAR", 1, true)).first;
    }
    const int input = found->second;
    std::vector<float> root;
    root.reserve(3 * frames);
    for (const auto& t : a.root_translations) push(root, t);
    channels.push_back(channel(sampler(input, data.add(root, "VEC3", 3)), first_bone, "translation"));
    std::vector<float> rotations;
    for (int b = 0; b < bones; ++b) {
      rotations.clear();
      rotations.reserve(4 * frames);
      glm::quat previous = a.rotations[0][b];
      for (int f = 0; f < frames; ++f) {
        glm::quat q = glm::normalize(a.rotations[f][b]);
        if (glm::dot(q, previous) < 0.0f) q = -q;
        push(rotations, q);
        previous = q;
      }
      channels.push_back(channel(sampler(input, data.add(rotations, "VEC4", 4)), first_bone + b, "rotation"));
    }
  }

  GltfDocument doc;
  json& g = doc.gltf;
  g = json::object();
  g["asset"] = {{"version", "2.0"}, {"generator", "umf (Unified Motion Flow) glTF writer"}};
  g["scene"] = 0;
  json scene = {{"name", "Scene"}};
  scene["nodes"] = scene_nodes;
  g["scenes"] = json::array({scene});
  g["nodes"] = std::move(nodes);
  g["skins"] = std::move(skins);
  json animation = {{"name", agents.size() == 1 ? agents[0].name : std::string("Take 001")}};
  animation["channels"] = std::move(channels);
  animation["samplers"] = std::move(samplers);
  g["animations"] = json::array({animation});
  g["accessors"] = std::move(data.accessors());
  g["bufferViews"] = std::move(data.views());
  json buffer = {{"byteLength", data.bytes().size()}};
  g["buffers"] = json::array({buffer});
  doc.buffer = data.bytes();
  return doc;
}

std::string base64(const std::string& bytes) {
  static const char kAlphabet[] = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  out.reserve((bytes.size() + 2) / 3 * 4);
  size_t i = 0;
  for (; i + 2 < bytes.size(); i += 3) {
    const uint32_t v = (uint8_t(bytes[i]) << 16) | (uint8_t(bytes[i + 1]) << 8) | uint8_t(bytes[i + 2]);
    for (int s = 18; s >= 0; s -= 6) out.push_back(kAlphabet[(v >> s) & 63]);
  }
  if (i < bytes.size()) {
    uint32_t v = uint8_t(bytes[i]) << 16;
    if (i + 1 < bytes.size()) v |= uint8_t(bytes[i + 1]) << 8;
    out.push_back(kAlphabet[(v >> 18) & 63]);
    out.push_back(kAlphabet[(v >> 12) & 63]);
    out.push_back(i + 1 < bytes.size() ? kAlphabet[(v >> 6) & 63] : '=');
    out.push_back('=');
  }
  return out;
}

void put_u32(std::string& out, uint32_t v) {
  char b[4];
  std::memcpy(b, &v, 4);  // little-endian hosts, as GLB
  out.append(b, 4);
}

// GLB: 12-byte header, a JSON chunk padded with spaces, a BIN chunk padded
// with zeros; chunk lengths are multiples of 4.
std::string glb_container(const std::string& json_text, const std::string& bin) {
  std::string text = json_text;
  text.append((4 - text.size() % 4) % 4, ' ');
  std::string data = bin;
  data.append((4 - data.size() % 4) % 4, '\0');
  std::string out;
  out.reserve(12 + 8 + text.size() + 8 + data.size());
  out.append("glTF", 4);
  put_u32(out, 2);
  put_u32(out, static_cast<uint32_t>(12 + 8 + text.size() + 8 + data.size()));
  put_u32(out, static_cast<uint32_t>(text.size()));
  put_u32(out, 0x4E4F534A);  // "JSON"
  out += text;
  put_u32(out, static_cast<uint32_t>(data.size()));
  put_u32(out, 0x004E4942);  // "BIN\0"
  out += data;
  return out;
}

std::string lower_extension(const std::string& path) {
  const size_t dot = path.find_last_of('.');
  const size_t slash = path.find_last_of('/');
  if (dot == std::string::npos || (slash != std::string::npos && dot < slash)) return "";
  std::string ext = path.substr(dot);
  for (char& c : ext) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return ext;
}

}  // namespace

void write_gltf(const std::string& path, const std::vector<RigAnimation>& agents) {
  const std::string ext = lower_extension(path);
  if (ext != ".gltf" && ext != ".glb")
    throw InvalidArgument(path + ": the glTF writer needs a .gltf or .glb file name");
  validate_animations(agents, path);
  GltfDocument doc = build_document(agents);
  if (ext == ".glb") {
    write_file_atomic(path, glb_container(doc.gltf.dump(), doc.buffer));
  } else {
    doc.gltf["buffers"][0]["uri"] = "data:application/octet-stream;base64," + base64(doc.buffer);
    write_file_atomic(path, doc.gltf.dump(1, ' '));
  }
}

}  // namespace umf
