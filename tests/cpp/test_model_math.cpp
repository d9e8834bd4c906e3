// Mathematics of the model that needs no training: configuration, vocabulary,
// integrators, and the pyramid schedule (endpoints, jump coefficients, jump
// statistics measured over many draws).
#include <cmath>

#include <gtest/gtest.h>
#include <torch/torch.h>

#include "umf/core/error.h"
#include "umf/model/model_config.h"
#include "umf/model/pyramid_schedule.h"
#include "umf/model/samplers.h"
#include "umf/model/vocabulary.h"

using namespace umf;

namespace {
double max_abs(const torch::Tensor& t) { return t.abs().max().item<double>(); }
}  // namespace

TEST(ModelConfig, PresetsValidateAndRoundTripThroughJson) {
  for (const UmfConfig& c : {UmfConfig::default_small(), UmfConfig::paper()}) {
    EXPECT_NO_THROW(c.validate());
    nlohmann::json j = c;
    UmfConfig back = j.get<UmfConfig>();
    EXPECT_EQ(nlohmann::json(back), j);
  }
  EXPECT_EQ(UmfConfig::paper().vae_hidden, 512);
  EXPECT_EQ(UmfConfig::paper().latent_dim, 64);
  EXPECT_EQ(UmfConfig::default_small().grid_side(), 4);
}

TEST(ModelConfig, FilesWithoutFlowTextTokensKeepEveryTextToken) {
  // Presets condition the flows on the pooled prompt alone, as the official code does.
  EXPECT_FALSE(UmfConfig::default_small().flow_text_tokens);
  EXPECT_FALSE(UmfConfig::paper().flow_text_tokens);
  nlohmann::json j = UmfConfig::default_small();
  EXPECT_FALSE(j.get<UmfConfig>().flow_text_tokens);
  // A file written before the field existed fed every text token to the flows.
  j.erase("flow_text_tokens");
  EXPECT_TRUE(j.get<UmfConfig>().flow_text_tokens);
  // Files written before the pose term existed were trained without it.
  nlohmann::json with_pose = UmfConfig::default_small();
  with_pose["lambda_pose"] = 0.5;
  EXPECT_EQ(with_pose.get<UmfConfig>().lambda_pose, 0.5);
  j.erase("lambda_pose");
  EXPECT_EQ(j.get<UmfConfig>().lambda_pose, 0.0);
  // Files written before the S-Flow group token existed have none.
  nlohmann::json with_token = UmfConfig::default_small();
  with_token["sflow_group_token"] = true;
  EXPECT_TRUE(with_token.get<UmfConfig>().sflow_group_token);
  j.erase("sflow_group_token");
  EXPECT_FALSE(j.get<UmfConfig>().sflow_group_token);
  j.erase("sflow_group_token_scene");
  EXPECT_FALSE(j.get<UmfConfig>().sflow_group_token_scene);
  // Any other missing field is still an error.
  j.erase("flow_width");
  EXPECT_THROW(j.get<UmfConfig>(), nlohmann::json::exception);
}

TEST(ModelConfig, RejectsInconsistentSizesAndMissingFields) {
  UmfConfig c;
  c.sflow_group_token = true;
  EXPECT_NO_THROW(c.validate());
  c.sflow_share_pflow = true;  // the shared transformer has P-Flow's tokens only
  EXPECT_THROW(c.validate(), InvalidArgument);
  c = UmfConfig{};
  c.sflow_group_token_scene = true;  // marks scenes with a token that does not exist
  EXPECT_THROW(c.validate(), InvalidArgument);
  c.sflow_group_token = true;
  EXPECT_NO_THROW(c.validate());
  c = UmfConfig{};
  c.latent_tokens = 12;
  EXPECT_THROW(c.validate(), InvalidArgument);
  c = UmfConfig{};
  c.pyramid_stages = 4;  // 4 x 4 grid cannot be halved three times
  c.pflow_steps = {1, 1, 1, 1};
  EXPECT_THROW(c.validate(), InvalidArgument);
  c = UmfConfig{};
  c.pflow_steps = {45};
  EXPECT_THROW(c.validate(), InvalidArgument);
  c = UmfConfig{};
  c.gamma = -0.4;
  EXPECT_THROW(c.validate(), InvalidArgument);
  nlohmann::json j = UmfConfig{};
  j.erase("latent_dim");
  EXPECT_THROW(j.get<UmfConfig>(), nlohmann::json::exception);
}

TEST(Vocabulary, SplitsLowerCasesAndReportsUnknownWords) {
  EXPECT_EQ(Vocabulary::split("A man WAVES, then jumps!"),
            (std::vector<std::string>{"a", "man", "waves", ",", "then", "jumps", "!"}));
  auto v = Vocabulary::build({"a man walks forward", "a man jumps", "a person walks"});
  EXPECT_TRUE(v.contains("walks"));
  EXPECT_EQ(v.id("a"), v.id("a"));
  auto e = v.encode("A man strolls and strolls, then JUMPS.", 32);
  ASSERT_EQ(e.ids.front(), Vocabulary::kBos);
  ASSERT_EQ(e.ids.back(), Vocabulary::kEos);
  EXPECT_EQ(e.ids.size(), 2u + 9u);  // a man strolls and strolls , then jumps .
  EXPECT_EQ(e.ids[1], v.id("a"));
  EXPECT_EQ(e.ids[3], Vocabulary::kUnk);
  EXPECT_EQ(e.unknown_words, (std::vector<std::string>{"strolls", "and", "then"}));
  v.add_alias("strolls", "walks");
  EXPECT_EQ(v.encode("strolls", 8).ids[1], v.id("walks"));
  auto cut = v.encode("a man walks forward a man walks forward", 5);
  EXPECT_EQ(cut.ids.size(), 5u);
  EXPECT_EQ(cut.ids.back(), Vocabulary::kEos);
}

TEST(Vocabulary, JsonRoundTripKeepsIdsAndAliases) {
  auto v = Vocabulary::build({"kick with the left foot", "wave the right hand"});
  v.add_alias("punt", "kick");
  auto w = Vocabulary::from_json(v.to_json());
  EXPECT_EQ(w.size(), v.size());
  for (const char* word : {"kick", "left", "hand", "punt", "unseen"}) EXPECT_EQ(w.id(word), v.id(word));
  auto bad = v.to_json();
  bad["words"][0] = "x";
  EXPECT_THROW(Vocabulary::from_json(bad), InvalidArgument);
}

TEST(Samplers, ExactOnAConstantField) {
  auto A = torch::tensor({1.5, -2.0, 0.25}, torch::kDouble);
  VelocityField v = [&](const torch::Tensor&, double) { return A; };
  auto x0 = torch::tensor({0.1, 0.2, 0.3}, torch::kDouble);
  for (int steps : {1, 3, 7}) {
    EXPECT_LT(max_abs(euler_integrate(v, x0, 0.2, 0.9, steps) - (x0 + 0.7 * A)), 1e-12);
    EXPECT_LT(max_abs(rk4_integrate(v, x0, 0.2, 0.9, steps) - (x0 + 0.7 * A)), 1e-12);
  }
}

TEST(Samplers, ConvergeAtTheirOrderOnRelaxation) {
  // x' = c - x: x(t) = c + (x0 - c) exp(-(t - t0)).
  auto c = torch::tensor({2.0, -1.0}, torch::kDouble);
  VelocityField v = [&](const torch::Tensor& x, double) { return c - x; };
  auto x0 = torch::tensor({0.0, 3.0}, torch::kDouble);
  auto exact = c + (x0 - c) * std::exp(-1.0);
  // Euler is exactly c + (x0 - c)(1 - h)^n on this field.
  auto e10 = euler_integrate(v, x0, 0.0, 1.0, 10);
  EXPECT_LT(max_abs(e10 - (c + (x0 - c) * std::pow(0.9, 10))), 1e-12);
  double euler_a = max_abs(euler_integrate(v, x0, 0.0, 1.0, 20) - exact);
  double euler_b = max_abs(euler_integrate(v, x0, 0.0, 1.0, 40) - exact);
  EXPECT_NEAR(euler_a / euler_b, 2.0, 0.1);
  double rk_a = max_abs(rk4_integrate(v, x0, 0.0, 1.0, 5) - exact);
  double rk_b = max_abs(rk4_integrate(v, x0, 0.0, 1.0, 10) - exact);
  EXPECT_NEAR(rk_a / rk_b, 16.0, 2.0);
  EXPECT_LT(rk_b, 5e-6);
}

TEST(Pyramid, GridResamplingAveragesAndRepeats) {
  auto z = torch::arange(16, torch::kFloat).view({1, 16, 1});  // 4 x 4 grid, row-major
  auto d = grid_down(z, 4);
  EXPECT_EQ(d.sizes(), (std::vector<int64_t>{1, 4, 1}));
  EXPECT_FLOAT_EQ(d[0][0][0].item<float>(), (0 + 1 + 4 + 5) / 4.0f);
  EXPECT_FLOAT_EQ(d[0][3][0].item<float>(), (10 + 11 + 14 + 15) / 4.0f);
  auto u = grid_up(d, 2);
  EXPECT_FLOAT_EQ(u[0][5][0].item<float>(), d[0][0][0].item<float>());
  EXPECT_FLOAT_EQ(u[0][2][0].item<float>(), d[0][1][0].item<float>());
  EXPECT_LT(max_abs(grid_down(u, 4) - d), 1e-6);
}

TEST(Pyramid, OfficialCoefficientsForTwoStages) {
  PyramidSchedule s(2, 4, -0.2);
  EXPECT_DOUBLE_EQ(s.start(0), 0.0);
  EXPECT_DOUBLE_EQ(s.end(0), 0.5);
  EXPECT_NEAR(s.jump_scale(1), 0.5798, 1e-4);
  EXPECT_NEAR(s.jump_noise(1), 0.6482, 1e-4);
  EXPECT_NEAR(s.start(1), 0.2899, 1e-4);
  EXPECT_DOUBLE_EQ(s.end(1), 1.0);
  EXPECT_EQ(s.tokens(0), 4);
  EXPECT_EQ(s.tokens(1), 16);
  auto L = s.block_cholesky();
  auto sigma = torch::full({4, 4}, -0.2f);
  sigma.fill_diagonal_(1.0f);
  EXPECT_LT(max_abs(torch::matmul(L, L.t()) - sigma), 1e-6);
}

TEST(Pyramid, PaperRuleIsTheLimitGammaMinusOneThird) {
  // The paper writes the jump as e_k = 2 s_{k-1} / (1 + s_{k-1}): at gamma -> -1/3 the
  // official rule gives the same start for the next stage.
  PyramidSchedule s(2, 4, -1.0 / 3.0 + 1e-12);
  const double prev_end = s.end(0), next_start = s.start(1);
  EXPECT_NEAR(prev_end, 2.0 * next_start / (1.0 + next_start), 1e-9);
}

TEST(Pyramid, EndpointsAtStageBoundaries) {
  torch::manual_seed(1);
  PyramidSchedule s(2, 4, -0.2);
  auto z1 = torch::randn({3, 16, 5}), eps = torch::randn({3, 16, 5});
  auto low = s.endpoints(z1, eps, 0);
  EXPECT_LT(max_abs(low.start - 2.0 * grid_down(eps, 4)), 1e-6);  // s = 0: pure (unit-variance) noise
  auto full = s.endpoints(z1, eps, 1);
  EXPECT_LT(max_abs(full.end - z1), 1e-6);  // last stage ends at the data exactly
  auto mid = PyramidSchedule::interpolate(full, torch::full({3}, 0.25));
  EXPECT_LT(max_abs(mid - (0.25 * full.end + 0.75 * full.start)), 1e-6);
  // One stage: plain rectified flow from eps to z1.
  PyramidSchedule one(1, 4, -0.2);
  auto rf = one.endpoints(z1, eps, 0);
  EXPECT_DOUBLE_EQ(one.start(0), 0.0);
  EXPECT_DOUBLE_EQ(one.end(0), 1.0);
  EXPECT_LT(max_abs(rf.start - eps), 1e-6);
  EXPECT_LT(max_abs(rf.end - z1), 1e-6);
  auto t = torch::tensor({0.0f, 0.5f, 1.0f});
  EXPECT_LT(max_abs(PyramidSchedule::interpolate(rf, t) - (t.view({-1, 1, 1}) * z1 + (1 - t.view({-1, 1, 1})) * eps)),
            1e-6);
}

namespace {
// Per-cell mean [n, r] and, for every 2 x 2 block and channel, the 4 x 4 covariance.
std::pair<torch::Tensor, torch::Tensor> block_moments(const torch::Tensor& x, int side) {
  // x: [S, side^2, r] -> blocks: [S, side/2, side/2, r, 4]
  const int64_t S = x.size(0), r = x.size(2), h = side / 2;
  auto mean = x.mean(0);
  auto b = (x - mean).view({S, h, 2, h, 2, r}).permute({0, 1, 3, 5, 2, 4}).reshape({S, h, h, r, 4});
  auto cov = torch::einsum("sijra,sijrb->ijrab", {b, b}) / static_cast<double>(S - 1);
  return {mean, cov};
}
}  // namespace

TEST(Pyramid, JumpKeepsMeanAndBlockCovariance) {
  // Fixed data, many noise draws: the re-noised up-sampled end point of the low stage must
  // have the same per-cell mean and within-block covariance as the next stage's start point.
  torch::manual_seed(7);
  for (int stages : {2, 3}) {
    PyramidSchedule s(stages, 4, -0.2);
    const int64_t S = 40000, r = 2;
    auto z1 = torch::randn({1, 16, r}).expand({S, 16, r});
    for (int k = 1; k < stages; ++k) {
      auto before = s.jump(s.endpoints(z1, torch::randn({S, 16, r}), k - 1).end, k);
      auto after = s.endpoints(z1, torch::randn({S, 16, r}), k).start;
      auto [mb, cb] = block_moments(before, s.side(k));
      auto [ma, ca] = block_moments(after, s.side(k));
      EXPECT_LT(max_abs(mb - ma), 0.03) << "stages " << stages << " jump " << k;
      EXPECT_LT(max_abs(cb - ca), 0.025) << "stages " << stages << " jump " << k;
      // Both match the analytic marginal: mean s_k Up(Down z1), covariance (1 - s_k)^2 I.
      const double sd = 1.0 - s.start(k);
      auto eye = torch::eye(4).expand_as(ca) * (sd * sd);
      EXPECT_LT(max_abs(ca - eye), 0.025);
      EXPECT_LT(max_abs(cb - eye), 0.025);
      // Control: independent re-noise (no block correlation) leaves the cells correlated by
      // (a (1 - s))^2, which the measurement resolves.
      auto up = grid_up(s.endpoints(z1, torch::randn({S, 16, r}), k - 1).end, s.side(k - 1));
      auto naive = s.jump_scale(k) * up + s.jump_noise(k) * torch::randn_like(up);
      auto [mn, cn] = block_moments(naive, s.side(k));
      const double leak = std::pow(s.jump_scale(k) * (1.0 - s.end(k - 1)), 2);
      EXPECT_GT(max_abs(cn - ca), 0.6 * leak);
      EXPECT_GT(leak, 0.04);
    }
  }
}

TEST(Pyramid, JumpIsDeterministicForAGenerator) {
  PyramidSchedule s(2, 4, -0.2);
  auto z = torch::randn({2, 4, 3});
  auto g1 = at::detail::createCPUGenerator(42), g2 = at::detail::createCPUGenerator(42);
  EXPECT_TRUE(torch::equal(s.jump(z, 1, g1), s.jump(z, 1, g2)));
}
