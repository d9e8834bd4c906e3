// The evaluation: the metrics' mathematics, the evaluator's canonical motion
// input, training and file round trip, and the whole protocol on a tiny model.
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <random>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <torch/torch.h>

#include "../../core/src/eval/evaluator_net.h"
#include "model_test_util.h"
#include "umf/core/choreography.h"
#include "umf/core/datasets.h"
#include "umf/core/error.h"
#include "umf/core/features.h"
#include "umf/core/motion_ops.h"
#include "umf/eval/evaluation.h"
#include "umf/eval/evaluator.h"
#include "umf/eval/metrics.h"
#include "umf/eval/pair_spacing.h"
#include "umf/model/trainer.h"

using namespace umf;
namespace fs = std::filesystem;

namespace {

// n rows of dim-wide Gaussian samples with per-dimension mean and sd.
Embeddings gaussian(int n, const std::vector<double>& mean, const std::vector<double>& sd, uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> normal;
  Embeddings e;
  e.rows = n;
  e.dim = static_cast<int>(mean.size());
  for (int i = 0; i < n; ++i)
    for (int d = 0; d < e.dim; ++d) e.data.push_back(static_cast<float>(mean[d] + sd[d] * normal(rng)));
  return e;
}

Embeddings unit_rows(int n, int dim, uint64_t seed) {
  Embeddings e = gaussian(n, std::vector<double>(dim, 0.0), std::vector<double>(dim, 1.0), seed);
  for (int i = 0; i < n; ++i) {
    double s = 0.0;
    for (int d = 0; d < dim; ++d) s += e.data[i * dim + d] * e.data[i * dim + d];
    for (int d = 0; d < dim; ++d) e.data[i * dim + d] = static_cast<float>(e.data[i * dim + d] / std::sqrt(s));
  }
  return e;
}

}  // namespace

TEST(Metrics, FrechetDistanceOfGaussiansMatchesTheClosedForm) {
  // Diagonal covariances: FID = |mu1 - mu2|^2 + sum (sd1 - sd2)^2.
  std::vector<double> mu1 = {0, 0, 0, 0}, mu2 = {1, 0, -0.5, 0}, sd1 = {1, 1, 1, 1}, sd2 = {2, 1, 0.5, 1};
  const double expected = 1.0 + 0.25 + (1.0 + 0.25);
  double fid = frechet_distance(gaussian(40000, mu1, sd1, 1), gaussian(40000, mu2, sd2, 2));
  EXPECT_NEAR(fid, expected, 0.05 * expected);
  // Two samples of one distribution: close to zero, and a set against itself is zero.
  auto a = gaussian(20000, mu1, sd1, 3);
  EXPECT_LT(frechet_distance(a, gaussian(20000, mu1, sd1, 4)), 0.01);
  EXPECT_NEAR(frechet_distance(a, a), 0.0, 1e-6);
  Embeddings one;
  one.rows = 1;
  one.dim = 4;
  one.data.assign(4, 0.0f);
  EXPECT_THROW(frechet_distance(one, a), InvalidArgument);
}

TEST(Metrics, RPrecisionIsOneForMatchingEmbeddingsAndChanceForRandomOnes) {
  auto m = unit_rows(640, 16, 5);
  auto exact = r_precision(m, m, 32, 1);
  EXPECT_DOUBLE_EQ(exact.top1, 1.0);
  EXPECT_DOUBLE_EQ(exact.top3, 1.0);
  EXPECT_NEAR(exact.mm_dist, 0.0, 1e-6);
  auto random = r_precision(m, unit_rows(640, 16, 6), 32, 1);
  EXPECT_NEAR(random.top1, 1.0 / 32, 0.02);
  EXPECT_NEAR(random.top3, 3.0 / 32, 0.03);
  EXPECT_GT(random.top2, random.top1);
  // Unit vectors in 16-d: the mean distance of independent pairs is near sqrt(2).
  EXPECT_NEAR(random.mm_dist, std::sqrt(2.0), 0.05);
  EXPECT_THROW(r_precision(unit_rows(10, 16, 1), unit_rows(10, 16, 2), 32, 1), InvalidArgument);
}

TEST(Metrics, DiversityMultimodalityAndNearestDistance) {
  // Two points 2 apart: every distinct pair is at distance 2.
  Embeddings two;
  two.rows = 2;
  two.dim = 1;
  two.data = {-1.0f, 1.0f};
  EXPECT_DOUBLE_EQ(diversity(two, 50, 1), 2.0);
  Embeddings same;
  same.rows = 3;
  same.dim = 1;
  same.data = {0.5f, 0.5f, 0.5f};
  EXPECT_DOUBLE_EQ(multimodality({two, same}, 20, 1), 1.0);
  // Nearest distance skips the query's own group.
  Embeddings ref;
  ref.rows = 3;
  ref.dim = 1;
  ref.data = {0.0f, 1.0f, 5.0f};
  Embeddings q;
  q.rows = 1;
  q.dim = 1;
  q.data = {0.0f};
  EXPECT_DOUBLE_EQ(nearest_distance(q, ref), 0.0);
  EXPECT_DOUBLE_EQ(nearest_distance(q, ref, {7}, {7, 8, 8}), 1.0);
}

TEST(Metrics, IntervalIsMeanAndTwoStandardErrors) {
  Interval v = interval95({1.0, 2.0, 3.0, 4.0});
  EXPECT_DOUBLE_EQ(v.mean, 2.5);
  EXPECT_NEAR(v.half_width, 1.96 * std::sqrt(5.0 / 3.0) / 2.0, 1e-12);
  EXPECT_DOUBLE_EQ(interval95({3.0}).half_width, 0.0);
}

namespace {

// A standing person whose pelvis is at (x, 0.9, z) and whose wrists hang at
// its sides, 0.2 m to the left and right at 0.8 m height.
JointPositions standing_at(float x, float z) {
  JointPositions p{};
  for (auto& j : p) j = glm::vec3(x, 1.0f, z);
  p[0] = glm::vec3(x, 0.9f, z);
  p[20] = glm::vec3(x + 0.2f, 0.8f, z);
  p[21] = glm::vec3(x - 0.2f, 0.8f, z);
  return p;
}

}  // namespace

TEST(PairSpacing, ClosestPelvisesAreHorizontalAndClosestWristsAnyPair) {
  // b walks from 3 m to 1 m in front of a along z, then reaches out its
  // left wrist to 5 cm of a's left wrist in the last frame.
  JointMotion a, b;
  for (int t = 0; t <= 20; ++t) {
    a.frames.push_back(standing_at(0.0f, 0.0f));
    b.frames.push_back(standing_at(0.0f, 3.0f - 0.1f * t));
  }
  b.frames.back()[0].y = 0.5f;  // a crouch: height must not count
  b.frames.back()[20] = a.frames.back()[20] + glm::vec3(0.0f, 0.0f, 0.05f);
  const PairCloseness c = pair_closeness(a, b);
  EXPECT_NEAR(c.closest_pelvises_m, 1.0, 1e-5);
  EXPECT_NEAR(c.closest_wrists_m, 0.05, 1e-5);
  // Symmetric in the two people.
  EXPECT_NEAR(pair_closeness(b, a).closest_wrists_m, 0.05, 1e-5);
  b.frames.pop_back();
  EXPECT_THROW(pair_closeness(a, b), InvalidArgument);
  EXPECT_THROW(pair_closeness(JointMotion{}, JointMotion{}), InvalidArgument);
}

TEST(PairSpacing, MediansAndSharesSplitByWhetherTheRealHandsMeet) {
  // Pelvises 0.4, 0.6, 0.8 m for the touching scenes, 2.0 and 3.0 m for the others;
  // hands meet in two of the three touching scenes and one of the two others.
  const std::vector<PairCloseness> scenes = {{0.4, 0.05}, {0.6, 0.10}, {0.8, 0.30}, {2.0, 0.9}, {3.0, 0.12}};
  const std::vector<bool> touching = {true, true, true, false, false};
  const PairSpacing s = pair_spacing(scenes, touching);
  EXPECT_DOUBLE_EQ(s.median_closest_pelvises_m, 0.8);
  EXPECT_DOUBLE_EQ(s.median_closest_pelvises_touching_m, 0.6);
  EXPECT_DOUBLE_EQ(s.hands_meet_touching, 2.0 / 3.0);
  EXPECT_DOUBLE_EQ(s.hands_meet_other, 0.5);
  // Even counts take the mean of the middle two; an empty side is NaN, not 0.
  const PairSpacing even = pair_spacing({{1.0, 1.0}, {2.0, 1.0}, {4.0, 1.0}, {8.0, 1.0}}, {false, false, false, false});
  EXPECT_DOUBLE_EQ(even.median_closest_pelvises_m, 3.0);
  EXPECT_TRUE(std::isnan(even.median_closest_pelvises_touching_m));
  EXPECT_TRUE(std::isnan(even.hands_meet_touching));
  EXPECT_DOUBLE_EQ(even.hands_meet_other, 0.0);
  EXPECT_THROW(pair_spacing(scenes, {true}), InvalidArgument);
  EXPECT_THROW(pair_spacing({}, {}), InvalidArgument);
}

TEST(EvaluatorInput, MotionIsTakenInTheFirstPersonsFrame) {
  // A scene turned and moved as a whole gives the same tokens.
  JointMotion a;
  a.fps = 20.0f;
  JointMotion b = a;
  std::mt19937 rng(3);
  std::uniform_real_distribution<float> u(-0.3f, 0.3f);
  for (int t = 0; t < 24; ++t) {
    JointPositions p{}, q{};
    for (int j = 0; j < kNumJoints; ++j) {
      p[j] = glm::vec3(u(rng), 1.0f + u(rng), u(rng) + 0.02f * t);
      q[j] = glm::vec3(1.0f + u(rng), 1.0f + u(rng), u(rng));
    }
    p[kLeftHip] = p[kPelvis] + glm::vec3(0.1f, 0, 0);
    p[kRightHip] = p[kPelvis] - glm::vec3(0.1f, 0, 0);
    a.frames.push_back(p);
    b.frames.push_back(q);
  }
  EvaluatorConfig c;
  auto tokens = evaluator_motion_tokens({a, b}, c);
  EXPECT_EQ(tokens.sizes(), (std::vector<int64_t>{2, 24 / c.frame_patch, c.frame_patch * kEvaluatorFrameFeatures}));
  glm::quat turn = glm::angleAxis(1.1f, glm::vec3(0, 1, 0));
  glm::vec3 move(3.0f, 0.0f, -2.0f);
  auto moved = evaluator_motion_tokens({transform(a, turn, move), transform(b, turn, move)}, c);
  EXPECT_LT((tokens - moved).abs().max().item<double>(), 1e-4);
  // The same scene at 40 fps is resampled to the evaluator's 20 fps.
  EXPECT_EQ(evaluator_motion_tokens({resample(a, 40.0f)}, c).size(1), tokens.size(1));

  EXPECT_THROW(evaluator_motion_tokens({}, c), InvalidArgument);
  EXPECT_THROW(evaluator_motion_tokens({a, b, a}, c), InvalidArgument);
  JointMotion short_motion = a;
  short_motion.frames.resize(2);
  EXPECT_THROW(evaluator_motion_tokens({short_motion}, c), InvalidArgument);
}

struct EvaluationTest : ::testing::Test {
  static fs::path root;
  static EvaluatorTrainSummary summary;
  static void SetUpTestSuite() {
    torch::set_num_threads(1);
    root = fs::temp_directory_path() / ("umf_eval_" + std::to_string(::getpid()));
    fs::create_directories(root);
    CorpusOptions c;
    c.out_dir = (root / "corpus").string();
    c.seed = 21;
    c.singles = 48;
    c.pairs = 24;
    c.groups = 3;
    c.threads = 1;
    synthesize_corpus(c);
    summary = train_evaluator(evaluator_options("evaluator"));
  }
  static void TearDownTestSuite() {
    if (!std::getenv("UMF_KEEP_TEST_FILES")) fs::remove_all(root);
  }
  static EvaluatorTrainOptions evaluator_options(const std::string& name) {
    EvaluatorTrainOptions o;
    o.data = {(root / "corpus").string()};
    o.work_dir = (root / name / "work").string();
    o.out = (root / name / "evaluator.umfe").string();
    o.config.width = 32;
    o.config.ff = 64;
    o.config.motion_layers = 1;
    o.config.text_layers = 1;
    o.config.embed_dim = 16;
    o.steps = 120;
    o.batch = 8;
    o.lr = 2e-3;
    o.checkpoint_every = 40;
    o.threads = 1;
    return o;
  }
  static std::vector<double> losses(const std::string& name) {
    std::ifstream in(root / name / "work" / "loss_evaluator.csv");
    std::string line;
    std::getline(in, line);
    std::vector<double> out;
    while (std::getline(in, line)) out.push_back(std::stod(line.substr(line.find(',') + 1)));
    return out;
  }
};
fs::path EvaluationTest::root;
EvaluatorTrainSummary EvaluationTest::summary;

TEST_F(EvaluationTest, EvaluatorLearnsToMatchCaptionsAndMotion) {
  ASSERT_TRUE(summary.finished);
  EXPECT_GT(summary.single_clips, 8);
  EXPECT_GT(summary.pair_clips, 8);
  auto l = losses("evaluator");
  ASSERT_EQ(l.size(), 120u);
  double first = 0.0, last = 0.0;
  for (int i = 0; i < 20; ++i) {
    first += l[i] / 20;
    last += l[l.size() - 1 - i] / 20;
  }
  std::printf("evaluator loss: first 20 steps %.3f, last 20 steps %.3f (chance log 8 = %.3f)\n", first, last,
              std::log(8.0));
  EXPECT_LT(last, 0.7 * first);

  // On its training clips, real motion finds its own caption far above chance.
  auto e = MotionEvaluator::load((root / "evaluator" / "evaluator.umfe").string());
  auto report = check_evaluator(*e, {(root / "corpus" / "humanml3d").string()}, "all", -1, 3, 1, 8, 8);
  ASSERT_EQ(report.tables.size(), 1u);
  const auto& own = report.tables[0].rows[0].values;
  const auto& shuffled = report.tables[0].rows[1].values;
  EXPECT_GT(own[2].mean, shuffled[2].mean + 0.15);  // R-top3
}

TEST_F(EvaluationTest, EvaluatorFileRoundTripsAndResumeFinishesTheSameRun) {
  auto e = MotionEvaluator::load((root / "evaluator" / "evaluator.umfe").string());
  auto e2 = MotionEvaluator::load((root / "evaluator" / "evaluator.umfe").string());
  auto t1 = e->embed_texts({"a person walks forward", "two people shake hands"});
  auto t2 = e2->embed_texts({"a person walks forward", "two people shake hands"});
  ASSERT_EQ(t1.rows, 2);
  ASSERT_EQ(t1.dim, 16);
  EXPECT_EQ(t1.data, t2.data);
  double norm = 0.0;
  for (int d = 0; d < t1.dim; ++d) norm += t1.row(0)[d] * t1.row(0)[d];
  EXPECT_NEAR(norm, 1.0, 1e-5);

  // A pair's embedding does not depend on who is listed first.
  LoadOptions load;
  load.split = "all";
  load.fps = 20.0f;
  load.max_clips = 2;
  auto pairs = load_dataset((root / "corpus" / "interhuman").string(), load);
  ASSERT_FALSE(pairs.empty());
  PeopleMotion ab = {positions_from_features(pairs[0].people[0], 20.0f), positions_from_features(pairs[0].people[1], 20.0f)};
  auto forward = e->embed_motions({ab});
  auto backward = e->embed_motions({{ab[1], ab[0]}});
  for (int d = 0; d < forward.dim; ++d) EXPECT_NEAR(forward.row(0)[d], backward.row(0)[d], 1e-5);

  // Stopped after 50 steps, then resumed: it finishes and writes an evaluator.
  std::atomic<bool> stop{false};
  auto o = evaluator_options("resumed");
  int seen = 0;
  o.progress = [&](int step, int total, double, double) {
    if (total > 0 && (seen = step) >= 50) stop = true;
  };
  o.stop = &stop;
  EXPECT_FALSE(train_evaluator(o).finished);
  EXPECT_TRUE(fs::exists(root / "resumed" / "work" / "checkpoint.pt"));
  EXPECT_FALSE(fs::exists(o.out));
  EXPECT_THROW(train_evaluator(o), InvalidArgument);  // a checkpoint without --resume
  stop = false;
  o.resume = true;
  o.stop = nullptr;
  EXPECT_TRUE(train_evaluator(o).finished);
  EXPECT_EQ(losses("resumed").size(), 120u);
  EXPECT_NO_THROW(MotionEvaluator::load(o.out));

  std::ofstream((root / "garbage.umfe").string()) << "not an evaluator";
  EXPECT_THROW(MotionEvaluator::load((root / "garbage.umfe").string()), DataError);
  EXPECT_THROW(MotionEvaluator::load((root / "absent.umfe").string()), DataError);
}

TEST_F(EvaluationTest, ProtocolProducesEveryTableForATinyModel) {
  TrainOptions t;
  t.data = {(root / "corpus").string()};
  t.work_dir = (root / "model" / "work").string();
  t.out = (root / "model" / "model.umf").string();
  t.config = test::tiny_config();
  t.config.max_frames = 60;
  t.vae_steps = t.pflow_steps = t.sflow_steps = 6;
  t.vae_batch = t.flow_batch = 4;
  t.min_frames = 10;
  t.warmup_steps = 2;
  t.threads = 1;
  t.wordnet_dir.clear();
  train_model(t);

  EvalOptions o;
  o.model = t.out;
  o.evaluator = (root / "evaluator" / "evaluator.umfe").string();
  o.data = (root / "corpus").string();
  o.split = "all";
  o.label = "tiny";
  o.replications = 2;
  o.batch_singles = 8;
  o.batch_pairs = 8;
  o.diversity_pairs = 20;
  o.mm_prompts = 2;
  o.mm_samples = 3;
  o.mm_pairs = 3;
  o.pflow_low_steps = 2;
  o.pflow_high_steps = 2;
  o.sflow_steps = 2;
  o.generation_batch = 8;
  o.threads = 1;
  EvalReport r = evaluate_model(o);
  std::printf("%s", r.to_table().c_str());
  std::vector<std::string> names;
  for (const auto& table : r.tables) names.push_back(table.name);
  EXPECT_EQ(names, (std::vector<std::string>{"text_single", "text_pair", "physics", "pair_spacing", "groups"}));
  for (int s = 0; s < 2; ++s) {
    const auto& table = r.tables[static_cast<size_t>(s)];
    ASSERT_EQ(table.rows.size(), 2u);
    EXPECT_EQ(table.rows[1].label, "tiny");
    for (const auto& row : table.rows) {
      EXPECT_GE(row.values[0].mean, 0.0);
      EXPECT_LE(row.values[2].mean, 1.0);
      EXPECT_LE(row.values[0].mean, row.values[2].mean);  // top-1 <= top-3
      EXPECT_GE(row.values[3].mean, 0.0);                  // FID
    }
    EXPECT_TRUE(std::isnan(table.rows[0].values[6].mean));  // no MultiModality for ground truth
    EXPECT_FALSE(std::isnan(table.rows[1].values[6].mean));
  }
  // Spacing of pairs: real and generated closest pelvises are distances; shares lie in [0, 1].
  const auto& spacing = r.tables[3];
  ASSERT_EQ(spacing.rows.size(), 2u);
  for (const auto& row : spacing.rows) {
    EXPECT_GT(row.values[0].mean, 0.0);
    for (int c : {2, 3})
      if (!std::isnan(row.values[c].mean)) EXPECT_TRUE(row.values[c].mean >= 0.0 && row.values[c].mean <= 1.0);
  }
  std::map<std::string, std::string> facts(r.facts.begin(), r.facts.end());
  ASSERT_EQ(facts.count("interhuman clips whose hands meet"), 1u);
  EXPECT_LE(std::stoi(facts["interhuman clips whose hands meet"]), std::stoi(facts["interhuman clips"]));
  // Groups of 3 or more people: one row per agent index.
  EXPECT_GE(r.tables[4].rows.size(), 3u);
  EXPECT_EQ(r.tables[4].rows[0].values[6].mean, 0.0);  // the first agent has no earlier agent to overlap
  auto j = nlohmann::json::parse(r.to_json());
  EXPECT_EQ(j["tables"].size(), 5u);
  EXPECT_TRUE(j["tables"][0]["rows"][0]["values"]["MultiModality"].is_null());
  EXPECT_NE(r.to_csv().find("text_pair,\"tiny\",\"R-top1\","), std::string::npos);

  // Only the pairs, and documented errors.
  o.sets = {"pair"};
  EXPECT_EQ(evaluate_model(o).tables.size(), 3u);  // text_pair, physics and pair_spacing
  o.sets = {"triples"};
  EXPECT_THROW(evaluate_model(o), InvalidArgument);
  o.sets = {"pair"};
  o.batch_pairs = 1000;
  EXPECT_THROW(evaluate_model(o), InvalidArgument);
  o.batch_pairs = 8;
  o.data = (root / "nowhere").string();
  EXPECT_THROW(evaluate_model(o), DataError);
}
