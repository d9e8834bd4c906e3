#include "umf/retarget/bvh.h"
#include "umf/retarget/rig.h"

#include <algorithm>
#include <charconv>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <functional>
#include <map>
#include <set>
#include <sstream>

#include <assimp/Importer.hpp>
#include <assimp/scene.h>
#include <glm/geometric.hpp>
#include <glm/gtc/constants.hpp>
#include <glm/gtc/matrix_access.hpp>
#include <glm/gtx/quaternion.hpp>

#include "umf/atomic_file.h"
#include "umf/error.h"

namespace umf {
namespace {

// ---------------------------------------------------------------------------
// Validation of the text before Assimp sees it: Assimp 5.2 accepts some
// broken files silently (extra values, short last lines), so channel names,
// counts and the MOTION value grid are checked here.

struct ScannedHierarchy {
  std::vector<BvhJoint> joints;
  int channel_total = 0;
  int frames = 0;
  double frame_time = 0.0;
};

bool is_channel_name(const std::string& s) {
  static const std::set<std::string> names = {"Xposition", "Yposition", "Zposition",
                                              "Xrotation", "Yrotation", "Zrotation"};
  return names.count(s) > 0;
}

bool parse_number(const std::string& s, double& v) {
  if (s.empty()) return false;
  char* end = nullptr;
  v = std::strtod(s.c_str(), &end);
  return end == s.c_str() + s.size() && std::isfinite(v);
}

class HierarchyScanner {
 public:
  HierarchyScanner(const std::string& path, const std::string& text) : path_(path) {
    std::istringstream in(text);
    std::string t;
    while (in >> t) tokens_.push_back(t);
  }

  void scan(ScannedHierarchy& out) {
    expect("HIERARCHY", "not a BVH file (no HIERARCHY keyword at the start)");
    expect("ROOT", "expected ROOT after HIERARCHY");
    std::string name = next("ROOT has no name");
    joint(out, name, -1, false, 1);
    if (pos_ < tokens_.size()) fail("unexpected '" + tokens_[pos_] + "' after the ROOT joint (only one ROOT is supported)");
  }

 private:
  // Real skeletons nest a few dozen joints deep; these bounds keep a hostile
  // file from exhausting the stack here or in Assimp's recursive reader.
  static constexpr int kMaxDepth = 256;
  static constexpr size_t kMaxJoints = 10000;

  void joint(ScannedHierarchy& out, const std::string& name, int parent, bool end_site, int depth) {
    if (depth > kMaxDepth) fail("joints nest deeper than " + std::to_string(kMaxDepth) + " levels");
    if (out.joints.size() >= kMaxJoints) fail("more than " + std::to_string(kMaxJoints) + " joints");
    int index = static_cast<int>(out.joints.size());
    BvhJoint j;
    j.name = end_site ? "EndSite_" + out.joints[parent].name : name;
    j.parent = parent;
    j.end_site = end_site;
    out.joints.push_back(j);
    const std::string who = end_site ? "End Site of joint " + out.joints[parent].name : "joint " + name;
    expect("{", who + ": expected '{'");
    bool has_offset = false;
    while (true) {
      std::string t = next(who + ": file ends inside the joint (missing '}')");
      if (t == "}") break;
      if (t == "OFFSET") {
        double v[3];
        for (double& x : v)
          if (!parse_number(next(who + ": OFFSET is incomplete"), x)) fail(who + ": OFFSET values are not numbers");
        out.joints[index].offset = glm::vec3(v[0], v[1], v[2]);
        has_offset = true;
      } else if (t == "CHANNELS" && !end_site) {
        double n;
        std::string count = next(who + ": CHANNELS has no count");
        if (!parse_number(count, n) || n != std::floor(n) || n < 1 || n > 6)
          fail(who + ": CHANNELS count '" + count + "' is not 1 to 6");
        for (int c = 0; c < static_cast<int>(n); ++c) {
          std::string ch = next(who + ": CHANNELS list is incomplete");
          if (!is_channel_name(ch))
            fail(who + ": CHANNELS " + count + " lists '" + ch + "' as channel " + std::to_string(c + 1) +
                 " (expected X/Y/Z position/rotation; channel count and names disagree)");
          out.joints[index].channels.push_back(ch);
        }
        out.channel_total += static_cast<int>(n);
      } else if (t == "JOINT" && !end_site) {
        joint(out, next(who + ": JOINT has no name"), index, false, depth + 1);
      } else if (t == "End" && !end_site) {
        expect("Site", who + ": expected 'End Site'");
        joint(out, "", index, true, depth + 1);
      } else {
        fail(who + ": unexpected '" + t + "'");
      }
    }
    if (!has_offset) fail(who + ": has no OFFSET");
  }

  std::string next(const std::string& problem) {
    if (pos_ >= tokens_.size()) fail(problem);
    return tokens_[pos_++];
  }
  void expect(const std::string& want, const std::string& problem) {
    if (pos_ >= tokens_.size() || tokens_[pos_] != want) fail(problem);
    ++pos_;
  }
  [[noreturn]] void fail(const std::string& problem) const { throw DataError(path_, problem); }

  std::string path_;
  std::vector<std::string> tokens_;
  size_t pos_ = 0;
};

// Checks "Frames:", "Frame Time:" and that every frame line holds exactly one
// number per channel.
void scan_motion(const std::string& path, const std::string& text, int first_line, ScannedHierarchy& h) {
  std::istringstream in(text);
  std::string line;
  int line_no = first_line - 1;
  auto next_nonblank = [&](std::string& out) {
    while (std::getline(in, out)) {
      ++line_no;
      if (out.find_first_not_of(" \t\r") != std::string::npos) return true;
    }
    return false;
  };
  if (!next_nonblank(line) || line.find("Frames:") == std::string::npos)
    throw DataError(path, "MOTION section has no 'Frames:' line");
  double frames;
  std::string value = line.substr(line.find("Frames:") + 7);
  value.erase(0, value.find_first_not_of(" \t"));
  value.erase(value.find_last_not_of(" \t\r") + 1);
  if (!parse_number(value, frames) || frames < 1 || frames != std::floor(frames))
    throw DataError(path, "'Frames:' value '" + value + "' is not a positive whole number");
  if (frames > 10'000'000) throw DataError(path, "'Frames:' value '" + value + "' is past the limit of 10,000,000");
  if (!next_nonblank(line) || line.find("Frame Time:") == std::string::npos)
    throw DataError(path, "MOTION section has no 'Frame Time:' line");
  value = line.substr(line.find("Frame Time:") + 11);
  value.erase(0, value.find_first_not_of(" \t"));
  value.erase(value.find_last_not_of(" \t\r") + 1);
  if (!parse_number(value, h.frame_time) || !(h.frame_time > 0.0))
    throw DataError(path, "'Frame Time:' value '" + value + "' is not a positive number");
  if (h.frame_time < 0.001 || h.frame_time > 1.0)
    throw DataError(path, "'Frame Time:' value '" + value + "' is outside 0.001-1 s (1 to 1000 fps)");
  h.frames = static_cast<int>(frames);

  int seen = 0;
  while (next_nonblank(line)) {
    std::istringstream values(line);
    std::string v;
    int count = 0;
    double x;
    while (values >> v) {
      if (!parse_number(v, x))
        throw DataError(path, "frame " + std::to_string(seen + 1) + " (line " + std::to_string(line_no) + "): '" + v +
                                  "' is not a number");
      ++count;
    }
    if (count != h.channel_total)
      throw DataError(path, "frame " + std::to_string(seen + 1) + " (line " + std::to_string(line_no) + ") has " +
                                std::to_string(count) + " values, expected " + std::to_string(h.channel_total) +
                                " (the hierarchy's channel count)");
    ++seen;
  }
  // More complete frames than declared occur in real files (Boxing_Toes.bvh
  // has one); Assimp and Blender read the declared count, and so do we.
  if (seen < h.frames)
    throw DataError(path, "MOTION section has " + std::to_string(seen) + " frames but 'Frames:' says " +
                              std::to_string(h.frames) + " (truncated file?)");
}

glm::quat to_glm(const aiQuaternion& q) { return glm::normalize(glm::quat(q.w, q.x, q.y, q.z)); }

// ---------------------------------------------------------------------------
// Name mapping.

std::string normalized(const std::string& name) {
  std::string s = name.substr(name.rfind(':') == std::string::npos ? 0 : name.rfind(':') + 1);
  std::string out;
  for (char c : s)
    if (std::isalnum(static_cast<unsigned char>(c))) out += static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return out;
}

// Names for one side: every pattern with "left"/"l" (or "right"/"r") in front.
std::set<std::string> sided(bool left, std::initializer_list<const char*> parts) {
  static const char* const left_prefixes[] = {"left", "l"};
  static const char* const right_prefixes[] = {"right", "r"};
  std::set<std::string> out;
  for (const char* p : parts)
    for (const char* prefix : left ? left_prefixes : right_prefixes) out.insert(std::string(prefix) + p);
  return out;
}

// The SMPL joints a source name can stand for; "shoulder" is resolved later.
std::map<int, std::set<std::string>> alias_table() {
  std::map<int, std::set<std::string>> t;
  t[kPelvis] = {"hips", "hip", "pelvis", "root"};
  t[kNeck] = {"neck", "neck0", "neckbase"};
  t[kHead] = {"head"};
  for (bool left : {true, false}) {
    t[left ? kLeftHip : kRightHip] = sided(left, {"upleg", "thigh", "upperleg", "hip", "femur"});
    t[left ? kLeftKnee : kRightKnee] = sided(left, {"leg", "knee", "shin", "lowerleg", "calf", "tibia"});
    t[left ? kLeftAnkle : kRightAnkle] = sided(left, {"foot", "ankle"});
    t[left ? kLeftFoot : kRightFoot] = sided(left, {"toebase", "toes", "toe", "ball"});
    t[left ? kLeftCollar : kRightCollar] = sided(left, {"collar", "clavicle"});
    t[left ? kLeftShoulder : kRightShoulder] = sided(left, {"arm", "upperarm", "uparm", "humerus"});
    t[left ? kLeftElbow : kRightElbow] = sided(left, {"forearm", "elbow", "lowerarm", "radius"});
    t[left ? kLeftWrist : kRightWrist] = sided(left, {"hand", "wrist"});
  }
  return t;
}

bool is_ancestor(const BvhClip& clip, int ancestor, int j) {
  for (int p = clip.joints[j].parent; p >= 0; p = clip.joints[p].parent)
    if (p == ancestor) return true;
  return false;
}

std::array<int, kNumJoints> map_joints(const BvhClip& clip) {
  std::array<int, kNumJoints> idx;
  idx.fill(-1);
  const auto& smpl = smpl_joint_names();
  bool all_smpl = true;
  for (int j = 0; j < kNumJoints; ++j) all_smpl = all_smpl && (idx[j] = clip.find(smpl[j])) >= 0;
  if (all_smpl) return idx;
  idx.fill(-1);

  std::vector<std::string> names;
  for (const auto& j : clip.joints) names.push_back(j.end_site ? "" : normalized(j.name));
  for (const auto& [smpl_joint, aliases] : alias_table())
    for (size_t k = 0; k < names.size() && idx[smpl_joint] < 0; ++k)
      if (aliases.count(names[k])) idx[smpl_joint] = static_cast<int>(k);

  // "LeftShoulder": a collar above an upper arm (CMU), or an upper arm below a collar (MotionBuilder).
  for (bool left : {true, false}) {
    const int collar = left ? kLeftCollar : kRightCollar, upper = left ? kLeftShoulder : kRightShoulder;
    const int elbow = left ? kLeftElbow : kRightElbow;
    auto shoulder_names = sided(left, {"shoulder"});
    for (size_t k = 0; k < names.size(); ++k) {
      if (!shoulder_names.count(names[k])) continue;
      const int s = static_cast<int>(k);
      if (idx[collar] >= 0 && clip.joints[s].parent == idx[collar]) {
        if (idx[upper] < 0) idx[upper] = s;
      } else if (idx[upper] >= 0 && is_ancestor(clip, s, idx[upper])) {
        if (idx[collar] < 0) idx[collar] = s;
      } else if (idx[elbow] >= 0 && clip.joints[idx[elbow]].parent == s) {
        if (idx[upper] < 0) idx[upper] = s;
      } else if (idx[collar] < 0) {
        idx[collar] = s;
      }
      break;
    }
  }
  // A leg without toes ends in the ankle's End Site.
  for (int toe : {kLeftFoot, kRightFoot}) {
    int ankle = toe == kLeftFoot ? idx[kLeftAnkle] : idx[kRightAnkle];
    if (idx[toe] >= 0 || ankle < 0) continue;
    for (size_t k = 0; k < clip.joints.size(); ++k)
      if (clip.joints[k].end_site && clip.joints[k].parent == ankle) idx[toe] = static_cast<int>(k);
  }
  return idx;
}

// Rest-pose global positions of a clip's joints (file units and axes).
std::vector<glm::vec3> rest_positions(const BvhClip& clip) {
  std::vector<glm::vec3> p(clip.joints.size());
  for (size_t k = 0; k < clip.joints.size(); ++k)
    p[k] = clip.joints[k].parent < 0 ? clip.joints[k].offset : p[clip.joints[k].parent] + clip.joints[k].offset;
  return p;
}

// Point at arc length fraction f along a polyline.
glm::vec3 along(const std::vector<glm::vec3>& pts, float f) {
  float total = 0.0f;
  for (size_t i = 1; i < pts.size(); ++i) total += glm::length(pts[i] - pts[i - 1]);
  if (total <= 0.0f) return pts.front();
  float want = f * total;
  for (size_t i = 1; i < pts.size(); ++i) {
    float seg = glm::length(pts[i] - pts[i - 1]);
    if (want <= seg || i + 1 == pts.size()) return seg > 0.0f ? glm::mix(pts[i - 1], pts[i], std::min(1.0f, want / seg)) : pts[i];
    want -= seg;
  }
  return pts.back();
}

void append(std::string& s, const char* format, double a, double b, double c) {
  char buf[128];
  std::snprintf(buf, sizeof(buf), format, a, b, c);
  s += buf;
}

// " %.6f" for the MOTION values: to_chars is several times faster than
// snprintf, which dominated writing (10 agents x 300 frames: 250 -> ~60 ms).
void append_value(std::string& s, double v) {
  char buf[48];
  buf[0] = ' ';
  auto r = std::to_chars(buf + 1, buf + sizeof(buf), v, std::chars_format::fixed, 6);
  s.append(buf, r.ptr);
}

// R = Rz(z) * Ry(y) * Rx(x), angles in degrees.
glm::vec3 euler_zyx_degrees(const glm::quat& q) {
  glm::mat3 m = glm::mat3_cast(glm::normalize(q));
  auto R = [&m](int r, int c) { return m[c][r]; };
  float sy = std::clamp(-R(2, 0), -1.0f, 1.0f);
  float x, y = std::asin(sy), z;
  if (std::abs(sy) < 0.99999f) {
    x = std::atan2(R(2, 1), R(2, 2));
    z = std::atan2(R(1, 0), R(0, 0));
  } else {
    x = 0.0f;
    z = std::atan2(-R(0, 1), R(1, 1));
  }
  return glm::degrees(glm::vec3(x, y, z));
}

}  // namespace

int BvhClip::find(const std::string& name) const {
  for (size_t k = 0; k < joints.size(); ++k)
    if (joints[k].name == name) return static_cast<int>(k);
  return -1;
}

BvhClip read_bvh(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw DataError(path, "cannot open BVH file");
  std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  size_t motion = text.find("MOTION");
  if (motion == std::string::npos) throw DataError(path, "BVH file has no MOTION section");
  ScannedHierarchy h;
  HierarchyScanner(path, text.substr(0, motion)).scan(h);
  const int motion_line = static_cast<int>(std::count(text.begin(), text.begin() + motion, '\n')) + 1;
  scan_motion(path, text.substr(motion + 6), motion_line, h);

  Assimp::Importer importer;
  const aiScene* scene = importer.ReadFile(path, 0);
  if (!scene || !scene->mRootNode) throw DataError(path, std::string("Assimp cannot read it: ") + importer.GetErrorString());
  if (scene->mNumAnimations < 1) throw DataError(path, "Assimp found no animation in it");
  const aiAnimation* anim = scene->mAnimations[0];

  // Nodes in file order (depth first), matched to the scanned hierarchy.
  std::vector<const aiNode*> nodes;
  std::function<void(const aiNode*)> visit = [&](const aiNode* n) {
    nodes.push_back(n);
    for (unsigned c = 0; c < n->mNumChildren; ++c) visit(n->mChildren[c]);
  };
  const aiNode* root = scene->mRootNode->FindNode(h.joints[0].name.c_str());
  if (!root) throw DataError(path, "Assimp's scene has no node for the ROOT joint " + h.joints[0].name);
  visit(root);
  if (nodes.size() != h.joints.size())
    throw DataError(path, "Assimp found " + std::to_string(nodes.size()) + " nodes, the hierarchy has " +
                              std::to_string(h.joints.size()));
  std::map<std::string, const aiNodeAnim*> channels;
  for (unsigned c = 0; c < anim->mNumChannels; ++c) channels[anim->mChannels[c]->mNodeName.C_Str()] = anim->mChannels[c];

  BvhClip clip;
  clip.path = path;
  clip.fps = static_cast<float>(1.0 / h.frame_time);
  clip.joints = h.joints;
  std::vector<const aiNodeAnim*> keyed(nodes.size(), nullptr);
  for (size_t k = 0; k < nodes.size(); ++k) {
    if (clip.joints[k].name != nodes[k]->mName.C_Str())
      throw DataError(path, "Assimp's node " + std::string(nodes[k]->mName.C_Str()) + " does not match joint " +
                                clip.joints[k].name);
    auto it = channels.find(clip.joints[k].name);
    if (it != channels.end()) keyed[k] = it->second;
  }
  const aiNodeAnim* root_keys = keyed[0];
  if (!root_keys || static_cast<int>(root_keys->mNumRotationKeys) != h.frames)
    throw DataError(path, "Assimp read " + std::to_string(root_keys ? root_keys->mNumRotationKeys : 0) +
                              " frames, 'Frames:' says " + std::to_string(h.frames));

  // Transform of everything above the ROOT joint (identity for plain BVH).
  aiMatrix4x4 above;
  for (const aiNode* p = root->mParent; p; p = p->mParent) above = p->mTransformation * above;
  aiVector3D above_t;
  aiQuaternion above_q;
  above.DecomposeNoScaling(above_q, above_t);
  const glm::quat base_rot = to_glm(above_q);
  const glm::vec3 base_pos(above_t.x, above_t.y, above_t.z);

  clip.positions.assign(h.frames, std::vector<glm::vec3>(nodes.size()));
  std::vector<glm::quat> rot(nodes.size());
  for (int f = 0; f < h.frames; ++f) {
    auto& pos = clip.positions[f];
    for (size_t k = 0; k < nodes.size(); ++k) {
      glm::vec3 t;
      glm::quat r(1, 0, 0, 0);
      if (const aiNodeAnim* a = keyed[k]) {
        const auto& pk = a->mPositionKeys[std::min<unsigned>(f, a->mNumPositionKeys - 1)].mValue;
        t = {pk.x, pk.y, pk.z};
        r = to_glm(a->mRotationKeys[std::min<unsigned>(f, a->mNumRotationKeys - 1)].mValue);
      } else {
        const aiMatrix4x4& m = nodes[k]->mTransformation;
        t = {m.a4, m.b4, m.c4};
      }
      const int parent = clip.joints[k].parent;
      if (parent < 0) {
        pos[k] = base_pos + base_rot * t;
        rot[k] = base_rot * r;
      } else {
        pos[k] = pos[parent] + rot[parent] * t;
        rot[k] = rot[parent] * r;
      }
    }
  }
  return clip;
}

JointMotion map_to_smpl22(const BvhClip& clip, const BvhMapOptions& options, BvhMapReport* report) {
  const std::string& path = clip.path;
  if (clip.joints.empty() || clip.num_frames() < 1) throw DataError(path, "BVH clip has no joints or no frames");
  std::array<int, kNumJoints> idx = map_joints(clip);
  const auto& smpl = smpl_joint_names();

  std::vector<std::string> missing;
  auto require = [&](std::initializer_list<int> joints) {
    missing.clear();
    for (int j : joints)
      if (idx[j] < 0) missing.push_back(smpl[j]);
  };
  auto unknown_names = [&] {
    std::set<int> used(idx.begin(), idx.end());
    std::string s;
    for (size_t k = 0; k < clip.joints.size(); ++k)
      if (!clip.joints[k].end_site && !used.count(static_cast<int>(k))) s += (s.empty() ? "" : ", ") + clip.joints[k].name;
    return s.empty() ? std::string("none") : s;
  };
  auto list = [](const std::vector<std::string>& v) {
    std::string s;
    for (const auto& x : v) s += (s.empty() ? "" : ", ") + x;
    return s;
  };
  require({kPelvis, kLeftHip, kRightHip, kLeftKnee, kRightKnee, kLeftAnkle, kRightAnkle, kLeftFoot, kRightFoot});
  if (!missing.empty())
    throw DataError(path, "no recognisable hips or legs: SMPL joints " + list(missing) +
                              " have no source joint; joints not recognised: " + unknown_names());
  require({kNeck, kHead, kLeftShoulder, kRightShoulder, kLeftElbow, kRightElbow, kLeftWrist, kRightWrist});
  if (!missing.empty())
    throw DataError(path, "required joints " + list(missing) + " have no source joint; joints not recognised: " +
                              unknown_names());
  if (!is_ancestor(clip, idx[kPelvis], idx[kNeck]))
    throw DataError(path, "the neck joint " + clip.joints[idx[kNeck]].name + " does not hang below the hips");

  // Up axis: the dominant direction from the ankles to the head at rest.
  std::vector<glm::vec3> rest = rest_positions(clip);
  glm::vec3 up = rest[idx[kHead]] - 0.5f * (rest[idx[kLeftAnkle]] + rest[idx[kRightAnkle]]);
  int axis = 0;
  for (int a = 1; a < 3; ++a)
    if (std::abs(up[a]) > std::abs(up[axis])) axis = a;
  glm::vec3 up_dir(0.0f);
  up_dir[axis] = up[axis] >= 0.0f ? 1.0f : -1.0f;
  const glm::quat to_y_up = glm::rotation(up_dir, glm::vec3(0, 1, 0));
  for (auto& p : rest) p = to_y_up * p;

  // Units: the candidate that makes the standing body closest to 1.7 m.
  int head_end = -1;
  for (size_t k = 0; k < clip.joints.size(); ++k)
    if (clip.joints[k].end_site && clip.joints[k].parent == idx[kHead]) head_end = static_cast<int>(k);
  float lowest = rest[idx[kLeftAnkle]].y;
  for (int j : {kLeftAnkle, kRightAnkle, kLeftFoot, kRightFoot}) lowest = std::min(lowest, rest[idx[j]].y);
  auto height_in_metres = [&](float mpu) {
    return head_end >= 0 ? (rest[head_end].y - lowest) * mpu : (rest[idx[kHead]].y - lowest) * mpu + 0.10f;
  };
  struct Unit {
    const char* name;
    float metres;
  };
  const Unit units[] = {{"metres", 1.0f}, {"centimetres", 0.01f}, {"inches", 0.0254f}, {"CMU units", 0.056444f}};
  Unit chosen = units[0];
  if (options.metres_per_unit > 0.0f) {
    chosen = {"given", options.metres_per_unit};
  } else {
    float best = 1e30f;
    for (const auto& u : units) {
      float h = height_in_metres(u.metres);
      float score = h > 0.0f ? std::abs(std::log(h / 1.7f)) : 1e30f;
      if (score < best) best = score, chosen = u;
    }
  }
  const float standing = height_in_metres(chosen.metres);
  if (!(standing > 0.0f)) throw DataError(path, "the head is not above the feet in the rest pose");

  // Spine chain from the pelvis to the neck, and the SMPL length fractions along it.
  std::vector<int> chain;
  for (int k = idx[kNeck]; k >= 0; k = clip.joints[k].parent) {
    chain.push_back(k);
    if (k == idx[kPelvis]) break;
  }
  std::reverse(chain.begin(), chain.end());
  const Skeleton ref = smpl_reference_skeleton();
  const float l1 = ref.bone_length(kSpine1), l2 = ref.bone_length(kSpine2), l3 = ref.bone_length(kSpine3),
              l4 = ref.bone_length(kNeck);
  const float total = l1 + l2 + l3 + l4;
  const float fractions[3] = {l1 / total, (l1 + l2) / total, (l1 + l2 + l3) / total};
  // A collar that sits on the neck carries no direction; it is placed instead.
  bool place_collar[2];
  for (int side = 0; side < 2; ++side) {
    int c = idx[side == 0 ? kLeftCollar : kRightCollar];
    place_collar[side] = c < 0 || glm::length(rest[c] - rest[idx[kNeck]]) * chosen.metres < 0.02f;
  }

  JointMotion out;
  out.fps = clip.fps;
  out.frames.resize(clip.num_frames());
  std::vector<glm::vec3> spine_pts(chain.size());
  for (int f = 0; f < clip.num_frames(); ++f) {
    auto world = [&](int k) { return (to_y_up * clip.positions[f][k]) * chosen.metres; };
    JointPositions& p = out.frames[f];
    for (int j = 0; j < kNumJoints; ++j)
      if (idx[j] >= 0) p[j] = world(idx[j]);
    for (size_t i = 0; i < chain.size(); ++i) spine_pts[i] = world(chain[i]);
    p[kSpine1] = along(spine_pts, fractions[0]);
    p[kSpine2] = along(spine_pts, fractions[1]);
    p[kSpine3] = along(spine_pts, fractions[2]);
    if (place_collar[0]) p[kLeftCollar] = glm::mix(p[kNeck], p[kLeftShoulder], 0.4f);
    if (place_collar[1]) p[kRightCollar] = glm::mix(p[kNeck], p[kRightShoulder], 0.4f);
  }

  float shift = 0.0f;
  if (options.floor_at_zero) {
    // The 5th percentile of the per-frame lowest foot joint, so that a few
    // glitched frames do not lift the whole clip.
    std::vector<float> low(out.frames.size());
    for (size_t f = 0; f < out.frames.size(); ++f) {
      const auto& p = out.frames[f];
      low[f] = std::min({p[kLeftAnkle].y, p[kRightAnkle].y, p[kLeftFoot].y, p[kRightFoot].y});
    }
    size_t q = low.size() / 20;
    std::nth_element(low.begin(), low.begin() + q, low.end());
    shift = low[q];
    for (auto& frame : out.frames)
      for (auto& p : frame) p.y -= shift;
  }

  if (report) {
    report->unit = chosen.name;
    report->metres_per_unit = chosen.metres;
    const char* axis_names[3] = {"X", "Y", "Z"};
    report->up_axis = std::string(up_dir[axis] > 0 ? "+" : "-") + axis_names[axis];
    report->standing_height = standing;
    report->floor_shift = shift;
    for (int j = 0; j < kNumJoints; ++j) report->sources[j] = idx[j] >= 0 ? clip.joints[idx[j]].name : "";
    for (int j : {kSpine1, kSpine2, kSpine3}) report->sources[j] = "";
    if (place_collar[0]) report->sources[kLeftCollar] = "";
    if (place_collar[1]) report->sources[kRightCollar] = "";
  }
  return out;
}

void write_bvh(const std::string& path, const RigAnimation& motion, const BvhWriteOptions& options) {
  validate_animation(motion, path);
  const double scale = options.units == BvhUnits::kCentimetres ? 100.0 : 1.0;
  const Rig& rig = motion.rig;
  // Z up: the whole motion turned +90 degrees about X (Y -> Z); only the
  // root's translation and rotation change, the children stay in its frame.
  const glm::quat to_up = options.up == BvhUpAxis::kZ ? glm::angleAxis(glm::half_pi<float>(), glm::vec3(1, 0, 0))
                                                       : glm::quat(1, 0, 0, 0);
  std::vector<std::vector<int>> children(rig.bone_count());
  for (int b = 1; b < rig.bone_count(); ++b) children[rig.parents[b]].push_back(b);
  auto bvh_name = [](std::string n) {
    for (char& c : n)
      if (std::isspace(static_cast<unsigned char>(c))) c = '_';
    return n;
  };

  std::string s = "HIERARCHY\n";
  std::vector<int> order;  // depth-first output order, the column order of MOTION
  std::function<void(int, int)> emit = [&](int b, int depth) {
    std::string pad(static_cast<size_t>(depth) * 2, ' ');
    glm::vec3 o = b == 0 ? to_up * rig.rest_translations[0] : rig.rest_translations[b];
    s += pad + (b == 0 ? "ROOT " : "JOINT ") + bvh_name(rig.bone_names[b]) + "\n" + pad + "{\n";
    append(s, (pad + "  OFFSET %.6f %.6f %.6f\n").c_str(), o.x * scale, o.y * scale, o.z * scale);
    s += pad + (b == 0 ? "  CHANNELS 6 Xposition Yposition Zposition Zrotation Yrotation Xrotation\n"
                       : "  CHANNELS 3 Zrotation Yrotation Xrotation\n");
    order.push_back(b);
    for (int c : children[b]) emit(c, depth + 1);
    if (children[b].empty()) {
      // The end of the bone: 10 cm up for a head, else half the bone's own offset.
      const glm::vec3& own = rig.rest_translations[b];
      bool head = rig.bone_names[b] == "head" || glm::length(own) < 1e-4f;
      glm::vec3 end = head ? glm::vec3(0.0f, 0.10f, 0.0f) : 0.5f * own;
      s += pad + "  End Site\n" + pad + "  {\n";
      append(s, (pad + "    OFFSET %.6f %.6f %.6f\n").c_str(), end.x * scale, end.y * scale, end.z * scale);
      s += pad + "  }\n";
    }
    s += pad + "}\n";
  };
  emit(0, 0);

  char buf[64];
  std::snprintf(buf, sizeof(buf), "%.8f", 1.0 / motion.fps);
  s += "MOTION\nFrames: " + std::to_string(motion.num_frames()) + "\nFrame Time: " + buf + "\n";
  for (int t = 0; t < motion.num_frames(); ++t) {
    const glm::vec3 root = to_up * motion.root_translations[t];
    append(s, "%.6f %.6f %.6f", root.x * scale, root.y * scale, root.z * scale);
    for (int b : order) {
      glm::vec3 e = euler_zyx_degrees(b == 0 ? to_up * motion.rotations[t][0] : motion.rotations[t][b]);
      append_value(s, e.z);
      append_value(s, e.y);
      append_value(s, e.x);
    }
    s += "\n";
  }
  write_file_atomic(path, s);
}

void write_bvh(const std::string& path, const RotationMotion& motion, const BvhWriteOptions& options) {
  if (motion.num_frames() < 1) throw InvalidArgument("write_bvh: the motion has no frames (" + path + ")");
  if (static_cast<int>(motion.root_positions.size()) != motion.num_frames())
    throw InvalidArgument("write_bvh: root positions and rotations differ in length (" + path + ")");
  if (!(motion.fps > 0.0f)) throw InvalidArgument("write_bvh: fps must be positive (" + path + ")");
  write_bvh(path, smpl_rig_animation(motion, "agent"), options);
}

}  // namespace umf
