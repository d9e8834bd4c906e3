// Training and generation end to end on a tiny model and a tiny synthetic
// corpus: exact resume, loss logs, the finished model file, the Generator's
// outputs, determinism and its documented errors.
#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <functional>
#include <map>
#include <numeric>
#include <random>
#include <sstream>

#include <limits>

#include <gtest/gtest.h>
#include <torch/torch.h>

#include "model_test_util.h"
#include "umf/core/choreography.h"
#include "umf/core/datasets.h"
#include "umf/core/error.h"
#include "umf/generator.h"
#include "umf/model/model_file.h"
#include "umf/model/motion_vae.h"
#include "umf/model/trainer.h"
#include "umf/model/vae_check.h"
#include "umf/retarget/kinematics.h"
#include "umf/retarget/skeleton.h"

using namespace umf;
namespace fs = std::filesystem;

namespace {

// A walking prompt on the tiny model with a small budget: 4 low- and 2
// full-resolution P-Flow steps, 3 S-Flow steps per further person.
GenerateParams short_walk(int agents, float seconds, uint64_t seed) {
  GenerateParams p = default_generate_params();
  p.prompt = "a person walks forward";
  p.agents = agents;
  p.seconds = seconds;
  p.seed = seed;
  p.pflow_low_steps = 4;
  p.pflow_high_steps = 2;
  p.sflow_steps = 3;
  return p;
}

struct TrainerTest : ::testing::Test {
  static fs::path root;
  static TrainSummary straight_summary;
  static void SetUpTestSuite() {
    torch::set_num_threads(1);
    root = fs::temp_directory_path() / ("umf_trainer_" + std::to_string(::getpid()));
    fs::create_directories(root);
    CorpusOptions c;
    c.out_dir = (root / "corpus").string();
    c.seed = 11;
    c.singles = 24;
    c.pairs = 12;
    c.groups = 0;
    c.train_groups = 3;  // S-Flow's group batches are in every run below
    c.threads = 1;
    synthesize_corpus(c);
    // Every test (ctest runs each in its own process) starts from one finished run.
    straight_summary = train_model(options("straight"));
  }
  static void TearDownTestSuite() {
    if (!std::getenv("UMF_KEEP_TEST_FILES")) fs::remove_all(root);
  }

  static TrainOptions options(const std::string& name) {
    TrainOptions o;
    o.data = {(root / "corpus").string()};
    o.work_dir = (root / name / "work").string();
    o.out = (root / name / "model.umf").string();
    o.config = test::tiny_config();
    o.vae_steps = o.pflow_steps = o.sflow_steps = 6;
    o.vae_batch = 4;
    o.flow_batch = 4;
    o.min_frames = 10;
    o.warmup_steps = 2;
    o.checkpoint_every = 2;
    o.threads = 1;
    o.wordnet_dir.clear();
    o.sflow_group_share = 0.5;  // 6 S-Flow steps see both pairs and groups
    return o;
  }
  static std::string model_path(const std::string& name) { return (root / name / "model.umf").string(); }
};
fs::path TrainerTest::root;
TrainSummary TrainerTest::straight_summary;

std::vector<std::string> lines_of(const fs::path& p) {
  std::ifstream in(p);
  std::vector<std::string> out;
  for (std::string l; std::getline(in, l);) out.push_back(l);
  return out;
}

}  // namespace

// Posterior collapse guard: after a short VAE run each clip's own latent must
// reconstruct it better than another clip's latent does. (With the
// geometric terms on from the first step the decoder learned one static mean
// pose and ignored z: both errors came out equal.)
TEST_F(TrainerTest, VaeLatentCarriesTheClip) {
  TrainOptions o = options("vae_only");
  o.stages = {"vae"};
  o.vae_steps = 300;
  o.vae_batch = 8;
  o.vae_lr = 1e-3;
  o.vae_geometric_warmup = {0.5, 0.8};  // a model this small needs longer to start reading z
  o.config.vae_hidden = 32;
  o.config.vae_ff = 64;
  o.config.fps = 20.0f;  // 4 s windows: the clips' first second is much alike (a guard pose)
  o.config.max_frames = 80;
  o.config.latent_dim = 8;
  const UmfConfig preset = UmfConfig::default_small();
  o.config.lambda_velocity = preset.lambda_velocity;
  o.config.lambda_foot = preset.lambda_foot;
  o.config.lambda_bone = preset.lambda_bone;
  o.warmup_steps = 10;
  train_model(o);
  LoadedModel m = load_model(o.out);
  m.model->eval();
  torch::NoGradGuard no_grad;
  LoadOptions load;
  load.split = "train";
  load.fps = m.metadata.config.fps;
  auto clips = load_dataset((root / "corpus" / "humanml3d").string(), load);
  FeatureNorm norm = FeatureNorm::from(m.metadata.stats, m.metadata.config.root_relative_positions);
  const int64_t T = 60;
  std::vector<torch::Tensor> xs;
  for (auto& c : clips)
    if (c.people[0].rows() >= T)
      xs.push_back(norm.normalize(torch::from_blob(c.people[0].data.data(), {T, 262}).clone()));
  ASSERT_GE(xs.size(), 8u);
  auto x = torch::stack(xs);                          // [N, T, 262]
  auto mu = m.model->vae->encode(x, {}).mu;           // [N, p, r]
  auto own = m.model->vae->decode(mu, T);
  auto swapped = m.model->vae->decode(mu.roll(1, 0), T);  // every clip decoded from its neighbour's latent
  double own_err = (own - x).abs().mean().item<double>();
  double swapped_err = (swapped - x).abs().mean().item<double>();
  std::printf("VAE reconstruction error: own latent %.3f, another clip's latent %.3f\n", own_err, swapped_err);
  // A decoder that ignores z gives a ratio of 1.00 (measured 0.999 before the
  // geometric warm-up). This tiny model reaches about 0.77 in 300 steps with
  // the preset's geometric weights, 0.87 with weight 1.
  EXPECT_LT(own_err, 0.85 * swapped_err);
}

TEST_F(TrainerTest, ResumeContinuesExactly) {
  ASSERT_TRUE(straight_summary.finished);

  // The same run, stopped in the middle of P-Flow and resumed.
  std::atomic<bool> stop{false};
  TrainOptions first = options("resumed");
  first.stop = &stop;
  first.progress = [&](const TrainProgress& p) {
    if (p.stage == "pflow" && p.step == 3) stop = true;
  };
  TrainSummary partial = train_model(first);
  EXPECT_FALSE(partial.finished);
  EXPECT_FALSE(fs::exists(model_path("resumed")));
  TrainOptions second = options("resumed");
  second.resume = true;
  ASSERT_TRUE(train_model(second).finished);

  auto a = load_model(model_path("straight")), b = load_model(model_path("resumed"));
  EXPECT_TRUE(a.metadata.trained);
  auto pa = a.model->named_parameters(), pb = b.model->named_parameters();
  ASSERT_EQ(pa.size(), pb.size());
  for (const auto& p : pa)
    EXPECT_TRUE(torch::equal(p.value(), *pb.find(p.key())))
        << p.key() << " differs by " << (p.value() - *pb.find(p.key())).abs().max().item<double>();

  // The loss log has every step once, in order, despite the interruption.
  auto log = lines_of(root / "resumed" / "work" / "loss_pflow.csv");
  ASSERT_EQ(log.size(), 7u);
  EXPECT_EQ(log[0].rfind("step,total,stage,group_rows,lr", 0), 0u) << log[0];
  for (int s = 0; s < 6; ++s) EXPECT_EQ(log[s + 1].substr(0, log[s + 1].find(',')), std::to_string(s));
  EXPECT_EQ(lines_of(root / "straight" / "work" / "loss_vae.csv").size(), 7u);
}

// One whole-number column of a loss log, by name (S-Flow's context_agents:
// earlier people per batch; the VAE's group_windows).
std::vector<int> int_column_of(const fs::path& log, const std::string& name) {
  auto lines = lines_of(log);
  std::vector<int> out;
  if (lines.empty()) return out;
  const std::string header = lines[0];
  if (header.find(name) == std::string::npos) return out;
  const auto column = std::count(header.begin(), header.begin() + static_cast<long>(header.find(name)), ',');
  for (size_t i = 1; i < lines.size(); ++i) {
    std::stringstream row(lines[i]);
    std::string cell;
    for (long k = 0; k <= column; ++k) std::getline(row, cell, ',');
    out.push_back(std::stoi(cell));
  }
  return out;
}

// A group batch's context size is that of a scene drawn at random: the scene
// of 3 gives 1 or 2 (its second and third person), the scene of 10 any of
// 1 .. 9 alike. Drawn uniformly, every size up to the largest scene's comes alike.
TEST(GroupContextSize, FollowsTheContextsGenerationGivesEachScene) {
  std::mt19937_64 rng(5);
  const int draws = 40000;
  std::map<int64_t, int> counts;
  for (int i = 0; i < draws; ++i) ++counts[draw_group_context_size({3, 10}, 1, 9, false, rng)];
  ASSERT_EQ(counts.size(), 9u);
  for (int64_t a = 1; a <= 2; ++a) EXPECT_NEAR(counts[a] / static_cast<double>(draws), 0.25 + 0.5 / 9, 0.01) << a;
  for (int64_t a = 3; a <= 9; ++a) EXPECT_NEAR(counts[a] / static_cast<double>(draws), 0.5 / 9, 0.01) << a;
  // Never more earlier people than the model holds.
  for (int i = 0; i < 200; ++i) EXPECT_LE(draw_group_context_size({10}, 1, 4, false, rng), 4);
  EXPECT_THROW(draw_group_context_size({}, 1, 9, false, rng), InvalidArgument);
  EXPECT_THROW(draw_group_context_size({2}, 1, 9, false, rng), InvalidArgument);

  // Uniform: each of 1 .. 9 alike, however few scenes of 10 there are.
  counts.clear();
  for (int i = 0; i < draws; ++i) ++counts[draw_group_context_size({3, 3, 3, 4, 10}, 1, 9, true, rng)];
  ASSERT_EQ(counts.size(), 9u);
  for (int64_t a = 1; a <= 9; ++a) EXPECT_NEAR(counts[a] / static_cast<double>(draws), 1.0 / 9, 0.01) << a;
  for (int i = 0; i < 200; ++i) EXPECT_LE(draw_group_context_size({3, 10}, 1, 4, true, rng), 4);
  EXPECT_THROW(draw_group_context_size({3, 2}, 1, 9, true, rng), InvalidArgument);
}

// With a least context of 2 a scene of 3 gives only its third person, and no
// group batch is a context of one; scenes too small for the least are skipped.
TEST(GroupContextSize, KeepsToTheLeastContext) {
  std::mt19937_64 rng(6);
  const int draws = 40000;
  std::map<int64_t, int> counts;
  for (int i = 0; i < draws; ++i) ++counts[draw_group_context_size({3, 10}, 2, 9, false, rng)];
  ASSERT_EQ(counts.size(), 8u);
  EXPECT_EQ(counts.count(1), 0u);
  EXPECT_NEAR(counts[2] / static_cast<double>(draws), 0.5 + 0.5 / 8, 0.01);
  for (int64_t a = 3; a <= 9; ++a) EXPECT_NEAR(counts[a] / static_cast<double>(draws), 0.5 / 8, 0.01) << a;
  counts.clear();
  for (int i = 0; i < draws; ++i) ++counts[draw_group_context_size({3, 3, 3, 4, 10}, 2, 9, true, rng)];
  ASSERT_EQ(counts.size(), 8u);
  for (int64_t a = 2; a <= 9; ++a) EXPECT_NEAR(counts[a] / static_cast<double>(draws), 1.0 / 8, 0.01) << a;
  counts.clear();
  for (int i = 0; i < draws; ++i) ++counts[draw_group_context_size({3, 4, 10}, 5, 9, false, rng)];
  ASSERT_EQ(counts.size(), 5u);
  for (int64_t a = 5; a <= 9; ++a) EXPECT_NEAR(counts[a] / static_cast<double>(draws), 1.0 / 5, 0.01) << a;
  EXPECT_THROW(draw_group_context_size({3, 10}, 0, 9, false, rng), InvalidArgument);
  EXPECT_THROW(draw_group_context_size({3, 10}, 10, 9, false, rng), InvalidArgument);
  EXPECT_THROW(draw_group_context_size({3, 4}, 4, 9, true, rng), InvalidArgument);
}

// Group scenes for S-Flow reach S-Flow alone. Trained with them or without, the VAE,
// the text encoder and P-Flow come out bit for bit the same; with them some
// S-Flow batches give the first people of one scene as the context, as
// generation does from the second person on.
TEST_F(TrainerTest, GroupScenesTrainSFlowOnSeveralEarlierPeopleAndNothingElse) {
  TrainOptions o = options("pairs-only");
  o.sflow_group_share = 0.0;
  ASSERT_TRUE(train_model(o).finished);
  auto with = load_model(model_path("straight")), without = load_model(model_path("pairs-only"));
  EXPECT_EQ(with.metadata.training.at("group_scenes").get<int>(), 3);
  EXPECT_EQ(without.metadata.training.at("group_scenes").get<int>(), 0);
  auto a = with.model->named_parameters(), b = without.model->named_parameters();
  bool sflow_differs = false;
  for (const auto& p : a) {
    const bool same = torch::equal(p.value(), *b.find(p.key()));
    if (p.key().rfind("sflow.", 0) == 0) sflow_differs = sflow_differs || !same;
    else EXPECT_TRUE(same) << p.key();
  }
  EXPECT_TRUE(sflow_differs);

  auto grouped = int_column_of(root / "straight" / "work" / "loss_sflow.csv", "context_agents");
  auto pairs = int_column_of(root / "pairs-only" / "work" / "loss_sflow.csv", "context_agents");
  ASSERT_EQ(grouped.size(), 6u);
  ASSERT_EQ(pairs.size(), 6u);
  EXPECT_TRUE(std::all_of(pairs.begin(), pairs.end(), [](int a) { return a == 1; }));
  EXPECT_TRUE(std::any_of(grouped.begin(), grouped.end(), [](int a) { return a >= 2; }));
  // A context never holds a whole scene: some person of it is the target.
  EXPECT_TRUE(std::all_of(grouped.begin(), grouped.end(), [](int a) { return a >= 1 && a <= 9; }));

  // Every batch from the groups: resumed in the middle it continues exactly.
  TrainOptions all = options("groups-all");
  all.stages = {"sflow"};
  all.init_from = model_path("straight");
  all.sflow_group_share = 1.0;
  ASSERT_TRUE(train_model(all).finished);
  std::atomic<bool> stop{false};
  TrainOptions first = all;
  first.work_dir = (root / "groups-resumed" / "work").string();
  first.out = model_path("groups-resumed");
  first.stop = &stop;
  first.progress = [&](const TrainProgress& p) {
    if (p.stage == "sflow" && p.step == 3) stop = true;
  };
  EXPECT_FALSE(train_model(first).finished);
  TrainOptions second = first;
  second.stop = nullptr;
  second.progress = {};
  second.resume = true;
  ASSERT_TRUE(train_model(second).finished);
  auto straight_groups = int_column_of(root / "groups-all" / "work" / "loss_sflow.csv", "context_agents");
  // Group batches take contexts of 1 (a group's second person) up to a scene's size - 1.
  EXPECT_TRUE(std::any_of(straight_groups.begin(), straight_groups.end(), [](int a) { return a >= 2; }));
  EXPECT_TRUE(std::all_of(straight_groups.begin(), straight_groups.end(), [](int a) { return a >= 1 && a <= 9; }));
  EXPECT_EQ(straight_groups, int_column_of(root / "groups-resumed" / "work" / "loss_sflow.csv", "context_agents"));
  auto x = load_model(model_path("groups-all")).model->named_parameters();
  auto y = load_model(model_path("groups-resumed")).model->named_parameters();
  for (const auto& p : x) EXPECT_TRUE(torch::equal(p.value(), *y.find(p.key()))) << p.key();

  // With a least context of 2, no group batch gives S-Flow one person alone.
  TrainOptions least = all;
  least.work_dir = (root / "groups-least2" / "work").string();
  least.out = model_path("groups-least2");
  least.sflow_group_min_context = 2;
  ASSERT_TRUE(train_model(least).finished);
  auto least_groups = int_column_of(root / "groups-least2" / "work" / "loss_sflow.csv", "context_agents");
  ASSERT_EQ(least_groups.size(), 6u);
  EXPECT_TRUE(std::all_of(least_groups.begin(), least_groups.end(), [](int a) { return a >= 2 && a <= 9; }));
  EXPECT_EQ(load_model(model_path("groups-least2")).metadata.training.at("sflow").at("group_min_context").get<int>(),
            2);

  // With the group token marking whole scenes, a group's second person is no
  // longer a pair's: asked for three people, the second differs from the
  // second of two (same seed), where without it the two are the same but for rounding.
  TrainOptions by_scene = all;
  by_scene.work_dir = (root / "groups-by-scene" / "work").string();
  by_scene.out = model_path("groups-by-scene");
  by_scene.config.sflow_group_token = by_scene.config.sflow_group_token_scene = true;
  ASSERT_TRUE(train_model(by_scene).finished);
  auto second_person = [](const std::string& model, int agents) {
    GenerateParams p = short_walk(agents, 1.0f, 3);
    p.keep_apart = false;
    p.solve_skeleton = false;
    return Generator::load(model)->generate(p).agents[1].joints.frames;
  };
  auto largest_change = [&](const std::string& model) {
    auto three = second_person(model, 3), two = second_person(model, 2);
    float most = 0.0f;
    for (size_t t = 0; t < two.size(); ++t)
      for (size_t j = 0; j < two[t].size(); ++j) most = std::max(most, glm::length(three[t][j] - two[t][j]));
    return most;
  };
  const float plain = largest_change(model_path("groups-all")), scene = largest_change(model_path("groups-by-scene"));
  // Without the flag only the rounding of a larger decode batch differs (3.6e-7 m measured); with it, 1.2e-4 m.
  EXPECT_LT(plain, 1e-5f);
  EXPECT_GT(scene, 1e-5f);
  EXPECT_GT(scene, 10.0f * plain);
}

// With a VAE group share, windows come from the people of the group scenes
// too (pairs alone never place anyone as far out as a group does); the loss
// log counts them per batch, and without a share there are none.
TEST_F(TrainerTest, VaeGroupShareTakesWindowsFromGroupPeople) {
  TrainOptions o = options("vae-groups");
  o.stages = {"vae"};
  o.vae_group_share = 1.0;
  ASSERT_TRUE(train_model(o).finished);
  auto from_groups = int_column_of(root / "vae-groups" / "work" / "loss_vae.csv", "group_windows");
  auto from_straight = int_column_of(root / "straight" / "work" / "loss_vae.csv", "group_windows");
  ASSERT_EQ(from_groups.size(), 6u);
  ASSERT_EQ(from_straight.size(), 6u);
  EXPECT_TRUE(std::all_of(from_groups.begin(), from_groups.end(), [&](int n) { return n == o.vae_batch; }));
  EXPECT_TRUE(std::all_of(from_straight.begin(), from_straight.end(), [](int n) { return n == 0; }));
  auto grouped = load_model(model_path("vae-groups")), straight = load_model(model_path("straight"));
  EXPECT_EQ(grouped.metadata.training.at("vae").at("group_share").get<double>(), 1.0);
  auto a = grouped.model->vae->named_parameters(), b = straight.model->vae->named_parameters();
  EXPECT_TRUE(std::any_of(a.begin(), a.end(), [&](const auto& p) { return !torch::equal(p.value(), *b.find(p.key())); }));

  // Half the windows: some batches mix both.
  o = options("vae-groups-half");
  o.stages = {"vae"};
  o.vae_group_share = 0.5;
  o.vae_steps = 12;
  ASSERT_TRUE(train_model(o).finished);
  auto half = int_column_of(root / "vae-groups-half" / "work" / "loss_vae.csv", "group_windows");
  const int total = std::accumulate(half.begin(), half.end(), 0);
  EXPECT_GT(total, 0);
  EXPECT_LT(total, 12 * o.vae_batch);

  // A share without group scenes is an error, before any training.
  TrainOptions none = options("vae-groups-none");
  none.data = {(root / "corpus" / "interhuman").string()};
  none.stages = {"vae"};
  none.vae_group_share = 0.5;
  EXPECT_THROW(train_model(none), InvalidArgument);
  EXPECT_FALSE(fs::exists(none.out));
}

// P-Flow with a group share: every row of a share-1 run is a group scene's
// first person, the model records the share, and the text encoder, trained
// afresh, reads a vocabulary that knows the group captions' words. With
// groups for S-Flow alone it is built from singles and pairs; a warm start
// keeps the source's vocabulary, as its text encoder was trained with it.
TEST_F(TrainerTest, PflowGroupShareTrainsOnGroupCaptions) {
  LoadOptions load;
  load.fps = test::tiny_config().fps;
  std::vector<std::string> group_words;
  for (const auto& scene : load_dataset((root / "corpus" / "groups").string(), load))
    for (const auto& cap : scene.captions)
      for (const auto& w : Vocabulary::split(cap.text)) group_words.push_back(w);
  ASSERT_FALSE(group_words.empty());
  auto unknown_group_words = [&](const Vocabulary& v) {
    std::string all;
    for (const auto& w : group_words) all += w + " ";
    return v.encode(all, 10000).unknown_words;
  };

  // The tiny preset's 64 words hold the most frequent only.
  const int vocab_size = 512;
  TrainOptions o = options("pflow-groups");
  o.init_from = model_path("straight");
  o.stages = {"pflow"};
  o.config.vocab_size = vocab_size;
  o.pflow_group_share = 1.0;
  ASSERT_TRUE(train_model(o).finished);
  auto rows = int_column_of(root / "pflow-groups" / "work" / "loss_pflow.csv", "group_rows");
  ASSERT_EQ(rows.size(), 6u);
  EXPECT_TRUE(std::all_of(rows.begin(), rows.end(), [&](int n) { return n == o.flow_batch; }));
  auto straight_rows = int_column_of(root / "straight" / "work" / "loss_pflow.csv", "group_rows");
  EXPECT_TRUE(std::all_of(straight_rows.begin(), straight_rows.end(), [](int n) { return n == 0; }));
  auto grouped = load_model(model_path("pflow-groups"));
  EXPECT_EQ(grouped.metadata.training.at("pflow").at("group_share").get<double>(), 1.0);
  EXPECT_TRUE(unknown_group_words(grouped.metadata.vocabulary).empty());

  // P-Flow on singles and pairs, S-Flow on groups too: only P-Flow trains the
  // text encoder, so the group words stay out.
  TrainOptions plain = options("pflow-plain");
  plain.init_from = model_path("straight");
  plain.stages = {"pflow", "sflow"};
  plain.config.vocab_size = vocab_size;
  ASSERT_TRUE(train_model(plain).finished);
  const Vocabulary plain_vocab = load_model(model_path("pflow-plain")).metadata.vocabulary;
  EXPECT_FALSE(unknown_group_words(plain_vocab).empty());

  // A warm start keeps the source's vocabulary whatever it reads.
  TrainOptions warm = options("pflow-warm");
  warm.init_from = model_path("pflow-plain");
  warm.warm_start = true;
  warm.stages = {"pflow"};
  warm.config.vocab_size = vocab_size;
  warm.pflow_group_share = 0.5;
  ASSERT_TRUE(train_model(warm).finished);
  EXPECT_EQ(load_model(model_path("pflow-warm")).metadata.vocabulary.to_json(), plain_vocab.to_json());

  // A share without group scenes is an error, before any training.
  TrainOptions none = options("pflow-groups-none");
  none.data = {(root / "corpus" / "interhuman").string()};
  none.init_from = model_path("straight");
  none.stages = {"pflow"};
  none.pflow_group_share = 0.5;
  EXPECT_THROW(train_model(none), InvalidArgument);
  EXPECT_FALSE(fs::exists(none.out));
}

// The total loss of every step in a loss log.
std::vector<double> total_losses_of(const fs::path& log) {
  auto lines = lines_of(log);
  std::vector<double> out;
  for (size_t i = 1; i < lines.size(); ++i) {
    std::stringstream row(lines[i]);
    std::string step, total;
    std::getline(row, step, ',');
    std::getline(row, total, ',');
    out.push_back(std::stod(total));
  }
  return out;
}

// With precision bf16 each step's forward pass runs under bf16 autocast. The
// run follows the fp32 run's losses to within bf16's rounding, keeps its
// weights in fp32, records its precision, and a resumed run keeps that
// precision (whatever the resuming options say) and continues exactly.
TEST_F(TrainerTest, Bf16PrecisionFollowsFp32AndResumesExactly) {
  TrainOptions o = options("bf16");
  o.precision = "bf16";
  ASSERT_TRUE(train_model(o).finished);
  auto fp32 = load_model(model_path("straight")), bf16 = load_model(model_path("bf16"));
  EXPECT_EQ(fp32.metadata.training.at("precision"), "fp32");
  EXPECT_EQ(bf16.metadata.training.at("precision"), "bf16");
  for (const std::string stage : {"vae", "pflow", "sflow"}) {
    auto a = total_losses_of(root / "straight" / "work" / ("loss_" + stage + ".csv"));
    auto b = total_losses_of(root / "bf16" / "work" / ("loss_" + stage + ".csv"));
    ASSERT_EQ(a.size(), 6u);
    ASSERT_EQ(b.size(), 6u);
    for (size_t s = 0; s < a.size(); ++s) EXPECT_NEAR(b[s], a[s], 0.02 * std::abs(a[s]) + 1e-4) << stage << " step " << s;
    EXPECT_NE(a, b) << stage << ": the bf16 run rounded nothing";
  }
  bool any_differs = false;
  auto pa = fp32.model->named_parameters(), pb = bf16.model->named_parameters();
  for (const auto& p : pb) {
    EXPECT_EQ(p.value().scalar_type(), torch::kFloat) << p.key();
    any_differs = any_differs || !torch::equal(p.value(), *pa.find(p.key()));
  }
  EXPECT_TRUE(any_differs);

  std::atomic<bool> stop{false};
  TrainOptions first = options("bf16-resumed");
  first.precision = "bf16";
  first.stop = &stop;
  first.progress = [&](const TrainProgress& p) {
    if (p.stage == "vae" && p.step == 3) stop = true;
  };
  EXPECT_FALSE(train_model(first).finished);
  TrainOptions second = options("bf16-resumed");  // precision fp32 here: the run's own bf16 is kept
  second.resume = true;
  ASSERT_TRUE(train_model(second).finished);
  auto resumed = load_model(model_path("bf16-resumed"));
  EXPECT_EQ(resumed.metadata.training.at("precision"), "bf16");
  auto pr = resumed.model->named_parameters();
  for (const auto& p : pb) EXPECT_TRUE(torch::equal(p.value(), *pr.find(p.key()))) << p.key();
}

TEST_F(TrainerTest, BadOptionsAreRefusedWithoutLosingWork) {
  TrainOptions o = options("straight");  // its work folder holds a checkpoint
  ASSERT_TRUE(fs::exists(fs::path(o.work_dir) / "checkpoint.pt"));
  auto before = fs::last_write_time(fs::path(o.work_dir) / "checkpoint.pt");
  EXPECT_THROW(train_model(o), InvalidArgument);
  EXPECT_EQ(fs::last_write_time(fs::path(o.work_dir) / "checkpoint.pt"), before);
  TrainOptions bad = options("bad");
  bad.data = {(root / "nowhere").string()};
  EXPECT_THROW(train_model(bad), DataError);
  EXPECT_FALSE(fs::exists(bad.out));
  EXPECT_FALSE(fs::exists(bad.work_dir));  // nothing written, not even an empty work folder
  const std::vector<std::pair<std::string, std::function<void(TrainOptions&)>>> refused = {
      {"unknown stage", [](TrainOptions& b) { b.stages = {"vae", "diffusion"}; }},
      {"resume without a checkpoint", [](TrainOptions& b) { b.resume = true; }},
      {"S-Flow group share 1.5", [](TrainOptions& b) { b.sflow_group_share = 1.5; }},
      {"VAE group share -0.1", [](TrainOptions& b) { b.vae_group_share = -0.1; }},
      {"P-Flow group share 2", [](TrainOptions& b) { b.pflow_group_share = 2.0; }},
      {"uniform context share -1", [](TrainOptions& b) { b.sflow_uniform_context = -1.0; }},
      {"least group context 0", [](TrainOptions& b) { b.sflow_group_min_context = 0; }},
      {"least group context beyond the scenes", [](TrainOptions& b) { b.sflow_group_min_context = 99; }},
      {"precision fp16", [](TrainOptions& b) { b.precision = "fp16"; }},
  };
  for (const auto& [what, spoil] : refused) {
    bad = options("bad");
    spoil(bad);
    EXPECT_THROW(train_model(bad), InvalidArgument) << what;
    EXPECT_FALSE(fs::exists(bad.out)) << what;
    EXPECT_FALSE(fs::exists(bad.work_dir)) << what;
  }
}

TEST_F(TrainerTest, GeneratorRunsAlgorithmOneForAnyNumberOfAgents) {
  auto g = Generator::load(model_path("straight"));
  ModelInfo info = g->info();
  EXPECT_EQ(info.fps, 30.0f);
  EXPECT_NEAR(info.max_seconds, 40.0f / 30.0f, 1e-5f);

  GenerateParams p = short_walk(3, 1.0f, 5);
  std::vector<float> fractions;
  p.progress = [&](float f, const std::string&) { fractions.push_back(f); };
  Scene s = g->generate(p);
  ASSERT_EQ(s.agents.size(), 3u);
  EXPECT_EQ(s.num_frames(), 30);
  EXPECT_EQ(s.agents[2].contacts.size(), 30u);
  EXPECT_EQ(s.agents[1].rotations.size(), 30u);
  EXPECT_NO_THROW(validate_scene(s, "generated"));
  // One P-Flow pass (4 + 2), two S-Flow passes (3 each), one decode, then done.
  EXPECT_EQ(fractions.size(), 6u + 6u + 1u + 1u);
  EXPECT_TRUE(std::is_sorted(fractions.begin(), fractions.end()));
  EXPECT_FLOAT_EQ(fractions.back(), 1.0f);

  p.progress = nullptr;
  Scene again = g->generate(p);
  for (int a = 0; a < 3; ++a)
    for (int t = 0; t < 30; ++t) ASSERT_EQ(again.agents[a].joints.frames[t], s.agents[a].joints.frames[t]);
  p.seed = 6;
  Scene other = g->generate(p);
  EXPECT_NE(other.agents[0].joints.frames[10], s.agents[0].joints.frames[10]);

  // S-Flow's guidance acts on the further people only: the first person,
  // P-Flow's, is the same to the bit (the separation, which shifts whole
  // people, is off so that it cannot pass the change on).
  p.seed = 5;
  p.keep_apart = false;
  Scene apart_base = g->generate(p);
  // So does holding the guidance difference over the end of S-Flow's path
  // (its three steps start at 0, 1/3 and 2/3: the default 0.7 guides them all).
  const float default_guided_until = p.sflow_guided_until;
  p.sflow_guided_until = 0.5f;
  Scene held_end = g->generate(p);
  p.sflow_guided_until = default_guided_until;
  for (int t = 0; t < 30; ++t)
    ASSERT_EQ(held_end.agents[0].joints.frames[t], apart_base.agents[0].joints.frames[t]);
  EXPECT_NE(held_end.agents[1].joints.frames[10], apart_base.agents[1].joints.frames[10]);
  p.sflow_guidance = 1.0f;
  Scene unguided = g->generate(p);
  for (int t = 0; t < 30; ++t) ASSERT_EQ(unguided.agents[0].joints.frames[t], apart_base.agents[0].joints.frames[t]);
  EXPECT_NE(unguided.agents[1].joints.frames[10], apart_base.agents[1].joints.frames[10]);
  // An unguided first person is the same whether or not S-Flow is guided
  // (the guided batch then also carries the empty prompt: rounding only).
  p.guidance = 1.0f;
  Scene none = g->generate(p);
  p.sflow_guidance = 3.0f;
  Scene second_guided = g->generate(p);
  for (int t = 0; t < 30; ++t)
    for (int j = 0; j < kNumJoints; ++j)
      ASSERT_LT(glm::length(second_guided.agents[0].joints.frames[t][j] - none.agents[0].joints.frames[t][j]), 1e-4f);
  EXPECT_NE(second_guided.agents[1].joints.frames[10], none.agents[1].joints.frames[10]);
  p = short_walk(3, 1.0f, 5);

  p.prompt = "a person zorbles";
  EXPECT_EQ(g->generate(p).unknown_words, std::vector<std::string>{"zorbles"});
  EXPECT_EQ(g->unknown_words("a person zorbles"), std::vector<std::string>{"zorbles"});
}

// The joints `generate` returns are a solve onto one skeleton per person:
// each bone keeps the median length the decoder gave it in every frame, the
// joints are the forward kinematics of the returned rotations, and the
// pelvis follows the decoder's over the ground (it is only raised, out of the
// floor). This tiny model's bodies are too malformed for the limbs or the
// planted feet to be judged against the decoder's joints; test_solve checks
// the solve and the foot lock on real motion.
TEST_F(TrainerTest, GeneratorSolvesEveryPersonOntoABoneLengthTrueSkeleton) {
  auto g = Generator::load(model_path("straight"));
  GenerateParams p = short_walk(2, 1.3f, 12);
  p.keep_apart = false;
  Scene solved = g->generate(p);
  p.solve_skeleton = false;
  Scene raw = g->generate(p);
  ASSERT_EQ(solved.agents.size(), 2u);

  auto bone_length = [](const JointPositions& f, int j) { return glm::length(f[j] - f[smpl_parents()[j]]); };
  for (size_t a = 0; a < 2; ++a) {
    const AgentMotion& s = solved.agents[a];
    const AgentMotion& r = raw.agents[a];
    const int T = s.joints.num_frames();
    ASSERT_EQ(T, r.joints.num_frames());
    const Skeleton skeleton = estimate_skeleton(r.joints);  // median bone lengths of the decoder's joints
    double raw_drift = 0.0, solved_drift = 0.0, fk_error = 0.0, pelvis = 0.0, lowered = 0.0;
    for (int t = 0; t < T; ++t) {
      for (int j = 1; j < kNumJoints; ++j) {
        const double median = glm::length(skeleton.offsets[j]);
        raw_drift = std::max(raw_drift, std::abs(bone_length(r.joints.frames[t], j) - median));
        solved_drift = std::max(solved_drift, std::abs(bone_length(s.joints.frames[t], j) - median));
      }
      const JointPositions fk = forward_kinematics(skeleton, s.joints.frames[t][0], s.rotations[t]);
      for (int j = 0; j < kNumJoints; ++j) fk_error = std::max(fk_error, double(glm::length(fk[j] - s.joints.frames[t][j])));
      const glm::vec3 d = s.joints.frames[t][0] - r.joints.frames[t][0];
      pelvis += std::hypot(d.x, d.z) / T;
      lowered = std::max(lowered, double(-d.y));
    }
    std::printf("agent %zu: bone length off the median %.4f -> %.6f m, pelvis %.4f m over the ground, lowered by at most "
                "%.4f m\n", a, raw_drift, solved_drift, pelvis, lowered);
    EXPECT_GT(raw_drift, 1e-3) << "the decoder's bones should stretch, or this test shows nothing";
    EXPECT_LT(solved_drift, 1e-4) << a;
    EXPECT_LT(fk_error, 1e-4) << a;
    EXPECT_LT(pelvis, 0.02) << a;  // the solve's light smoothing only
    EXPECT_LT(lowered, 0.02) << a;
  }
}

TEST_F(TrainerTest, GeneratorBatchKeepsEachSceneAndABatchOfOneIsGenerate) {
  auto g = Generator::load(model_path("straight"));
  GenerateParams p = short_walk(2, 1.0f, 9);
  Scene alone = g->generate(p);
  Scene batched = g->generate_batch({p}).front();
  for (int a = 0; a < 2; ++a)
    for (int t = 0; t < alone.num_frames(); ++t)
      ASSERT_EQ(batched.agents[a].joints.frames[t], alone.agents[a].joints.frames[t]);

  std::vector<GenerateParams> batch(3, p);
  batch[1].prompt = "two people shake hands";
  batch[1].seconds = 1.1f;
  batch[2].seconds = 1.3f;
  auto scenes = g->generate_batch(batch);
  ASSERT_EQ(scenes.size(), 3u);
  EXPECT_EQ(scenes[0].num_frames(), 30);
  EXPECT_EQ(scenes[1].num_frames(), 33);
  EXPECT_EQ(scenes[2].num_frames(), 39);
  EXPECT_EQ(scenes[1].prompt, "two people shake hands");
  for (const auto& s : scenes) {
    EXPECT_EQ(s.agents.size(), 2u);
    EXPECT_NO_THROW(validate_scene(s, "batched"));
  }
  // Scenes of one batch get different noise.
  std::vector<GenerateParams> twins(2, p);
  auto two = g->generate_batch(twins);
  EXPECT_NE(two[0].agents[0].joints.frames[10], two[1].agents[0].joints.frames[10]);
  EXPECT_TRUE(g->generate_batch({}).empty());
  batch[2].agents = 3;
  EXPECT_THROW(g->generate_batch(batch), InvalidArgument);
  batch[2].agents = 2;
  batch[2].sflow_guided_until = 1.0f;
  EXPECT_THROW(g->generate_batch(batch), InvalidArgument);
  batch[2].sflow_guided_until = batch[0].sflow_guided_until;
  batch[2].seconds = 50.0f;
  EXPECT_THROW(g->generate_batch(batch), InvalidArgument);
}

// --init-from: the stages not listed come from the given model unchanged,
// the listed ones train; sizes that do not fit are a clear error.
TEST_F(TrainerTest, InitFromTakesTheUnlistedStagesFromAModel) {
  TrainOptions o = options("init_from");
  o.init_from = model_path("straight");
  o.stages = {"sflow"};
  o.config.sflow_use_adapter = false;
  TrainSummary s = train_model(o);
  ASSERT_TRUE(s.finished);
  LoadedModel base = load_model(model_path("straight"));
  LoadedModel m = load_model(o.out);
  EXPECT_TRUE(m.metadata.trained);
  EXPECT_FALSE(m.metadata.config.sflow_use_adapter);
  EXPECT_EQ(m.metadata.vocabulary.size(), base.metadata.vocabulary.size());
  EXPECT_EQ(m.metadata.stats.mean, base.metadata.stats.mean);
  auto same = [](torch::nn::Module& a, torch::nn::Module& b) {
    auto pb = b.named_parameters();
    for (auto& p : a.named_parameters())
      if (!torch::equal(p.value(), pb[p.key()])) return false;
    return true;
  };
  EXPECT_TRUE(same(*m.model->vae, *base.model->vae));
  EXPECT_TRUE(same(*m.model->text, *base.model->text));
  EXPECT_TRUE(same(*m.model->pflow, *base.model->pflow));
  EXPECT_FALSE(same(*m.model->sflow->denoiser, *base.model->sflow->denoiser));
  EXPECT_EQ(m.metadata.training["init_from"], model_path("straight"));

  TrainOptions bad = options("init_bad");
  bad.init_from = model_path("straight");
  bad.stages = {"pflow", "sflow"};
  bad.config.vae_hidden = 24;  // the VAE is not trained here, so its sizes must fit
  try {
    train_model(bad);
    ADD_FAILURE() << "no error";
  } catch (const InvalidArgument& e) {
    EXPECT_NE(std::string(e.what()).find("VAE does not fit"), std::string::npos) << e.what();
  }
  bad = options("init_order");
  bad.init_from = model_path("straight");
  bad.stages = {"vae", "sflow"};  // P-Flow's text encoder would sit on the old VAE's latents
  EXPECT_THROW(train_model(bad), InvalidArgument);
  EXPECT_FALSE(fs::exists(bad.work_dir));
  // A retrained P-Flow: the source's S-Flow read the old text encoder, so it is left out.
  TrainOptions pflow_only = options("init_pflow_only");
  pflow_only.init_from = model_path("straight");
  pflow_only.stages = {"pflow"};
  ASSERT_TRUE(train_model(pflow_only).finished);
  LoadedModel without_sflow = load_model(pflow_only.out);
  EXPECT_EQ(without_sflow.metadata.training["completed"], (std::vector<std::string>{"vae", "pflow"}));
  EXPECT_TRUE(same(*without_sflow.model->vae, *base.model->vae));
  bad = options("init_missing");
  bad.init_from = (root / "absent.umf").string();
  EXPECT_THROW(train_model(bad), DataError);
}

// --warm-start: a listed stage begins at the given model's weights (a fresh
// optimizer moves them by about the learning rate per step).
TEST_F(TrainerTest, WarmStartTrainsAStageOnFromTheModelsWeights) {
  auto largest_difference = [](torch::nn::Module& a, torch::nn::Module& b) {
    auto pb = b.named_parameters();
    double worst = 0.0;
    for (auto& p : a.named_parameters())
      worst = std::max(worst, (p.value() - pb[p.key()]).abs().max().item<double>());
    return worst;
  };
  TrainOptions vae_stage = options("vae_stage");
  vae_stage.stages = {"vae"};
  ASSERT_TRUE(train_model(vae_stage).finished);
  LoadedModel base = load_model(vae_stage.out);
  auto vae_only = [&](const std::string& name, bool warm) {
    TrainOptions o = options(name);
    o.init_from = vae_stage.out;
    o.warm_start = warm;
    o.seed = 7;  // another initialisation than the base model's
    o.stages = {"vae"};
    o.vae_steps = 2;
    o.vae_lr = 1e-9;
    EXPECT_TRUE(train_model(o).finished);
    return load_model(o.out);
  };
  LoadedModel warm = vae_only("warm", true);
  LoadedModel cold = vae_only("cold", false);
  EXPECT_LT(largest_difference(*warm.model->vae, *base.model->vae), 1e-6);
  EXPECT_GT(largest_difference(*cold.model->vae, *base.model->vae), 1e-2);
  EXPECT_EQ(warm.metadata.training["completed"], std::vector<std::string>{"vae"});
  EXPECT_EQ(warm.metadata.training["warm_start"], true);

  // Stopped early and resumed with --resume alone, a warm-started run goes on
  // exactly as it would have (the geometric terms at full weight from step 0).
  auto further = [&](const std::string& name) {
    TrainOptions o = options(name);
    o.init_from = vae_stage.out;
    o.warm_start = true;
    o.stages = {"vae"};
    return o;
  };
  ASSERT_TRUE(train_model(further("further")).finished);
  std::atomic<bool> stop{false};
  TrainOptions first = further("further_resumed");
  first.stop = &stop;
  first.progress = [&](const TrainProgress& p) {
    if (p.step == 1) stop = true;
  };
  EXPECT_FALSE(train_model(first).finished);
  TrainOptions second = options("further_resumed");
  second.stages = {"vae"};
  second.resume = true;
  ASSERT_TRUE(train_model(second).finished);
  LoadedModel straight = load_model(model_path("further")), resumed = load_model(model_path("further_resumed"));
  EXPECT_EQ(largest_difference(*straight.model->vae, *resumed.model->vae), 0.0);

  TrainOptions bad = options("warm_alone");
  bad.warm_start = true;  // nothing to start from
  EXPECT_THROW(train_model(bad), InvalidArgument);
  bad = options("warm_missing");
  bad.init_from = model_path("warm");
  bad.warm_start = true;
  bad.stages = {"pflow", "sflow"};  // that model has no flows to start from
  try {
    train_model(bad);
    ADD_FAILURE() << "no error";
  } catch (const InvalidArgument& e) {
    EXPECT_NE(std::string(e.what()).find("no trained pflow"), std::string::npos) << e.what();
  }
  EXPECT_FALSE(fs::exists(bad.work_dir));
}

TEST_F(TrainerTest, VaeCheckCountsTheGesturesJumpsWalksAndHandContactsOfRealClips) {
  const UmfConfig config = load_model(model_path("straight")).metadata.config;
  int all_hands = 0, all_jumps = 0, all_walks = 0, all_contacts = 0;
  for (const char* data_set : {"humanml3d", "interhuman"}) {
    VaeCheckOptions o;
    o.data = (root / "corpus" / data_set).string();
    o.split = "all";
    o.max_clips = 1000;
    VaeCheckReport r = check_vae(model_path("straight"), o);

    // The same criteria, counted here on the clips' own joint positions.
    LoadOptions load;
    load.split = "all";
    load.fps = config.fps;
    load.min_seconds = 1.0f;
    load.max_seconds = static_cast<float>(config.max_frames) / config.fps;
    auto clips = load_dataset(o.data, load);
    int hands = 0, jumps = 0, walks = 0, pairs = 0, contacts = 0;
    double ankle_lift_sum = 0.0, closest_sum = 0.0, closest_pelvises_sum = 0.0;
    for (const auto& c : clips) {
      const FloatArray& f = c.people[0];
      const int64_t T = std::min<int64_t>(f.rows(), config.max_frames);
      // One coordinate of one joint at frame t of a person's features.
      auto at = [&](const FloatArray& g, int64_t t, int joint, int axis) {
        return g.data[t * g.row_size() + kPositionsOffset + 3 * joint + axis];
      };
      auto height = [&](int64_t t, int joint) { return at(f, t, joint, 1); };
      int left = 0, right = 0;
      float highest = height(0, 0);
      std::vector<float> start;
      for (int64_t t = 0; t < T; ++t) {
        left += height(t, kLeftWrist) > height(t, kLeftShoulder);
        right += height(t, kRightWrist) > height(t, kRightShoulder);
        highest = std::max(highest, height(t, 0));
        if (t < 5) start.push_back(height(t, 0));
      }
      std::sort(start.begin(), start.end());
      hands += std::max(left, right) > 0.15 * T;
      jumps += highest - start[(start.size() - 1) / 2] > 0.10f;  // torch's median: the lower middle value
      if (std::hypot(at(f, T - 1, 0, 0) - at(f, 0, 0, 0), at(f, T - 1, 0, 2) - at(f, 0, 0, 2)) > 1.0) {
        ++walks;
        for (int ankle : {kLeftAnkle, kRightAnkle}) {
          float low = 1e9f, high = -1e9f;
          for (int64_t t = 0; t < T; ++t) {
            low = std::min(low, height(t, ankle));
            high = std::max(high, height(t, ankle));
          }
          ankle_lift_sum += 0.5 * (high - low);
        }
      }
      if (c.people.size() >= 2) {
        ++pairs;
        const FloatArray& g = c.people[1];
        float closest = 1e9f;
        for (int64_t t = 0; t < T; ++t) {
          float squared = 0.0f;
          for (int axis = 0; axis < 3; ++axis) squared += std::pow(at(f, t, kRightWrist, axis) - at(g, t, kRightWrist, axis), 2.0f);
          closest = std::min(closest, std::sqrt(squared));
        }
        if (closest < 0.15f) {
          ++contacts;
          closest_sum += closest;
          float pelvises = 1e9f;
          for (int64_t t = 0; t < T; ++t) {
            float squared = 0.0f;
            for (int axis = 0; axis < 3; ++axis) squared += std::pow(at(f, t, 0, axis) - at(g, t, 0, axis), 2.0f);
            pelvises = std::min(pelvises, std::sqrt(squared));
          }
          closest_pelvises_sum += pelvises;
        }
      }
    }
    EXPECT_EQ(r.clips, static_cast<int>(clips.size())) << data_set;
    EXPECT_EQ(r.walking_clips, walks) << data_set;
    EXPECT_EQ(r.pair_clips, pairs) << data_set;
    EXPECT_EQ(r.hand_contact_clips, contacts) << data_set;
    EXPECT_LE(r.hand_contact_kept, r.hand_contact_clips);
    if (walks > 0) {
      EXPECT_NEAR(r.ankle_lift_real_m, ankle_lift_sum / walks, 1e-5) << data_set;
      EXPECT_GE(r.foot_contact_real, 0.0);
      EXPECT_LE(r.foot_contact_real, 1.0);
    }
    if (contacts > 0) {
      EXPECT_NEAR(r.hand_contact_real_m, closest_sum / contacts, 1e-5) << data_set;
      EXPECT_NEAR(r.hand_contact_pelvises_real_m, closest_pelvises_sum / contacts, 1e-5) << data_set;
      EXPECT_GT(r.hand_contact_pelvises_decoded_m, 0.0);
      // Each decoded wrist is off by its pelvis's error plus its reach's, so the
      // decoded closest approach is at most the real one plus both people's errors.
      EXPECT_GT(r.hand_contact_wrist_pose_error_m, 0.0);
      EXPECT_GT(r.hand_contact_pelvis_error_m, 0.0);
      EXPECT_LE(r.hand_contact_decoded_m,
                r.hand_contact_real_m + 2.0 * (r.hand_contact_wrist_pose_error_m + r.hand_contact_pelvis_error_m) + 1e-5);
    }
    all_walks += walks;
    all_contacts += contacts;
    EXPECT_EQ(r.raised_hand_clips, hands) << data_set;
    EXPECT_EQ(r.pelvis_rise_clips, jumps) << data_set;
    EXPECT_GE(r.raised_hand_kept, 0);
    EXPECT_LE(r.raised_hand_kept, r.raised_hand_clips);
    EXPECT_GE(r.pelvis_rise_kept, 0);
    EXPECT_LE(r.pelvis_rise_kept, r.pelvis_rise_clips);
    all_hands += hands;
    all_jumps += jumps;
  }
  // This tiny corpus has raised hands (5 clips) and walks (2) but no jump
  // above 10 cm, so only hands and walks are checked for being found at all.
  std::printf("raised hands in %d clips, jumps in %d, walks in %d, right-hand contacts in %d\n", all_hands, all_jumps,
              all_walks, all_contacts);
  EXPECT_GT(all_hands, 0) << "the corpus should hold raised hands to count";
  EXPECT_GT(all_walks, 0) << "the corpus should hold walks to count";
}

// bf16 matrix products change the motion by rounding only: the same seed
// still gives the same motion, the decoder's joints close to fp32's; a batch
// needs one precision. (The joints are compared before the solve and the
// separation: on this tiny model's wild skeletons their decisions amplify
// millimetres into decimetres.)
TEST_F(TrainerTest, GeneratorInBf16IsDeterministicAndFollowsFp32) {
  auto g = Generator::load(model_path("straight"));
  GenerateParams p = short_walk(2, 1.0f, 5);
  p.solve_skeleton = false;
  p.keep_apart = false;
  Scene fp32 = g->generate(p);
  p.bf16 = true;
  Scene bf16 = g->generate(p), again = g->generate(p);
  double sum = 0.0, fp32_spread = 0.0;
  int64_t n = 0;
  bool rounded = false;
  for (int a = 0; a < 2; ++a)
    for (int t = 0; t < fp32.num_frames(); ++t)
      for (int j = 0; j < kNumJoints; ++j) {
        const glm::vec3 x = fp32.agents[a].joints.frames[t][j], y = bf16.agents[a].joints.frames[t][j];
        ASSERT_EQ(again.agents[a].joints.frames[t][j], y);
        rounded = rounded || x != y;
        sum += glm::length(x - y);
        fp32_spread += glm::length(x - fp32.agents[a].joints.frames[t][0]);  // the joints' distance from the pelvis
        ++n;
      }
  EXPECT_TRUE(rounded);
  std::printf("bf16 against fp32: mean joint difference %.4f m; mean joint distance from the pelvis %.4f m\n", sum / n,
              fp32_spread / n);
  EXPECT_LT(sum / n, 0.01 * fp32_spread / n);  // measured 0.2%
  std::vector<GenerateParams> mixed(2, p);
  mixed[1].bf16 = false;
  EXPECT_THROW(g->generate_batch(mixed), InvalidArgument);
}

// Generation runs its fp32 products on weights packed once (oneDNN); with
// packed_weights false it runs libtorch's linear. The motion is the same up
// to rounding, and each path gives the same bytes for the same seed.
TEST_F(TrainerTest, GeneratorOnPackedWeightsFollowsLibtorchsLinear) {
  auto g = Generator::load(model_path("straight"));
  GenerateParams p = short_walk(3, 1.0f, 5);
  p.solve_skeleton = false;
  p.keep_apart = false;
  Scene packed = g->generate(p), packed_again = g->generate(p);
  p.packed_weights = false;
  Scene plain = g->generate(p), plain_again = g->generate(p);
  double largest = 0.0;
  for (int a = 0; a < 3; ++a)
    for (int t = 0; t < packed.num_frames(); ++t)
      for (int j = 0; j < kNumJoints; ++j) {
        ASSERT_EQ(packed_again.agents[a].joints.frames[t][j], packed.agents[a].joints.frames[t][j]);
        ASSERT_EQ(plain_again.agents[a].joints.frames[t][j], plain.agents[a].joints.frames[t][j]);
        largest = std::max(largest, double(glm::length(packed.agents[a].joints.frames[t][j] -
                                                       plain.agents[a].joints.frames[t][j])));
      }
  std::printf("packed weights against libtorch's linear: largest joint difference %.2e m\n", largest);
  EXPECT_LT(largest, 1e-4);
  std::vector<GenerateParams> mixed(2, p);
  mixed[1].packed_weights = true;
  EXPECT_THROW(g->generate_batch(mixed), InvalidArgument);
}

// The same on the embedded default model, for the demo's three people with
// the solve and the separation on: what `umf generate` writes.
TEST(DefaultModel, PackedWeightsGiveTheDemoTheSameMotion) {
  torch::set_num_threads(2);
  auto g = Generator::load(default_model_path());
  GenerateParams p = default_generate_params();
  p.prompt = "two people shake hands, then a third walks up and waves";
  p.agents = 3;
  Scene packed = g->generate(p);
  p.packed_weights = false;
  Scene plain = g->generate(p);
  double largest = 0.0;
  for (int a = 0; a < 3; ++a)
    for (int t = 0; t < packed.num_frames(); ++t)
      for (int j = 0; j < kNumJoints; ++j)
        largest = std::max(largest, double(glm::length(packed.agents[a].joints.frames[t][j] -
                                                       plain.agents[a].joints.frames[t][j])));
  std::printf("default model, demo: largest joint difference %.2e m\n", largest);
  EXPECT_LT(largest, 1e-3);
}

TEST_F(TrainerTest, GeneratorRejectsBadInputAndCancels) {
  auto g = Generator::load(model_path("straight"));
  GenerateParams p = default_generate_params();
  p.prompt = "walk";
  p.seconds = 1.0f;
  auto message = [&](GenerateParams q) -> std::string {
    try {
      g->generate(q);
    } catch (const InvalidArgument& e) {
      return e.what();
    }
    return "no error";
  };
  GenerateParams q = p;
  q.prompt = "  ";
  EXPECT_NE(message(q).find("prompt is empty"), std::string::npos);
  q = p;
  q.agents = 0;
  EXPECT_NE(message(q).find("agents must be between 1 and 16"), std::string::npos);
  q = p;
  q.seconds = 5.0f;
  EXPECT_NE(message(q).find("seconds must be between"), std::string::npos);
  EXPECT_NE(message(q).find("got 5"), std::string::npos) << "the value as typed, not 5.000000";
  q = p;
  q.sflow_steps = 0;
  EXPECT_NE(message(q).find("S-Flow steps must lie in 1-10000, got 0"), std::string::npos);
  q = p;
  q.pflow_low_steps = 999999999;  // would run for hours
  EXPECT_NE(message(q).find("P-Flow steps must be LOW in 0-10000"), std::string::npos);
  q = p;
  q.pflow_high_steps = 0;
  EXPECT_NE(message(q).find("P-Flow steps must be"), std::string::npos);
  q = p;
  q.sflow_guidance = -1.0f;
  EXPECT_NE(message(q).find("S-Flow guidance must lie in 0-100, got -1"), std::string::npos);
  for (float until : {0.0f, 1.5f, std::numeric_limits<float>::quiet_NaN()}) {
    q = p;
    q.sflow_guided_until = until;
    EXPECT_NE(message(q).find("S-Flow's guided part of the path must be in (0, 1], got "), std::string::npos) << until;
  }
  q = p;
  q.guidance = std::numeric_limits<float>::infinity();
  EXPECT_NE(message(q).find("guidance must lie in 0-100, got inf"), std::string::npos);
  q = p;
  q.guidance = 1e30f;
  EXPECT_NE(message(q).find("guidance must lie in 0-100, got 1e+30"), std::string::npos);

  std::atomic<bool> cancel{true};
  p.cancel = &cancel;
  EXPECT_THROW(g->generate(p), Cancelled);
  EXPECT_THROW(Generator::load((root / "absent.umf").string()), DataError);
}
