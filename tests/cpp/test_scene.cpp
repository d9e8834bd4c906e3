// The Scene JSON format: round trip, determinism, and the documented errors.
#include <cmath>
#include <filesystem>
#include <fstream>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <glm/gtx/quaternion.hpp>

#include "umf/error.h"
#include "umf/retarget/scene.h"

using namespace umf;

namespace {

Scene two_agent_scene(int frames) {
  Scene s;
  s.fps = 30.0f;
  s.prompt = "two people shake hands";
  s.seed = 42;
  s.model = "test";
  s.unknown_words = {"zorbing"};
  auto rest = smpl_reference_skeleton().rest_positions();
  for (int a = 0; a < 2; ++a) {
    AgentMotion agent;
    agent.joints.fps = 30.0f;
    for (int t = 0; t < frames; ++t) {
      auto p = rest;
      for (auto& q : p) q += glm::vec3(0.8f * a, 0.0f, 0.01f * t);
      agent.joints.frames.push_back(p);
      agent.contacts.push_back({1, 1, 0, t % 2 ? 1.0f : 0.0f});
      JointRotations r{};
      for (int j = 0; j < kNumJoints; ++j) r[j] = glm::angleAxis(0.01f * t + 0.1f * j, glm::vec3(0, 1, 0));
      agent.rotations.push_back(r);
    }
    s.agents.push_back(agent);
  }
  return s;
}

std::string temp_path(const std::string& name) {
  return (std::filesystem::temp_directory_path() / ("umf_test_scene_" + name)).string();
}

}  // namespace

TEST(SceneJson, RoundTripKeepsMotionAndProvenance) {
  Scene s = two_agent_scene(12);
  std::string path = temp_path("roundtrip.json");
  write_scene_json(path, s);
  Scene back = read_scene_json(path);
  ASSERT_EQ(back.agents.size(), 2u);
  EXPECT_EQ(back.num_frames(), 12);
  EXPECT_EQ(back.prompt, s.prompt);
  EXPECT_EQ(back.seed, 42u);
  EXPECT_EQ(back.unknown_words, s.unknown_words);
  for (int a = 0; a < 2; ++a)
    for (int t = 0; t < 12; ++t) {
      for (int j = 0; j < kNumJoints; ++j) {
        EXPECT_LT(glm::length(back.agents[a].joints.frames[t][j] - s.agents[a].joints.frames[t][j]), 1e-5f);
        EXPECT_GT(std::abs(glm::dot(back.agents[a].rotations[t][j], s.agents[a].rotations[t][j])), 1 - 1e-5f);
      }
      EXPECT_EQ(back.agents[a].contacts[t], s.agents[a].contacts[t]);
    }
  EXPECT_EQ(scene_to_json(s), scene_to_json(s)) << "same scene, same bytes";
  std::filesystem::remove(path);
}

TEST(SceneJson, BadScenesNameTheProblem) {
  auto expect_error = [](const std::string& text, const std::string& needle) {
    try {
      scene_from_json(text, "bad.json");
      ADD_FAILURE() << "no error for: " << needle;
    } catch (const DataError& e) {
      std::string what = e.what();
      EXPECT_NE(what.find("bad.json"), std::string::npos) << what;
      EXPECT_NE(what.find(needle), std::string::npos) << what;
    }
  };
  expect_error("{not json", "not valid JSON");
  expect_error("{\"format\": \"other\"}", "not a umf-scene file");
  std::string good = scene_to_json(two_agent_scene(3));
  std::string nan_scene = good;
  nan_scene.replace(nan_scene.find("\"positions\":[[[") + 15, 1, "NaN,");
  expect_error(nan_scene, "not valid JSON");
  // A number past double's range is the parser's out_of_range, not a parse
  // error; found by fuzz_scene_json.
  std::string huge = good;
  huge.replace(huge.find("\"positions\":[[[") + 15, 3, "1e999");
  expect_error(huge, "not valid JSON");
  expect_error(std::string(1000, '[') + std::string(1000, ']'), "nests deeper than 64");
  nlohmann::json slow = nlohmann::json::parse(good);
  slow["fps"] = 0.5;
  expect_error(slow.dump(), "fps must lie in 1-1000");
  nlohmann::json far = nlohmann::json::parse(good);
  far["agents"][0]["positions"][0][0][0] = 5000.0;
  expect_error(far.dump(), "more than 1 km from the origin");
  // The JSON library's own tags ("[json.exception.parse_error.101]") stay out of the message.
  try {
    scene_from_json("{not json", "bad.json");
  } catch (const DataError& e) {
    EXPECT_EQ(std::string(e.what()).find("json.exception"), std::string::npos) << e.what();
  }
  nlohmann::json numbers_for_agents = nlohmann::json::parse(good);
  numbers_for_agents["agents"] = {1, 2};
  expect_error(numbers_for_agents.dump(), "agent 1 is not an object");
  // The first agent's first contact row and first rotation, spoiled.
  std::string contacts = good;
  const size_t contact = contacts.find("\"foot_contacts\":[[") + 18;
  contacts.replace(contact, contacts.find(',', contact) - contact, "\"x\"");
  expect_error(contacts, "agent 1 has a foot_contacts row that is not 4 numbers");
  std::string rotation = good;
  const size_t six = rotation.find("\"rotations_6d\":[[[") + 18;
  rotation.replace(six, rotation.find(']', six) - six, "0,0,0,0,0,0");
  expect_error(rotation, "agent 1 frame 0 joint pelvis: degenerate 6D rotation");
  Scene s = two_agent_scene(3);
  s.agents[1].joints.frames.pop_back();
  EXPECT_THROW(scene_to_json(s), DataError);
  s = two_agent_scene(3);
  s.agents[0].joints.frames[1][5].y = std::nanf("");
  try {
    scene_to_json(s);
    FAIL();
  } catch (const DataError& e) {
    EXPECT_NE(std::string(e.what()).find("non-finite position at frame 1, joint right_knee"), std::string::npos);
  }
}

TEST(SceneJson, UnwritablePathLeavesNothing) {
  Scene s = two_agent_scene(2);
  EXPECT_THROW(write_scene_json("/nonexistent-folder/x.json", s), DataError);
  EXPECT_FALSE(std::filesystem::exists("/nonexistent-folder/x.json"));
  // A folder where the file should go is named as such (not by a stale errno).
  const auto folder = std::filesystem::path(temp_path("a_folder.json"));
  std::filesystem::create_directories(folder / "inside");
  try {
    write_scene_json(folder.string(), s);
    ADD_FAILURE() << "wrote over a folder";
  } catch (const DataError& e) {
    EXPECT_NE(std::string(e.what()).find("it is a folder"), std::string::npos) << e.what();
  }
  EXPECT_TRUE(std::filesystem::is_directory(folder / "inside"));
  std::vector<std::filesystem::path> left;
  for (const auto& entry : std::filesystem::directory_iterator(folder.parent_path()))
    if (entry.path().filename().string().rfind("umf_test_scene_a_folder.json.", 0) == 0) left.push_back(entry.path());
  EXPECT_TRUE(left.empty()) << "a temporary file was left: " << left.front();
  std::filesystem::remove_all(folder);
}
