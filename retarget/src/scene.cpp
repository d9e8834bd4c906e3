#include "umf/retarget/scene.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>

#include <glm/geometric.hpp>
#include <glm/vec3.hpp>
#include <nlohmann/json.hpp>

#include "umf/atomic_file.h"
#include "umf/error.h"
#include "umf/json_limits.h"

namespace umf {
namespace {

using nlohmann::json;

bool finite(const glm::vec3& v) { return std::isfinite(v.x) && std::isfinite(v.y) && std::isfinite(v.z); }

// Rounds to 6 significant digits so files stay compact and stable.
double tidy(float v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.6g", static_cast<double>(v));
  return std::strtod(buf, nullptr);
}

}  // namespace

namespace {
constexpr float kMaxSceneExtentM = 1000.0f;
}  // namespace

void validate_scene(const Scene& scene, const std::string& where) {
  if (!(scene.fps >= 1.0f && scene.fps <= 1000.0f)) throw DataError(where, "fps must lie in 1-1000");
  if (scene.agents.empty()) throw DataError(where, "scene has no agents");
  const int T = scene.agents[0].joints.num_frames();
  if (T < 1) throw DataError(where, "agent 1 has no frames");
  for (size_t a = 0; a < scene.agents.size(); ++a) {
    const auto& agent = scene.agents[a];
    std::string who = "agent " + std::to_string(a + 1);
    if (agent.joints.num_frames() != T)
      throw DataError(where, who + " has " + std::to_string(agent.joints.num_frames()) + " frames, agent 1 has " +
                                 std::to_string(T));
    for (int t = 0; t < T; ++t)
      for (int j = 0; j < kNumJoints; ++j) {
        const glm::vec3& p = agent.joints.frames[t][j];
        if (!finite(p))
          throw DataError(where, who + " has a non-finite position at frame " + std::to_string(t) + ", joint " +
                                     smpl_joint_names()[j]);
        if (std::max({std::fabs(p.x), std::fabs(p.y), std::fabs(p.z)}) > kMaxSceneExtentM)
          throw DataError(where, who + " is more than 1 km from the origin at frame " + std::to_string(t));
      }
    if (!agent.contacts.empty() && static_cast<int>(agent.contacts.size()) != T)
      throw DataError(where, who + " has " + std::to_string(agent.contacts.size()) + " contact rows for " +
                                 std::to_string(T) + " frames");
    if (!agent.rotations.empty() && static_cast<int>(agent.rotations.size()) != T)
      throw DataError(where, who + " has " + std::to_string(agent.rotations.size()) + " rotation rows for " +
                                 std::to_string(T) + " frames");
  }
}

std::string scene_to_json(const Scene& scene) {
  validate_scene(scene, "scene");
  json j;
  j["format"] = "umf-scene";
  j["version"] = 1;
  j["fps"] = scene.fps;
  j["joint_names"] = smpl_joint_names();
  j["parents"] = smpl_parents();
  j["up"] = "Y";
  j["units"] = "m";
  j["prompt"] = scene.prompt;
  j["seed"] = scene.seed;
  j["model"] = scene.model;
  j["unknown_words"] = scene.unknown_words;
  json agents = json::array();
  for (size_t a = 0; a < scene.agents.size(); ++a) {
    const auto& agent = scene.agents[a];
    json ja;
    ja["name"] = agent.name.empty() ? "agent_" + std::to_string(a + 1) : agent.name;
    json positions = json::array();
    for (const auto& frame : agent.joints.frames) {
      json f = json::array();
      for (const auto& p : frame) f.push_back({tidy(p.x), tidy(p.y), tidy(p.z)});
      positions.push_back(std::move(f));
    }
    ja["positions"] = std::move(positions);
    if (!agent.contacts.empty()) {
      json c = json::array();
      for (const auto& row : agent.contacts) c.push_back({row[0], row[1], row[2], row[3]});
      ja["foot_contacts"] = std::move(c);
    }
    if (!agent.rotations.empty()) {
      json r = json::array();
      for (const auto& frame : agent.rotations) {
        json f = json::array();
        for (const auto& q : frame) {
          auto six = rotation_to_6d(q);
          json s = json::array();
          for (float v : six) s.push_back(tidy(v));
          f.push_back(std::move(s));
        }
        r.push_back(std::move(f));
      }
      ja["rotations_6d"] = std::move(r);
    }
    agents.push_back(std::move(ja));
  }
  j["agents"] = std::move(agents);
  return j.dump() + "\n";
}

namespace {

// The JSON library's message without its "[json.exception.type_error.302] " tag.
std::string without_tag(const json::exception& e) {
  const std::string what = e.what();
  const auto end = what.find("] ");
  return what.rfind("[json.exception.", 0) == 0 && end != std::string::npos ? what.substr(end + 2) : what;
}

// Every value of a JSON array row is a number.
bool all_numbers(const json& row) {
  return std::all_of(row.begin(), row.end(), [](const json& v) { return v.is_number(); });
}

}  // namespace

Scene scene_from_json(const std::string& text, const std::string& where) {
  check_json_nesting(text, where);
  json j;
  try {
    j = json::parse(text);
  } catch (const json::exception& e) {  // parse_error, and out_of_range for a number such as 1e999
    throw DataError(where, "not valid JSON: " + without_tag(e));
  }
  Scene s;
  try {
    if (!j.is_object() || j.value("format", "") != "umf-scene") throw DataError(where, "not a umf-scene file");
    if (j.value("version", 0) != 1) throw DataError(where, "unsupported umf-scene version");
    if (!j.contains("fps") || !j["fps"].is_number()) throw DataError(where, "missing or non-numeric fps");
    s.fps = j["fps"].get<float>();
    if (j.contains("joint_names") && j["joint_names"].get<std::vector<std::string>>() !=
                                         std::vector<std::string>(smpl_joint_names().begin(), smpl_joint_names().end()))
      throw DataError(where, "joint_names are not the SMPL-22 joints in SMPL order");
    s.prompt = j.value("prompt", "");
    s.seed = j.value("seed", uint64_t{0});
    s.model = j.value("model", "");
    if (j.contains("unknown_words")) s.unknown_words = j["unknown_words"].get<std::vector<std::string>>();
    if (!j.contains("agents") || !j["agents"].is_array()) throw DataError(where, "missing agents list");
    for (size_t a = 0; a < j["agents"].size(); ++a) {
      const json& ja = j["agents"][a];
      std::string who = "agent " + std::to_string(a + 1);
      if (!ja.is_object()) throw DataError(where, who + " is not an object");
      AgentMotion agent;
      agent.name = ja.value("name", "agent_" + std::to_string(a + 1));
      agent.joints.fps = s.fps;
      if (!ja.contains("positions") || !ja["positions"].is_array()) throw DataError(where, who + " has no positions");
      for (size_t t = 0; t < ja["positions"].size(); ++t) {
        const json& f = ja["positions"][t];
        if (!f.is_array() || f.size() != kNumJoints)
          throw DataError(where, who + " frame " + std::to_string(t) + " does not have 22 joints");
        JointPositions p{};
        for (int k = 0; k < kNumJoints; ++k) {
          const json& v = f[k];
          if (!v.is_array() || v.size() != 3 || !v[0].is_number() || !v[1].is_number() || !v[2].is_number())
            throw DataError(where, who + " frame " + std::to_string(t) + " joint " + smpl_joint_names()[k] +
                                       " is not 3 numbers (NaN is not valid JSON)");
          p[k] = {v[0].get<float>(), v[1].get<float>(), v[2].get<float>()};
        }
        agent.joints.frames.push_back(p);
      }
      if (ja.contains("foot_contacts"))
        for (const auto& row : ja["foot_contacts"]) {
          if (!row.is_array() || row.size() != 4 || !all_numbers(row))
            throw DataError(where, who + " has a foot_contacts row that is not 4 numbers");
          agent.contacts.push_back({row[0].get<float>(), row[1].get<float>(), row[2].get<float>(), row[3].get<float>()});
        }
      if (ja.contains("rotations_6d"))
        for (const auto& f : ja["rotations_6d"]) {
          if (!f.is_array() || f.size() != kNumJoints) throw DataError(where, who + " has a rotations_6d frame without 22 joints");
          JointRotations r{};
          for (int k = 0; k < kNumJoints; ++k) {
            if (!f[k].is_array() || f[k].size() != 6 || !all_numbers(f[k]))
              throw DataError(where, who + " has a 6D rotation that is not 6 numbers");
            float six[6];
            for (int c = 0; c < 6; ++c) six[c] = f[k][c].get<float>();
            // The two columns must span a plane: zeros (or parallel columns) give no rotation.
            const glm::vec3 first(six[0], six[1], six[2]), second(six[3], six[4], six[5]);
            if (!(glm::length(glm::cross(first, second)) > 1e-6f * glm::length(first) * glm::length(second)))
              throw DataError(where, who + " frame " + std::to_string(agent.rotations.size()) + " joint " +
                                         smpl_joint_names()[k] + ": degenerate 6D rotation");
            r[k] = rotation_from_6d(six);
          }
          agent.rotations.push_back(r);
        }
      s.agents.push_back(std::move(agent));
    }
  } catch (const json::exception& e) {
    throw DataError(where, "malformed scene: " + without_tag(e));
  }
  validate_scene(s, where);
  return s;
}

void write_scene_json(const std::string& path, const Scene& scene) { write_file_atomic(path, scene_to_json(scene)); }

Scene read_scene_json(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw DataError(path, "cannot open scene file");
  std::stringstream buf;
  buf << in.rdbuf();
  return scene_from_json(buf.str(), path);
}

}  // namespace umf
