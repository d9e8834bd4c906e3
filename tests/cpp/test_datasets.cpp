// HumanML3D and InterHuman readers and writers against fixtures written by
// numpy (tests/fixtures/make_fixtures.py) in the real on-disk formats.
#include <cmath>
#include <filesystem>
#include <fstream>
#include <string>

#include <unistd.h>

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <glm/geometric.hpp>

#include "umf/core/datasets.h"
#include "umf/core/error.h"
#include "umf/core/features.h"
#include "umf/core/npy.h"

using namespace umf;
using ::testing::HasSubstr;
namespace fs = std::filesystem;

namespace {

const std::string kFixtures = UMF_FIXTURES_DIR;
const std::string kHuman = kFixtures + "/humanml3d";
const std::string kInter = kFixtures + "/interhuman";

const MotionClip& find(const std::vector<MotionClip>& clips, const std::string& id) {
  for (const auto& c : clips)
    if (c.id == id) return c;
  throw std::runtime_error("no clip " + id);
}

bool has(const std::vector<MotionClip>& clips, const std::string& id) {
  for (const auto& c : clips)
    if (c.id == id) return true;
  return false;
}

// Frames after resampling n frames from one rate to another, keeping the duration.
int resampled(int n, float from, float to) { return static_cast<int>(std::floor((n - 1) / from * to + 1e-6)) + 1; }

// The DataError message of loading a data set, or "" if it loaded.
std::string load_error(const std::string& root, LoadOptions options = {}) {
  try {
    load_dataset(root, options);
  } catch (const DataError& e) {
    return e.what();
  }
  return "";
}

fs::path temp_dir(const std::string& name) {
  fs::path p = fs::temp_directory_path() / ("umf_test_datasets_" + name + "_" + std::to_string(::getpid()));
  fs::remove_all(p);
  fs::create_directories(p);
  return p;
}

JointMotion walk_from_fixture(float fps) {
  FloatArray a = read_npy(kHuman + "/new_joints/000002.npy");
  JointMotion m;
  m.fps = fps;
  for (int64_t t = 0; t < a.rows(); ++t) {
    JointPositions p{};
    for (int j = 0; j < kNumJoints; ++j) p[j] = {a.row(t)[3 * j], a.row(t)[3 * j + 1], a.row(t)[3 * j + 2]};
    m.frames.push_back(p);
  }
  return m;
}

}  // namespace

TEST(Npy, AShapeClaimingMoreThanTheFileIsRefused) {
  const fs::path dir = temp_dir("npy");
  // A valid header whose shape claims about 1e18 frames over 8 bytes of data:
  // the element count must not wrap around past the size check.
  std::string header = "{'descr': '<f4', 'fortran_order': False, 'shape': (1000000000000000000, 22, 3), }";
  header.resize(118, ' ');
  header += '\n';
  std::string bytes = std::string("\x93NUMPY\x01\x00", 8) + std::string(1, static_cast<char>(header.size())) +
                      std::string(1, '\0') + header + std::string(8, '\0');
  const std::string path = (dir / "huge.npy").string();
  std::ofstream(path, std::ios::binary) << bytes;
  std::string e;
  try {
    read_npy(path);
  } catch (const DataError& error) {
    e = error.what();
  }
  EXPECT_NE(e.find("claims more elements than the file"), std::string::npos) << e;
}

TEST(Captions, ParsesTextTokensAndTimes) {
  auto caps = read_humanml3d_captions(kHuman + "/texts/000002.txt");
  ASSERT_EQ(caps.size(), 4u);
  EXPECT_EQ(caps[0].text, "a man walks slowly to the left.");
  EXPECT_EQ(caps[0].tokens.size(), 7u);
  EXPECT_EQ(caps[0].tokens[2], "walk/VERB");
  EXPECT_FLOAT_EQ(caps[0].start, 0.0f);
  EXPECT_FLOAT_EQ(caps[0].end, 0.0f);
  EXPECT_FLOAT_EQ(caps[1].start, 0.0f);
  EXPECT_FLOAT_EQ(caps[1].end, 0.75f);
  EXPECT_FLOAT_EQ(caps[2].start, 0.75f);
  EXPECT_FLOAT_EQ(caps[2].end, 1.5f);
}

TEST(Captions, NanTimesMeanWholeClipAsInHumanML3D) {
  auto caps = read_humanml3d_captions(kHuman + "/texts/000003.txt");
  ASSERT_EQ(caps.size(), 1u);
  EXPECT_EQ(caps[0].start, 0.0f);
  EXPECT_EQ(caps[0].end, 0.0f);
}

TEST(Captions, TaggerGivesLemmasAndCoarseTags) {
  auto t = tag_caption("A man walks forward, then waves his left hand and turns left.");
  std::vector<std::string> expected = {"a/DET",    "man/NOUN", "walk/VERB", "forward/ADV", "then/ADV",
                                       "wave/VERB", "his/DET", "left/ADJ",  "hand/NOUN",   "and/CCONJ",
                                       "turn/VERB", "left/ADV"};
  EXPECT_EQ(t, expected);
  auto u = tag_caption("Someone is running quickly and jumped over 2 boxes");
  std::vector<std::string> expected_u = {"someone/PRON", "be/AUX", "run/VERB", "quickly/ADV", "and/CCONJ",
                                         "jump/VERB",    "over/ADP", "2/NUM",   "box/NOUN"};
  EXPECT_EQ(u, expected_u);
}

TEST(HumanML3D, LoadsShapesAndSegments) {
  LoadOptions o;
  o.fps = 20.0f;
  auto clips = load_humanml3d(kHuman, o);
  // 000001, M000001, and 000002 as one whole clip plus two segments.
  ASSERT_EQ(clips.size(), 5u);
  const auto& a = find(clips, "000001");
  EXPECT_EQ(a.source, "humanml3d");
  ASSERT_EQ(a.people.size(), 1u);
  EXPECT_EQ(a.people[0].shape, (std::vector<int64_t>{23, 262}));  // 24 frames -> 23 rows with velocities
  EXPECT_EQ(a.captions.size(), 2u);
  EXPECT_FALSE(a.mirrored);
  EXPECT_TRUE(find(clips, "M000001").mirrored);

  const auto& whole = find(clips, "000002");
  EXPECT_EQ(whole.num_frames(), 29);
  EXPECT_EQ(whole.captions.size(), 1u);
  const auto& seg1 = find(clips, "000002@0.0-0.75");
  EXPECT_EQ(seg1.num_frames(), 14);  // frames [0, 15)
  ASSERT_EQ(seg1.captions.size(), 1u);
  EXPECT_EQ(seg1.captions[0].text, "the man starts walking.");
  const auto& seg2 = find(clips, "000002@0.75-1.5");
  EXPECT_EQ(seg2.num_frames(), 14);  // frames [15, 30)
  EXPECT_EQ(seg2.captions.size(), 2u);  // two captions share the segment

  // The segment's positions are the file's frames 15.. exactly.
  FloatArray raw = read_npy(kHuman + "/new_joints/000002.npy");
  JointMotion p = positions_from_features(seg2.people[0], 20.0f);
  for (int j = 0; j < kNumJoints; ++j)
    for (int k = 0; k < 3; ++k) EXPECT_FLOAT_EQ(p.frames[0][j][k], raw.row(15)[3 * j + k]);
}

TEST(HumanML3D, ResamplesTwentyToThirtyFps) {
  LoadOptions o;
  o.fps = 30.0f;
  auto clips = load_humanml3d(kHuman, o);
  const auto& a = find(clips, "000001");
  EXPECT_FLOAT_EQ(a.fps, 30.0f);
  EXPECT_EQ(a.num_frames(), resampled(24, 20, 30) - 1);
  EXPECT_EQ(a.num_frames(), 34);  // 23 intervals of 1/20 s = 1.15 s -> 35 frames at 30 fps
  // Frame 3 at 30 fps is t = 0.1 s, which is frame 2 at 20 fps.
  FloatArray raw = read_npy(kHuman + "/new_joints/000001.npy");
  JointMotion p = positions_from_features(a.people[0], 30.0f);
  for (int j = 0; j < kNumJoints; ++j)
    for (int k = 0; k < 3; ++k) EXPECT_NEAR(p.frames[3][j][k], raw.row(2)[3 * j + k], 1e-5);
  // Frame 1 (t = 1/30 s) lies two thirds of the way from frame 0 to frame 1:
  // rotations are interpolated, so it sits on the arc near the straight line
  // between the two source frames, with the source's bone lengths.
  for (int k = 0; k < 3; ++k)
    EXPECT_NEAR(p.frames[1][kLeftAnkle][k], raw.row(0)[3 * kLeftAnkle + k] / 3 + 2 * raw.row(1)[3 * kLeftAnkle + k] / 3,
                3e-3);
  auto bone = [](const float* row, int j) {
    int q = smpl_parents()[j];
    return std::sqrt(std::pow(row[3 * j] - row[3 * q], 2.0f) + std::pow(row[3 * j + 1] - row[3 * q + 1], 2.0f) +
                     std::pow(row[3 * j + 2] - row[3 * q + 2], 2.0f));
  };
  for (int j = 1; j < kNumJoints; ++j)
    EXPECT_NEAR(glm::length(p.frames[1][j] - p.frames[1][smpl_parents()[j]]), bone(raw.row(0), j), 1e-4);
}

TEST(HumanML3D, MirroredIdsFilteredOnRequest) {
  LoadOptions o;
  o.include_mirrored = false;
  auto clips = load_humanml3d(kHuman, o);
  EXPECT_FALSE(has(clips, "M000001"));
  EXPECT_TRUE(has(clips, "000001"));
  EXPECT_EQ(clips.size(), 4u);
}

TEST(HumanML3D, SplitsLimitsAndProgress) {
  LoadOptions o;
  o.split = "val";
  auto val = load_humanml3d(kHuman, o);
  ASSERT_EQ(val.size(), 1u);
  EXPECT_EQ(val[0].id, "000003");
  o.split = "all";
  int calls = 0, last_total = 0;
  o.progress = [&](int, int total) {
    ++calls;
    last_total = total;
  };
  EXPECT_EQ(load_humanml3d(kHuman, o).size(), 6u);
  EXPECT_EQ(last_total, 4);
  EXPECT_EQ(calls, 4);
  o.max_clips = 2;
  EXPECT_EQ(load_humanml3d(kHuman, o).size(), 2u);
  // min_seconds drops the 0.75 s segments, max_seconds cuts the rest.
  LoadOptions m;
  m.fps = 20.0f;
  m.min_seconds = 1.0f;
  m.max_seconds = 1.0f;
  auto cut = load_humanml3d(kHuman, m);
  EXPECT_FALSE(has(cut, "000002@0.0-0.75"));
  EXPECT_EQ(find(cut, "000002").num_frames(), 19);  // 20 frames = 1 s
}

TEST(InterHuman, LoadsPairsGroupsAndHonoursIgnoreList) {
  auto clips = load_interhuman(kInter);  // train: 1, 2, 3; 3 is ignored (and malformed)
  ASSERT_EQ(clips.size(), 2u);
  const auto& pair = find(clips, "1");
  EXPECT_EQ(pair.source, "interhuman");
  ASSERT_EQ(pair.people.size(), 2u);
  EXPECT_EQ(pair.people[0].shape, (std::vector<int64_t>{20, 262}));
  EXPECT_EQ(pair.people[1].shape, (std::vector<int64_t>{20, 262}));
  ASSERT_EQ(pair.captions.size(), 3u);  // blank line skipped
  EXPECT_EQ(pair.captions[0].text, "two people walk towards each other.");
  EXPECT_EQ(pair.captions[0].tokens[2], "walk/VERB");
  EXPECT_EQ(find(clips, "2").people.size(), 3u);
  // At the native 30 fps the file's rows are delivered unchanged.
  FloatArray raw = read_npy(kInter + "/motions_processed/person2/1.npy");
  EXPECT_EQ(pair.people[1].data, raw.data);
}

TEST(InterHuman, ResamplesThirtyToTwentyFps) {
  LoadOptions o;
  o.fps = 20.0f;
  auto clips = load_interhuman(kInter, o);
  const auto& pair = find(clips, "1");
  EXPECT_EQ(pair.num_frames(), resampled(20, 30, 20) - 1);
  EXPECT_EQ(pair.num_frames(), 12);
  FloatArray raw = read_npy(kInter + "/motions_processed/person1/1.npy");
  JointMotion p = positions_from_features(pair.people[0], 20.0f);
  // Frame 2 at 20 fps is t = 0.1 s = frame 3 at 30 fps.
  for (int k = 0; k < 3; ++k) EXPECT_NEAR(p.frames[2][kHead][k], raw.row(3)[3 * kHead + k], 1e-5);
  // Velocities are recomputed per 20 fps frame.
  const float* row = pair.people[0].row(4);
  for (int k = 0; k < 3; ++k)
    EXPECT_NEAR(row[kVelocitiesOffset + k], p.frames[5][0][k] - p.frames[4][0][k], 1e-5);
}

TEST(Datasets, DetectsLayout) {
  EXPECT_EQ(load_dataset(kHuman)[0].source, "humanml3d");
  EXPECT_EQ(load_dataset(kInter)[0].source, "interhuman");
  EXPECT_THAT(load_error(kFixtures), HasSubstr("not a data set folder"));
  EXPECT_THAT(load_error(kFixtures + "/nowhere"), HasSubstr("does not exist"));
}

TEST(Datasets, HumanML3DWriterRoundTrip) {
  fs::path root = temp_dir("h3d");
  JointMotion m = walk_from_fixture(20.0f);
  std::vector<Caption> caps = {{"a person walks to the left", {}, 0.0f, 0.0f},
                               {"then stops", {"then/ADV", "stop/VERB"}, 0.5f, 1.25f}};
  write_humanml3d_clip(root.string(), "c1", m, caps);
  write_split((root / "train.txt").string(), {"c1"});

  FloatArray vecs = read_npy((root / "new_joint_vecs/c1.npy").string());
  EXPECT_EQ(vecs.shape, (std::vector<int64_t>{m.num_frames() - 1, 263}));
  auto read_caps = read_humanml3d_captions((root / "texts/c1.txt").string());
  ASSERT_EQ(read_caps.size(), 2u);
  EXPECT_EQ(read_caps[0].text, caps[0].text);
  EXPECT_EQ(read_caps[0].tokens, tag_caption(caps[0].text));
  EXPECT_EQ(read_caps[1].tokens, caps[1].tokens);
  EXPECT_FLOAT_EQ(read_caps[1].start, 0.5f);
  EXPECT_FLOAT_EQ(read_caps[1].end, 1.25f);

  LoadOptions o;
  o.fps = 20.0f;
  auto clips = load_humanml3d(root.string(), o);
  const auto& c = find(clips, "c1");
  JointMotion back = positions_from_features(c.people[0], 20.0f);
  ASSERT_EQ(back.num_frames(), m.num_frames() - 1);
  for (int t = 0; t < back.num_frames(); ++t)
    for (int j = 0; j < kNumJoints; ++j) EXPECT_LT(glm::length(back.frames[t][j] - m.frames[t][j]), 1e-5f);
  EXPECT_EQ(find(clips, "c1@0.5-1.25").num_frames(), 14);  // frames [10, 25)
  fs::remove_all(root);
}

TEST(Datasets, InterHumanWriterRoundTrip) {
  fs::path root = temp_dir("ih");
  FloatArray p1 = read_npy(kInter + "/motions_processed/person1/1.npy");
  FloatArray p2 = read_npy(kInter + "/motions_processed/person2/1.npy");
  write_interhuman_scene(root.string(), "s1", {p1, p2, p1}, {"three walk", "they walk"});
  write_split((root / "split/train.txt").string(), {"s1"});
  auto clips = load_interhuman(root.string());
  ASSERT_EQ(clips.size(), 1u);
  ASSERT_EQ(clips[0].people.size(), 3u);
  EXPECT_EQ(clips[0].people[1].data, p2.data);
  ASSERT_EQ(clips[0].captions.size(), 2u);
  EXPECT_EQ(clips[0].captions[1].text, "they walk");
  EXPECT_THROW(write_interhuman_scene(root.string(), "s2", {p1, FloatArray{{5, 262}, std::vector<float>(5 * 262)}},
                                      {"x"}),
               InvalidArgument);
  fs::remove_all(root);
}

TEST(DatasetErrors, HumanML3DMalformedFilesNameFileAndProblem) {
  const std::string bad = kFixtures + "/humanml3d_bad/";
  struct Case {
    const char* dir;
    const char* file;
    const char* problem;
  };
  const Case cases[] = {
      {"truncated_npy", "new_joints/bad.npy", "truncated"},
      {"wrong_shape", "new_joints/bad.npy", "expected shape T x 22 x 3, found 12 x 21 x 3"},
      {"nan_values", "new_joints/bad.npy", "NaN or Inf (first at frame 5)"},
      {"bad_vecs", "new_joint_vecs/bad.npy", "found 11 x 262"},
      {"bad_caption", "texts/bad.txt", "line 2: expected 'caption#word/POS ...#start#end'"},
      {"bad_times", "texts/bad.txt", "line 1: start time 'zero' is not a number"},
      {"backwards_times", "texts/bad.txt", "end time 0.25 is not after start time 0.5"},
      {"empty_caption", "texts/bad.txt", "caption file is empty"},
      {"missing_caption", "texts/bad.txt", "caption file is missing"},
      {"missing_motion", "new_joints/bad.npy", "motion file is missing (the ID is listed in train.txt)"},
  };
  for (const auto& c : cases) {
    std::string msg = load_error(bad + c.dir);
    EXPECT_THAT(msg, HasSubstr(std::string(c.dir) + "/" + c.file)) << c.dir;
    EXPECT_THAT(msg, HasSubstr(c.problem)) << c.dir;
  }
}

TEST(DatasetErrors, InterHumanMalformedFilesNameFileAndProblem) {
  const std::string bad = kFixtures + "/interhuman_bad/";
  struct Case {
    const char* dir;
    const char* file;
    const char* problem;
  };
  const Case cases[] = {
      {"wrong_shape", "person2/bad.npy", "expected shape T x 262, found 10 x 261"},
      {"different_lengths", "person2/bad.npy", "has 8 frames but"},
      {"inf_values", "person2/bad.npy", "NaN or Inf (first at frame 3)"},
      {"missing_annots", "annots/bad.txt", "description file is missing"},
      {"empty_annots", "annots/bad.txt", "description file is empty"},
      {"missing_motion", "person1/bad.npy", "motion file is missing (the ID is listed in split/train.txt)"},
  };
  for (const auto& c : cases) {
    std::string msg = load_error(bad + c.dir);
    EXPECT_THAT(msg, HasSubstr(std::string(c.dir) + "/")) << c.dir;
    EXPECT_THAT(msg, HasSubstr(c.file)) << c.dir;
    EXPECT_THAT(msg, HasSubstr(c.problem)) << c.dir;
  }
  LoadOptions o;
  o.split = "val";
  EXPECT_THAT(load_error(bad + "wrong_shape", o), HasSubstr("split/val.txt: cannot open split file"));
}
