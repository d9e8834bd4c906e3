#include "umf/retarget/bone_map.h"

#include <algorithm>
#include <cctype>
#include <fstream>
#include <functional>
#include <map>
#include <set>

#include <glm/geometric.hpp>

#include "umf/error.h"
#include "umf/json_limits.h"

namespace umf {
namespace {

// One spelling of a rig family: a candidate list per SMPL joint, "*" standing
// for the side word of the variant (Left/Right, L/R, l/r).
struct PresetVariant {
  const char* left;
  const char* right;
  std::array<std::vector<const char*>, kNumJoints> names;
};

struct Preset {
  const char* name;
  std::vector<PresetVariant> variants;
};

// Joint order: pelvis, left_hip, right_hip, spine1, left_knee, right_knee,
// spine2, left_ankle, right_ankle, spine3, left_foot, right_foot, neck,
// left_collar, right_collar, head, left_shoulder, right_shoulder, left_elbow,
// right_elbow, left_wrist, right_wrist. Sided joints list the left spelling;
// the right one is made by swapping the side word.
PresetVariant variant(const char* left, const char* right, std::array<std::vector<const char*>, kNumJoints> names) {
  return PresetVariant{left, right, std::move(names)};
}

const std::vector<Preset>& presets() {
  static const std::vector<Preset> table = {
      {"mixamo",
       {variant("Left", "Right",
                {{{"mixamorig:Hips"}, {"mixamorig:*UpLeg"}, {"mixamorig:*UpLeg"}, {"mixamorig:Spine"},
                  {"mixamorig:*Leg"}, {"mixamorig:*Leg"}, {"mixamorig:Spine1"}, {"mixamorig:*Foot"},
                  {"mixamorig:*Foot"}, {"mixamorig:Spine2"}, {"mixamorig:*ToeBase"}, {"mixamorig:*ToeBase"},
                  {"mixamorig:Neck"}, {"mixamorig:*Shoulder"}, {"mixamorig:*Shoulder"}, {"mixamorig:Head"},
                  {"mixamorig:*Arm"}, {"mixamorig:*Arm"}, {"mixamorig:*ForeArm"}, {"mixamorig:*ForeArm"},
                  {"mixamorig:*Hand"}, {"mixamorig:*Hand"}}})}},
      // Blender's human metarig (Rigify), and the deform bones of the rig Rigify generates.
      {"rigify",
       {variant("L", "R",
                {{{"spine"}, {"thigh.*"}, {"thigh.*"}, {"spine.001"}, {"shin.*"}, {"shin.*"}, {"spine.002"},
                  {"foot.*"}, {"foot.*"}, {"spine.003"}, {"toe.*"}, {"toe.*"}, {"spine.004"}, {"shoulder.*"},
                  {"shoulder.*"}, {"spine.006"}, {"upper_arm.*"}, {"upper_arm.*"}, {"forearm.*"}, {"forearm.*"},
                  {"hand.*"}, {"hand.*"}}}),
        variant("L", "R",
                {{{"DEF-spine"}, {"DEF-thigh.*"}, {"DEF-thigh.*"}, {"DEF-spine.001"}, {"DEF-shin.*"},
                  {"DEF-shin.*"}, {"DEF-spine.002"}, {"DEF-foot.*"}, {"DEF-foot.*"}, {"DEF-spine.003"},
                  {"DEF-toe.*"}, {"DEF-toe.*"}, {"DEF-spine.004"}, {"DEF-shoulder.*"}, {"DEF-shoulder.*"},
                  {"DEF-spine.006"}, {"DEF-upper_arm.*"}, {"DEF-upper_arm.*"}, {"DEF-forearm.*"},
                  {"DEF-forearm.*"}, {"DEF-hand.*"}, {"DEF-hand.*"}}})}},
      // Unreal mannequin (UE4 spine_01..03, UE5 spine_01..05: the chest is the last one).
      {"unreal",
       {variant("l", "r",
                {{{"pelvis"}, {"thigh_*"}, {"thigh_*"}, {"spine_01"}, {"calf_*"}, {"calf_*"}, {"spine_02"},
                  {"foot_*"}, {"foot_*"}, {"spine_05", "spine_03"}, {"ball_*"}, {"ball_*"}, {"neck_01"},
                  {"clavicle_*"}, {"clavicle_*"}, {"head"}, {"upperarm_*"}, {"upperarm_*"}, {"lowerarm_*"},
                  {"lowerarm_*"}, {"hand_*"}, {"hand_*"}}})}},
      // CMU's BVH conversion (LeftShoulder is the collar), and the MotionBuilder
      // names of Boxing_Toes.bvh (LeftShoulder is the upper arm).
      {"cmu",
       {variant("Left", "Right",
                {{{"Hips"}, {"*UpLeg"}, {"*UpLeg"}, {"LowerBack"}, {"*Leg"}, {"*Leg"}, {"Spine"}, {"*Foot"},
                  {"*Foot"}, {"Spine1"}, {"*ToeBase"}, {"*ToeBase"}, {"Neck"}, {"*Shoulder"}, {"*Shoulder"},
                  {"Head"}, {"*Arm"}, {"*Arm"}, {"*ForeArm"}, {"*ForeArm"}, {"*Hand"}, {"*Hand"}}}),
        variant("Left", "Right",
                {{{"Hips"}, {"*Hip"}, {"*Hip"}, {"Ab"}, {"*Knee"}, {"*Knee"}, {}, {"*Ankle"}, {"*Ankle"},
                  {"Chest"}, {"*Toes"}, {"*Toes"}, {"Neck"}, {"*Collar"}, {"*Collar"}, {"Head"}, {"*Shoulder"},
                  {"*Shoulder"}, {"*Elbow"}, {"*Elbow"}, {"*Wrist"}, {"*Wrist"}}})}},
      // The project's own names; the tolerant match also takes SMPL/SMPL-X's
      // Pelvis, L_Hip, R_Knee, Spine1, L_Collar, ...
      {"smpl",
       {variant("left", "right",
                {{{"pelvis"}, {"*_hip"}, {"*_hip"}, {"spine1"}, {"*_knee"}, {"*_knee"}, {"spine2"}, {"*_ankle"},
                  {"*_ankle"}, {"spine3"}, {"*_foot"}, {"*_foot"}, {"neck"}, {"*_collar"}, {"*_collar"}, {"head"},
                  {"*_shoulder"}, {"*_shoulder"}, {"*_elbow"}, {"*_elbow"}, {"*_wrist"}, {"*_wrist"}}})}},
  };
  return table;
}

bool is_right_joint(int j) { return smpl_joint_names()[j].rfind("right_", 0) == 0; }

std::string spelled(const PresetVariant& v, int joint, const char* pattern) {
  std::string s = pattern;
  const size_t star = s.find('*');
  if (star != std::string::npos) s.replace(star, 1, is_right_joint(joint) ? v.right : v.left);
  return s;
}

const Preset* find_preset(const std::string& name) {
  for (const auto& p : presets())
    if (name == p.name) return &p;
  return nullptr;
}

std::string known_presets() {
  std::string s;
  for (const auto& n : bone_map_preset_names()) s += (s.empty() ? "" : ", ") + n;
  return s;
}

// Canonical names of a rig's bones.
std::multimap<std::string, int> canonical_index(const Rig& rig) {
  std::multimap<std::string, int> index;
  for (int b = 0; b < rig.bone_count(); ++b) index.emplace(canonical_bone_name(rig.bone_names[b]), b);
  return index;
}

// A preset variant's spelling on this rig: exact name first, else a unique
// tolerant match, else the first tolerant match in bone order.
BoneMap match_variant(const Rig& rig, const std::multimap<std::string, int>& index, const PresetVariant& v) {
  BoneMap map;
  std::set<int> used;
  for (int j = 0; j < kNumJoints; ++j) {
    for (const char* pattern : v.names[j]) {
      const std::string name = spelled(v, j, pattern);
      int bone = rig.find(name);
      if (bone < 0) {
        auto range = index.equal_range(canonical_bone_name(name));
        for (auto it = range.first; it != range.second; ++it)
          if (!used.count(it->second) && (bone < 0 || it->second < bone)) bone = it->second;
      }
      if (bone >= 0 && !used.count(bone)) {
        map.bones[j] = rig.bone_names[bone];
        used.insert(bone);
        break;
      }
    }
  }
  return map;
}

constexpr std::array<int, 7> kRequiredJoints = {kPelvis, kLeftHip, kRightHip, kLeftKnee, kRightKnee, kLeftAnkle,
                                                kRightAnkle};

std::vector<std::string> missing_required(const BoneMap& map) {
  std::vector<std::string> missing;
  for (int j : kRequiredJoints)
    if (!map.mapped(j)) missing.push_back(smpl_joint_names()[j]);
  return missing;
}

// ---------------------------------------------------------------------------
// Topology: the joints from the rest pose's shape when the names say nothing.

class TopologyDetector {
 public:
  explicit TopologyDetector(const Rig& rig) : rig_(rig), n_(rig.bone_count()), children_(n_) {
    auto world = rig_rest_world_transforms(rig);
    pos_.resize(n_);
    for (int b = 0; b < n_; ++b) pos_[b] = glm::vec3(world[b][3]);
    for (int b = 1; b < n_; ++b) children_[rig.parents[b]].push_back(b);
    lowest_.resize(n_);
    highest_.resize(n_);
    for (int b = n_ - 1; b >= 0; --b) {  // children come after parents
      lowest_[b] = highest_[b] = b;
      for (int c : children_[b]) {
        if (pos_[lowest_[c]].y < pos_[lowest_[b]].y) lowest_[b] = lowest_[c];
        if (pos_[highest_[c]].y > pos_[highest_[b]].y) highest_[b] = highest_[c];
      }
    }
    height_ = pos_[highest_[0]].y - pos_[lowest_[0]].y;
  }

  BoneMap detect() {
    BoneMap map;
    if (!(height_ > 0.0f)) return map;
    std::array<int, kNumJoints> idx;
    idx.fill(-1);

    // Pelvis: the first bone with two children hanging far down (legs).
    int pelvis = -1, spine_child = -1;
    std::vector<int> leg_children;
    for (int b = 0; b < n_ && pelvis < 0; ++b) {
      std::vector<int> legs;
      int up = -1;
      for (int c : children_[b]) {
        if (pos_[b].y - pos_[lowest_[c]].y > 0.3f * height_) legs.push_back(c);
        else if (pos_[highest_[c]].y - pos_[b].y > 0.15f * height_ &&
                 (up < 0 || pos_[highest_[c]].y > pos_[highest_[up]].y))
          up = c;
      }
      if (legs.size() >= 2) pelvis = b, leg_children = legs, spine_child = up;
    }
    if (pelvis < 0) return map;
    idx[kPelvis] = pelvis;

    // Legs: the two whose feet are farthest apart; hip, knee, ankle on the two
    // longest consecutive segments of the chain to the lowest point.
    int leg_a = leg_children[0], leg_b = leg_children[1];
    float widest = -1.0f;
    for (size_t i = 0; i < leg_children.size(); ++i)
      for (size_t k = i + 1; k < leg_children.size(); ++k) {
        glm::vec3 d = pos_[lowest_[leg_children[i]]] - pos_[lowest_[leg_children[k]]];
        float w = glm::length(glm::vec2(d.x, d.z));
        if (w > widest) widest = w, leg_a = leg_children[i], leg_b = leg_children[k];
      }
    struct Limb {
      int root = -1, mid = -1, end = -1, tip = -1, before = -1;
    };
    auto leg = [&](int child) {
      Limb l;
      std::vector<int> chain = path_down(child, lowest_[child]);
      int i = longest_pair(chain, 0.1f * height_);
      if (i < 0) return l;
      l.root = chain[i];
      l.mid = chain[i + 1];
      l.end = chain[i + 2];
      float best = 0.0f;
      for (int c : children_[l.end]) {
        glm::vec3 d = pos_[c] - pos_[l.end];
        float horizontal = glm::length(glm::vec2(d.x, d.z));
        if (horizontal > best) best = horizontal, l.tip = c;
      }
      return l;
    };
    Limb la = leg(leg_a), lb = leg(leg_b);
    if (la.root < 0 || lb.root < 0) return map;
    // Forward from the toes (else +Z); the person's left is up x forward.
    glm::vec3 forward(0.0f);
    for (const Limb& l : {la, lb})
      if (l.tip >= 0) forward += pos_[l.tip] - pos_[l.end];
    forward.y = 0.0f;
    forward = glm::length(forward) > 1e-6f ? glm::normalize(forward) : glm::vec3(0, 0, 1);
    left_ = glm::cross(glm::vec3(0, 1, 0), forward);
    if (glm::dot(pos_[la.root] - pos_[lb.root], left_) < 0.0f) std::swap(la, lb);
    idx[kLeftHip] = la.root, idx[kLeftKnee] = la.mid, idx[kLeftAnkle] = la.end, idx[kLeftFoot] = la.tip;
    idx[kRightHip] = lb.root, idx[kRightKnee] = lb.mid, idx[kRightAnkle] = lb.end, idx[kRightFoot] = lb.tip;

    if (spine_child >= 0) spine_and_arms(spine_child, idx);
    for (int j = 0; j < kNumJoints; ++j)
      if (idx[j] >= 0) map.bones[j] = rig_.bone_names[idx[j]];
    return map;
  }

 private:
  // Bones from `from` down to its descendant `to`.
  std::vector<int> path_down(int from, int to) const {
    std::vector<int> chain;
    for (int b = to; b >= 0; b = rig_.parents[b]) {
      chain.push_back(b);
      if (b == from) break;
    }
    std::reverse(chain.begin(), chain.end());
    return chain;
  }

  // Index i of the chain maximising |c[i+1]-c[i]| + |c[i+2]-c[i+1]| with both
  // segments longer than min_length; -1 if none. With prefer_later, the last
  // pair within 10% of the best wins: a collar as long as the forearm (CMU)
  // must not pass for the upper arm.
  int longest_pair(const std::vector<int>& c, float min_length, bool prefer_later = false) const {
    std::vector<float> sum(c.size(), -1.0f);
    float best_len = 0.0f;
    for (size_t i = 0; i + 2 < c.size(); ++i) {
      float a = glm::length(pos_[c[i + 1]] - pos_[c[i]]), b = glm::length(pos_[c[i + 2]] - pos_[c[i + 1]]);
      if (a > min_length && b > min_length) sum[i] = a + b, best_len = std::max(best_len, a + b);
    }
    int best = -1;
    for (size_t i = 0; i < c.size(); ++i) {
      if (sum[i] < 0.0f) continue;
      if (prefer_later ? sum[i] >= 0.9f * best_len : (best < 0 || sum[i] > sum[best])) best = static_cast<int>(i);
    }
    return best;
  }

  void spine_and_arms(int spine_child, std::array<int, kNumJoints>& idx) const {
    std::vector<int> spine = path_down(spine_child, highest_[spine_child]);
    // Arms: the subtrees off the spine reaching farthest to each side.
    int chest = -1;
    for (int side = 0; side < 2; ++side) {
      const float sign = side == 0 ? 1.0f : -1.0f;
      int best_branch = -1, best_tip = -1, at = -1;
      float best = 0.25f * height_;
      std::set<int> on_spine(spine.begin(), spine.end());
      for (int s : spine)
        for (int c : children_[s]) {
          if (on_spine.count(c)) continue;
          for (int d : subtree(c)) {
            float lateral = sign * glm::dot(pos_[d] - pos_[s], left_);
            if (lateral > best) best = lateral, best_branch = c, best_tip = d, at = s;
          }
        }
      if (best_branch < 0) continue;
      std::vector<int> arm = path_down(best_branch, best_tip);
      int i = longest_pair(arm, 0.08f * height_, true);
      if (i < 0) continue;
      idx[side == 0 ? kLeftShoulder : kRightShoulder] = arm[i];
      idx[side == 0 ? kLeftElbow : kRightElbow] = arm[i + 1];
      idx[side == 0 ? kLeftWrist : kRightWrist] = arm[i + 2];
      if (i >= 1) idx[side == 0 ? kLeftCollar : kRightCollar] = arm[i - 1];
      if (chest < 0 || std::find(spine.begin(), spine.end(), at) < std::find(spine.begin(), spine.end(), chest))
        chest = at;
    }
    auto chest_it = chest >= 0 ? std::find(spine.begin(), spine.end(), chest) : spine.end();
    if (chest_it == spine.end()) {
      // No arms: spine bones by order only.
      if (!spine.empty()) idx[kSpine1] = spine[0];
      return;
    }
    idx[kSpine3] = chest;
    std::vector<int> below(spine.begin(), chest_it), above(chest_it + 1, spine.end());
    if (!below.empty()) idx[kSpine1] = below.front();
    if (below.size() >= 2) idx[kSpine2] = below[std::max<size_t>(1, below.size() / 2)];
    if (!above.empty()) {
      idx[kNeck] = above.front();
      // Head: the first hub above the neck (face bones), else the last bone with children.
      int head = -1;
      for (size_t k = 1; k < above.size(); ++k) {
        if (children_[above[k]].size() >= 3) {
          head = above[k];
          break;
        }
        if (!children_[above[k]].empty()) head = above[k];
      }
      if (head < 0 && above.size() >= 2) head = above.back();
      idx[kHead] = head;
    }
  }

  std::vector<int> subtree(int b) const {
    std::vector<int> out = {b};
    for (size_t i = 0; i < out.size(); ++i)
      for (int c : children_[out[i]]) out.push_back(c);
    return out;
  }

  const Rig& rig_;
  int n_;
  std::vector<std::vector<int>> children_;
  std::vector<glm::vec3> pos_;
  std::vector<int> lowest_, highest_;
  float height_ = 0.0f;
  glm::vec3 left_{1, 0, 0};
};

}  // namespace

int BoneMap::mapped_count() const {
  int n = 0;
  for (const auto& b : bones) n += b.empty() ? 0 : 1;
  return n;
}

std::string canonical_bone_name(const std::string& name) {
  const size_t cut = name.find_last_of(":|");
  std::string s;
  for (char c : name.substr(cut == std::string::npos ? 0 : cut + 1))
    if (c != '.' && c != '_' && c != '-' && c != ' ') s += static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  for (const auto& [word, letter] : {std::pair<const char*, const char*>{"left", "l"}, {"right", "r"}})
    for (size_t p = s.find(word); p != std::string::npos; p = s.find(word, p)) s.replace(p, std::string(word).size(), letter);
  return s;
}

int find_bone(const Rig& rig, const std::string& name) {
  if (name.empty()) return -1;
  int b = rig.find(name);
  if (b >= 0) return b;
  const std::string want = canonical_bone_name(name);
  int found = -1;
  for (int k = 0; k < rig.bone_count(); ++k)
    if (canonical_bone_name(rig.bone_names[k]) == want) {
      if (found >= 0) return -1;  // ambiguous
      found = k;
    }
  return found;
}

const std::vector<std::string>& bone_map_preset_names() {
  static const std::vector<std::string> names = [] {
    std::vector<std::string> v;
    for (const auto& p : presets()) v.push_back(p.name);
    return v;
  }();
  return names;
}

BoneMap bone_map_preset(const std::string& name) {
  const Preset* p = find_preset(name);
  if (!p) throw InvalidArgument("unknown bone map preset '" + name + "' (known: " + known_presets() + ")");
  BoneMap map;
  const PresetVariant& v = p->variants.front();
  for (int j = 0; j < kNumJoints; ++j)
    if (!v.names[j].empty()) map.bones[j] = spelled(v, j, v.names[j].front());
  return map;
}

BoneMap match_bone_map_preset(const Rig& rig, const std::string& name) {
  const Preset* p = find_preset(name);
  if (!p) throw InvalidArgument("unknown bone map preset '" + name + "' (known: " + known_presets() + ")");
  auto index = canonical_index(rig);
  BoneMap best;
  for (const auto& v : p->variants) {
    BoneMap m = match_variant(rig, index, v);
    if (m.mapped_count() > best.mapped_count()) best = m;
  }
  return best;
}

BoneMap detect_bone_map(const Rig& rig, std::string* preset_name, const std::string& source) {
  validate_rig(rig, source);
  auto index = canonical_index(rig);
  BoneMap best;
  std::string best_name;
  for (const auto& p : presets())
    for (const auto& v : p.variants) {
      BoneMap m = match_variant(rig, index, v);
      if (missing_required(m).empty() && m.mapped_count() > best.mapped_count()) best = m, best_name = p.name;
    }
  if (best_name.empty()) {
    best = TopologyDetector(rig).detect();
    best_name = "topology";
  }
  const auto missing = missing_required(best);
  if (!missing.empty()) {
    std::string list;
    for (const auto& m : missing) list += (list.empty() ? "" : ", ") + m;
    throw DataError(source, "no recognisable hips and both legs: no bone found for " + list + " (tried the presets " +
                                known_presets() + " and the rest pose's topology)");
  }
  if (preset_name) *preset_name = best_name;
  return best;
}

BoneMap bone_map_from_json(const nlohmann::json& j, const std::string& source) {
  if (!j.is_object()) throw DataError(source, "a bone map must be a JSON object {\"pelvis\": \"Hips\", ...}");
  const auto& names = smpl_joint_names();
  BoneMap map;
  std::map<std::string, std::string> used;  // bone -> joint
  for (auto it = j.begin(); it != j.end(); ++it) {
    int joint = -1;
    for (int k = 0; k < kNumJoints && joint < 0; ++k)
      if (it.key() == names[k] || canonical_bone_name(it.key()) == canonical_bone_name(names[k])) joint = k;
    if (joint < 0) {
      std::string all;
      for (const auto& n : names) all += (all.empty() ? "" : ", ") + n;
      throw DataError(source, "unknown SMPL joint '" + it.key() + "' in the bone map (known: " + all + ")");
    }
    if (it.value().is_null()) continue;
    if (!it.value().is_string()) throw DataError(source, "joint '" + it.key() + "' must map to a bone name string");
    const std::string bone = it.value().get<std::string>();
    if (bone.empty()) continue;
    auto [where, fresh] = used.emplace(bone, names[joint]);
    if (!fresh) throw DataError(source, "bone '" + bone + "' is mapped to both " + where->second + " and " + names[joint]);
    map.bones[joint] = bone;
  }
  if (map.mapped_count() == 0) throw DataError(source, "the bone map maps no joint");
  return map;
}

BoneMap bone_map_from_json(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw DataError(path, "cannot open bone map file");
  const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  check_json_nesting(text, path);
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(text);
  } catch (const nlohmann::json::exception& e) {
    throw DataError(path, std::string("not valid JSON: ") + e.what());
  }
  return bone_map_from_json(j, path);
}

nlohmann::json bone_map_to_json(const BoneMap& map) {
  nlohmann::json j = nlohmann::json::object();
  for (int k = 0; k < kNumJoints; ++k)
    if (map.mapped(k)) j[smpl_joint_names()[k]] = map.bones[k];
  return j;
}

}  // namespace umf
