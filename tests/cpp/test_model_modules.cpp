// Behaviour of the model modules on tiny sizes: text encoder, motion VAE and
// its loss terms, the flow denoiser with guidance, P-Flow and S-Flow training
// steps and sampling, and small overfitting runs that show each training
// step actually learns.
#include <chrono>
#include <cstring>
#include <numeric>
#include <thread>

#include <gtest/gtest.h>
#include <torch/torch.h>

#include "model_test_util.h"
#include "umf/core/error.h"
#include "umf/model/flow_denoiser.h"
#include "umf/model/motion_vae.h"
#include "umf/model/packed_linear.h"
#include "umf/model/pflow.h"
#include "umf/model/sflow.h"
#include "umf/model/short_sequence_kernels.h"
#include "umf/model/tensor_parallel_stack.h"
#include "umf/model/text_encoder.h"
#include "umf/retarget/skeleton.h"

using namespace umf;
using umf::test::max_abs_diff;
using umf::test::tiny_config;

namespace {
struct Seeded : ::testing::Test {
  void SetUp() override {
    torch::manual_seed(0);
    // Tiny models: one thread avoids OpenMP hand-off costs that dominate at these sizes.
    torch::set_num_threads(1);
  }
};
using TextEncoderTest = Seeded;
using MotionVaeTest = Seeded;
using FlowTest = Seeded;
using PackedLinearTest = Seeded;

torch::Tensor ids_of(const Vocabulary& v, const std::vector<std::string>& prompts, int max_len) {
  std::vector<std::vector<int64_t>> ids;
  for (const auto& p : prompts) ids.push_back(v.encode(p, max_len).ids);
  return batch_token_ids(ids);
}
}  // namespace

TEST_F(TextEncoderTest, PoolsAtEosAndIgnoresPadding) {
  auto c = tiny_config();
  TextEncoder text(c);
  text->eval();
  auto vocab = Vocabulary::build({"a man walks forward", "two people shake hands"});
  auto single = ids_of(vocab, {"a man walks"}, c.text_max_len);
  auto padded = ids_of(vocab, {"a man walks", "two people shake hands and walks"}, c.text_max_len);
  auto a = text->forward(single), b = text->forward(padded);
  const int64_t L = single.size(1);
  EXPECT_EQ(b.tokens.sizes(), (std::vector<int64_t>{2, padded.size(1), c.text_width}));
  EXPECT_EQ(b.pooled.sizes(), (std::vector<int64_t>{2, c.text_width}));
  EXPECT_LT(max_abs_diff(a.pooled[0], b.pooled[0]), 1e-5);
  EXPECT_LT(max_abs_diff(a.tokens[0], b.tokens[0].slice(0, 0, L)), 1e-5);
  EXPECT_FALSE(b.valid[0][L].item<bool>());
  // A different prompt gives a different pooled feature.
  EXPECT_GT(max_abs_diff(b.pooled[0], b.pooled[1]), 1e-4);
  EXPECT_THROW(text->forward(torch::ones({1, c.text_max_len + 1}, torch::kLong)), InvalidArgument);
}

TEST_F(TextEncoderTest, DropReplacesWithTheLearnedEmptyPrompt) {
  auto c = tiny_config();
  TextEncoder text(c);
  auto vocab = Vocabulary::build({"a man walks forward"});
  auto cond = text->forward(ids_of(vocab, {"a man walks", "a man"}, c.text_max_len));
  auto kept = text->drop(cond, 0.0);
  EXPECT_TRUE(torch::equal(kept.pooled, cond.pooled));
  auto gone = text->drop(cond, 0.999999);
  auto empty = text->empty(2);
  EXPECT_TRUE(torch::equal(gone.pooled, empty.pooled));
  EXPECT_TRUE(torch::equal(gone.tokens.select(1, 0), empty.tokens.select(1, 0)));
  EXPECT_EQ(gone.valid.sum().item<int64_t>(), 2);
  // Gradients reach the null parameters through the dropped path.
  gone.pooled.sum().backward();
  EXPECT_GT(text->null_pooled.grad().abs().sum().item<double>(), 0.0);
  auto pair = cat_conditions(cond, empty);
  EXPECT_EQ(pair.batch(), 4);
  EXPECT_EQ(pair.tokens.size(1), cond.tokens.size(1));
  EXPECT_FALSE(pair.valid[2][1].item<bool>());
}

TEST(FeatureNorm, RootRelativeNormalisationIsTheFloatPathAndInverts) {
  torch::manual_seed(4);
  NormalizationStats stats;
  for (int i = 0; i < kFeatureDim; ++i) {
    stats.mean.push_back(0.1f * (i % 7));
    stats.std.push_back(0.5f + 0.01f * (i % 13));
  }
  auto x = torch::randn({2, 9, kFeatureDim}) * 3.0;
  const FeatureNorm norm = FeatureNorm::from(stats, true);
  // The same numbers as the data path: to_root_relative, then per-dimension scaling.
  FloatArray rows;
  rows.shape = {9, kFeatureDim};
  auto first = x[0].contiguous();
  rows.data.assign(first.data_ptr<float>(), first.data_ptr<float>() + first.numel());
  to_root_relative(rows);
  stats.normalize(rows);
  auto expected = torch::from_blob(rows.data.data(), {9, kFeatureDim});
  auto y = norm.normalize(x);
  EXPECT_LT((y[0] - expected).abs().max().item<float>(), 1e-4f);
  EXPECT_LT((norm.denormalize(y) - x).abs().max().item<float>(), 1e-4f);
  EXPECT_TRUE(torch::allclose(norm.denormalize_in_place(y.clone()), norm.denormalize(y)));
  // The global layout is plain scaling.
  const FeatureNorm global = FeatureNorm::from(stats);
  EXPECT_TRUE(torch::allclose(global.normalize(x), (x - global.mean) / global.std));
}

TEST_F(MotionVaeTest, ShapesAndPaddingInvariance) {
  auto c = tiny_config();
  MotionVae vae(c);
  vae->eval();
  auto x = torch::randn({1, 12, 262});
  auto alone = vae->encode(x, {});
  EXPECT_EQ(alone.mu.sizes(), (std::vector<int64_t>{1, c.latent_tokens, c.latent_dim}));
  // The same clip in a batch padded to 20 frames, padding masked out.
  auto batch = torch::cat({torch::constant_pad_nd(x, {0, 0, 0, 8}), torch::randn({1, 20, 262})});
  auto valid = torch::ones({2, 20}, torch::kBool);
  valid[0].slice(0, 12).fill_(false);
  auto padded = vae->encode(batch, valid);
  EXPECT_LT(max_abs_diff(alone.mu[0], padded.mu[0]), 1e-5);
  EXPECT_LT(max_abs_diff(alone.logvar[0], padded.logvar[0]), 1e-5);
  auto dec_alone = vae->decode(alone.mu, 12);
  auto dec_padded = vae->decode(padded.mu, 20, valid);
  EXPECT_EQ(dec_alone.sizes(), (std::vector<int64_t>{1, 12, 262}));
  EXPECT_LT(max_abs_diff(dec_alone[0], dec_padded[0].slice(0, 0, 12)), 1e-4);
  EXPECT_THROW(vae->decode(alone.mu, c.max_frames + 1), InvalidArgument);
  // Reparameterisation: mean mu, standard deviation exp(logvar / 2).
  VaeEncoding e{torch::full({20000, 1, 1}, 0.5), torch::full({20000, 1, 1}, std::log(0.09))};
  auto z = MotionVaeImpl::reparameterize(e);
  EXPECT_NEAR(z.mean().item<double>(), 0.5, 0.01);
  EXPECT_NEAR(z.std().item<double>(), 0.3, 0.01);
}

TEST_F(MotionVaeTest, FramePatchesKeepPaddingInvarianceAndLength) {
  auto c = tiny_config();
  c.vae_frame_patch = 4;
  MotionVae vae(c);
  vae->eval();
  // 13 frames: the last token holds one real frame and three of padding.
  auto x = torch::randn({1, 13, 262});
  auto alone = vae->encode(x, {});
  auto batch = torch::cat({torch::constant_pad_nd(x, {0, 0, 0, 7}), torch::randn({1, 20, 262})});
  auto valid = torch::ones({2, 20}, torch::kBool);
  valid[0].slice(0, 13).fill_(false);
  auto padded = vae->encode(batch, valid);
  EXPECT_LT(max_abs_diff(alone.mu[0], padded.mu[0]), 1e-5);
  auto dec = vae->decode(alone.mu, 13);
  EXPECT_EQ(dec.sizes(), (std::vector<int64_t>{1, 13, 262}));
  EXPECT_LT(max_abs_diff(dec[0], vae->decode(padded.mu, 20, valid)[0].slice(0, 0, 13)), 1e-4);
  // Frames of one token are decoded by different output rows, so they differ.
  EXPECT_GT(max_abs_diff(dec[0][0], dec[0][1]), 1e-4);
}

namespace {
// A clip whose velocity block is the true position difference: the rest pose
// translated by `step` per frame; contacts all set to `contact`.
torch::Tensor consistent_clip(int T, const torch::Tensor& step, float contact) {
  auto rest = smpl_reference_skeleton().rest_positions();
  auto pos0 = torch::empty({22, 3});
  for (int j = 0; j < 22; ++j)
    for (int a = 0; a < 3; ++a) pos0[j][a] = rest[j][a];
  auto x = torch::zeros({1, T, 262});
  for (int t = 0; t < T; ++t) {
    x[0][t].slice(0, 0, 66).copy_((pos0 + step * t).view({66}));
    x[0][t].slice(0, 66, 132).copy_(step.expand({22, 3}).reshape({66}));
    x[0][t].slice(0, 258, 262).fill_(contact);
  }
  return x;
}
}  // namespace

TEST_F(MotionVaeTest, LossTermsMeasureWhatTheyName) {
  auto c = tiny_config();
  auto norm = FeatureNorm{torch::rand({262}) * 0.1, torch::rand({262}) + 0.5};
  auto step = torch::tensor({0.02f, 0.0f, 0.01f});
  auto target = consistent_clip(10, step, 0.0f);
  auto x = norm.normalize(target);
  VaeOutput out{x.clone(), torch::zeros({1, 4, 4}), torch::zeros({1, 4, 4}), {}};
  auto l = vae_loss(out, x, {}, norm, c);
  EXPECT_NEAR(l.reconstruction.item<double>(), 0.0, 1e-9);
  EXPECT_NEAR(l.kl.item<double>(), 0.0, 1e-9);  // N(0, I) posterior
  EXPECT_NEAR(l.velocity.item<double>(), 0.0, 1e-5);
  EXPECT_NEAR(l.bone_length.item<double>(), 0.0, 1e-5);
  EXPECT_NEAR(l.foot_contact.item<double>(), 0.0, 1e-9);  // no contacts in the target
  EXPECT_NEAR(l.pose.item<double>(), 0.0, 1e-5);

  // Target says planted: the predicted feet move |0.02| + |0.01| per frame (L1 over xyz).
  auto planted = norm.normalize(consistent_clip(10, step, 1.0f));
  auto pred = consistent_clip(10, step, 1.0f);
  auto l2 = vae_loss({norm.normalize(pred), out.mu, out.logvar, {}}, planted, {}, norm, c);
  EXPECT_NEAR(l2.foot_contact.item<double>(), 0.03, 1e-4);

  // Positions scaled by 1.1 about the origin: every bone 10% longer, velocities inconsistent.
  auto scaled = target.clone();
  scaled.slice(2, 0, 66).mul_(1.1);
  auto l3 = vae_loss({norm.normalize(scaled), out.mu, out.logvar, {}}, x, {}, norm, c);
  auto rest = smpl_reference_skeleton();
  double mean_bone = 0.0;
  for (int j = 1; j < 22; ++j) mean_bone += rest.bone_length(j) / 21.0;
  EXPECT_NEAR(l3.bone_length.item<double>(), 0.1 * mean_bone, 1e-4);
  EXPECT_NEAR(l3.velocity.item<double>(), 0.1 * (0.02 + 0.0 + 0.01) / 3.0, 1e-4);
  EXPECT_GT(l3.reconstruction.item<double>(), 0.0);
  // The pose about the pelvis is 10% larger too: the mean of 0.1 |joint - pelvis| over every coordinate.
  double mean_offset = 0.0;
  auto rest_pos = rest.rest_positions();
  for (int j = 0; j < 22; ++j)
    for (int a = 0; a < 3; ++a) mean_offset += std::abs(rest_pos[j][a] - rest_pos[0][a]) / 66.0;
  EXPECT_NEAR(l3.pose.item<double>(), 0.1 * mean_offset, 1e-4);
  // The whole body moved 0.5 m sideways: the same pose, a wrong place.
  auto moved = target.clone();
  for (int j = 0; j < 22; ++j) moved[0].select(1, 3 * j).add_(0.5);
  auto l6 = vae_loss({norm.normalize(moved), out.mu, out.logvar, {}}, x, {}, norm, c);
  EXPECT_NEAR(l6.pose.item<double>(), 0.0, 1e-5);
  EXPECT_GT(l6.reconstruction.item<double>(), 0.0);
  // KL of N(1, I) against N(0, I): 0.5 per entry.
  auto l4 = vae_loss({x.clone(), torch::ones({1, 4, 4}), torch::zeros({1, 4, 4}), {}}, x, {}, norm, c);
  EXPECT_NEAR(l4.kl.item<double>(), 0.5, 1e-6);
  // Padded frames do not count.
  auto garbage = x.clone();
  garbage[0].slice(0, 6).add_(5.0);
  auto valid = torch::ones({1, 10}, torch::kBool);
  valid[0].slice(0, 6).fill_(false);
  auto l5 = vae_loss({garbage, out.mu, out.logvar, {}}, x, valid, norm, c);
  EXPECT_NEAR(l5.reconstruction.item<double>(), 0.0, 1e-9);
  EXPECT_NEAR(l5.bone_length.item<double>(), 0.0, 1e-5);
  EXPECT_NEAR(l5.pose.item<double>(), 0.0, 1e-5);
}

TEST_F(MotionVaeTest, TinyVaeOverfitsAHandfulOfClips) {
  auto c = tiny_config();
  MotionVae vae(c);
  // 4 smooth synthetic clips of 24 frames: like motion features, 262-d frames driven by a
  // few underlying signals (here 4 sinusoids per clip mixed by one fixed 4 x 262 basis).
  auto t = torch::linspace(0, 1, 24).view({1, 24, 1});
  auto freq = torch::rand({4, 1, 4}) * 6 + 1, phase = torch::rand({4, 1, 4}) * 6.28;
  auto x = torch::matmul(torch::sin(freq * t * 3.14 + phase), torch::randn({4, 262}) * 0.5);
  auto norm = FeatureNorm::identity(262);
  torch::optim::Adam opt(vae->parameters(), torch::optim::AdamOptions(1e-2));
  double first = 0.0, last = 0.0;
  for (int step = 0; step < 300; ++step) {
    auto out = vae->forward(x, {});
    auto l = vae_loss(out, x, {}, norm, c);
    opt.zero_grad();
    l.reconstruction.add(c.lambda_kl * l.kl).backward();
    opt.step();
    if (step == 0) first = l.reconstruction.item<double>();
    last = l.reconstruction.item<double>();
  }
  RecordProperty("vae_parameters", std::to_string(count_parameters(*vae)));
  EXPECT_LT(last, first / 10.0) << "first " << first << " last " << last;
}

TEST_F(FlowTest, GuidanceIsOneBatchedForwardOfBothBranches) {
  auto c = tiny_config();
  FlowDenoiser d(FlowDenoiserOptions::pflow(c));
  TextEncoder text(c);
  // Give the zero-initialised output layer weights so the branches differ.
  torch::NoGradGuard no_grad;
  d->out->weight.normal_(0, 0.5);
  auto vocab = Vocabulary::build({"a man walks forward"});
  auto cond = text->forward(ids_of(vocab, {"a man walks", "walks"}, c.text_max_len));
  auto uncond = text->empty(2);
  auto z = torch::randn({2, 4, 4}), t = torch::tensor({0.3f, 0.8f}), ds = torch::tensor({0L, 1L});
  auto vc = d->forward(z, t, ds, cond, 1), vu = d->forward(z, t, ds, uncond, 1);
  auto g = d->guided(z, t, ds, cat_conditions(cond, uncond), 3.0, 1);
  EXPECT_LT(max_abs_diff(g, vu + 3.0 * (vc - vu)), 1e-5);
  EXPECT_GT(max_abs_diff(vc, vu), 1e-3);
  // Data-set token and time reach the output.
  EXPECT_GT(max_abs_diff(d->forward(z, t, torch::tensor({1L, 0L}), cond, 1), vc), 1e-4);
  EXPECT_GT(max_abs_diff(d->forward(z, t + 0.1, ds, cond, 1), vc), 1e-4);
  // The coarse level takes its own token count.
  EXPECT_EQ(d->forward(torch::randn({2, 1, 4}), t, ds, cond, 0).sizes(), (std::vector<int64_t>{2, 1, 4}));
  EXPECT_THROW(d->forward(z, t, ds, cond, 0), c10::Error);
}

TEST_F(FlowTest, FlowsSeeTextTokensOnlyWhenConfiguredTo) {
  auto vocab = Vocabulary::build({"a man walks forward", "a man runs"});
  for (bool with_tokens : {false, true}) {
    auto c = tiny_config();
    c.flow_text_tokens = with_tokens;
    FlowDenoiser d(FlowDenoiserOptions::pflow(c));
    TextEncoder text(c);
    torch::NoGradGuard no_grad;
    d->out->weight.normal_(0, 0.5);
    auto cond = text->forward(ids_of(vocab, {"a man walks", "a man runs"}, c.text_max_len));
    auto z = torch::randn({2, 4, 4}), t = torch::tensor({0.3f, 0.8f}), ds = torch::tensor({0L, 1L});
    auto v = d->forward(z, t, ds, cond, 1);
    // Other token features with the same pooled feature.
    TextCondition other_tokens = cond;
    other_tokens.tokens = cond.tokens + torch::randn(cond.tokens.sizes());
    TextCondition other_pooled = cond;
    other_pooled.pooled = cond.pooled + torch::randn(cond.pooled.sizes());
    EXPECT_GT(max_abs_diff(d->forward(z, t, ds, other_pooled, 1), v), 1e-4);
    if (with_tokens) {
      EXPECT_GT(max_abs_diff(d->forward(z, t, ds, other_tokens, 1), v), 1e-4);
      EXPECT_EQ(d->prefix_pos.size(0), 3 + c.text_max_len);
    } else {
      EXPECT_EQ(max_abs_diff(d->forward(z, t, ds, other_tokens, 1), v), 0.0);
      // The sequence is [time, data set, pooled text, latents]: no text-token weights exist.
      EXPECT_EQ(d->prefix_pos.size(0), 3);
      EXPECT_EQ(d->named_parameters().find("text_proj.weight"), nullptr);
    }
  }
}

TEST_F(FlowTest, PFlowTrainingStepReachesTextAndDenoiser) {
  auto c = tiny_config();
  PFlow pflow(c);
  TextEncoder text(c);
  auto vocab = Vocabulary::build({"a man walks forward"});
  auto ids = ids_of(vocab, {"a man walks", "a man"}, c.text_max_len);
  auto z1 = torch::randn({2, 4, 4});
  for (int stage : {0, 1}) {
    auto l = pflow->training_loss(text, ids, z1, torch::tensor({0L, 1L}), stage);
    EXPECT_EQ(l.stage, stage);
    EXPECT_TRUE(std::isfinite(l.loss.item<double>()));
    // Untrained output is zero, so the loss is the mean squared target velocity.
    EXPECT_GT(l.loss.item<double>(), 0.1);
  }
  auto l = pflow->training_loss(text, ids, z1, torch::tensor({0L, 1L}));
  l.loss.backward();
  EXPECT_GT(pflow->denoiser->out->weight.grad().abs().sum().item<double>(), 0.0);
  FlowSampleOptions bad;
  bad.steps = {5};
  EXPECT_THROW(pflow->sample(text->empty(1), torch::zeros({1}, torch::kLong), bad), InvalidArgument);
}

TEST_F(FlowTest, TinyPFlowOverfitsOneLatentAndSamplesDeterministically) {
  auto c = tiny_config();
  c.text_dropout = 0.0;
  PFlow pflow(c);
  TextEncoder text(c);
  auto vocab = Vocabulary::build({"a man walks forward"});
  const int64_t B = 32;
  auto ids = ids_of(vocab, {"a man walks"}, c.text_max_len).expand({B, -1}).contiguous();
  auto target = torch::randn({1, 4, 4});
  auto ds = torch::zeros({B}, torch::kLong);
  std::vector<torch::Tensor> params = pflow->parameters();
  for (auto& p : text->parameters()) params.push_back(p);
  torch::optim::Adam opt(params, torch::optim::AdamOptions(2e-3));
  for (int step = 0; step < 400; ++step) {
    auto l = pflow->training_loss(text, ids, target.expand({B, 4, 4}), ds);
    opt.zero_grad();
    l.loss.backward();
    opt.step();
  }
  torch::NoGradGuard no_grad;
  pflow->eval();
  text->eval();
  auto cond = text->forward(ids.slice(0, 0, 4));
  FlowSampleOptions o;
  o.steps = {10, 10};
  o.guidance = 1.0;
  o.generator = at::detail::createCPUGenerator(5);
  auto z = pflow->sample(cond, torch::zeros({4}, torch::kLong), o);
  const double scale = target.abs().mean().item<double>();
  EXPECT_LT((z - target).abs().mean().item<double>(), 0.2 * scale);
  // RK4 reaches the same point.
  o.method = Integrator::kRk4;
  o.generator = at::detail::createCPUGenerator(5);
  EXPECT_LT((pflow->sample(cond, torch::zeros({4}, torch::kLong), o) - target).abs().mean().item<double>(),
            0.2 * scale);
  // Same seed, same latent; guidance uses the batched pair.
  o.method = Integrator::kEuler;
  o.guidance = 2.0;
  auto pair = cat_conditions(cond, text->empty(4));
  o.generator = at::detail::createCPUGenerator(9);
  auto g1 = pflow->sample(pair, torch::zeros({4}, torch::kLong), o);
  o.generator = at::detail::createCPUGenerator(9);
  EXPECT_TRUE(torch::equal(g1, pflow->sample(pair, torch::zeros({4}, torch::kLong), o)));
}

TEST_F(FlowTest, SFlowPathsStartAtTheContext) {
  auto c = tiny_config();
  SFlow sflow(c);
  TextEncoder text(c);
  auto vocab = Vocabulary::build({"two people shake hands"});
  auto ids = ids_of(vocab, {"two people shake hands", "shake hands"}, c.text_max_len);
  auto prev = torch::randn({2, 3, 4, 4}), W = torch::randn({2, 4, 4});
  auto ds = torch::ones({2}, torch::kLong);
  // Untrained adapter (zero output layer): C is the agent-wise mean of the previous latents.
  auto C = sflow->context(prev);
  EXPECT_LT(max_abs_diff(C, prev.mean(1)), 1e-6);
  // Untrained denoiser predicts 0: L_trans = |W - C|^2 exactly; sampling stays at C.
  auto l = sflow->training_loss(text, ids, prev, W, ds);
  EXPECT_NEAR(l.transformation.item<double>(), torch::mse_loss(W, C).item<double>(), 1e-6);
  EXPECT_NEAR(l.total.item<double>(),
              l.transformation.item<double>() + c.lambda_recon * l.reconstruction.item<double>(), 1e-6);
  EXPECT_GT(l.reconstruction.item<double>(), 0.0);
  FlowSampleOptions o;
  o.steps = {10};
  o.guidance = 1.0;
  EXPECT_LT(max_abs_diff(sflow->sample(prev, text->forward(ids), ds, o), C), 1e-6);
  // Ablations.
  auto no_adapter = c;
  no_adapter.sflow_use_adapter = false;
  no_adapter.sflow_context_recon = false;
  SFlow plain(no_adapter);
  EXPECT_TRUE(torch::equal(plain->context(prev), prev.select(1, 2)));
  EXPECT_EQ(plain->training_loss(text, ids, prev, W, ds).reconstruction.item<double>(), 0.0);
  auto shared_cfg = c;
  shared_cfg.sflow_share_pflow = true;
  PFlow pflow(shared_cfg);
  SFlow shared(shared_cfg, pflow->denoiser);
  EXPECT_EQ(shared->level, shared_cfg.pyramid_stages - 1);
  EXPECT_EQ(count_parameters(*shared), count_parameters(*shared->adapter));
  EXPECT_TRUE(std::isfinite(shared->training_loss(text, ids, prev.select(1, 0).unsqueeze(1), W, ds).total.item<double>()));
  EXPECT_THROW({ SFlow missing_share(shared_cfg); }, InvalidArgument);
}

TEST_F(FlowTest, GroupTokenReachesGroupContextsOnly) {
  auto c = tiny_config();
  EXPECT_EQ(SFlow(c)->denoiser->dataset_embed->weight.size(0), c.num_datasets);
  c.sflow_group_token = true;
  SFlow sflow(c);
  TextEncoder text(c);
  ASSERT_EQ(sflow->denoiser->dataset_embed->weight.size(0), c.num_datasets + 1);
  auto ds = torch::ones({2}, torch::kLong);
  EXPECT_TRUE(torch::equal(sflow->context_tokens(ds, 1), ds));
  EXPECT_TRUE(torch::equal(sflow->context_tokens(ds, 3), torch::full({2}, c.num_datasets, torch::kLong)));
  // A group's second person has a context of one: the pair token, unless the token marks the whole scene.
  EXPECT_TRUE(torch::equal(sflow->context_tokens(ds, 1, /*group_scene=*/true), ds));
  auto by_scene = c;
  by_scene.sflow_group_token_scene = true;
  SFlow scene_sflow(by_scene);
  EXPECT_TRUE(torch::equal(scene_sflow->context_tokens(ds, 1), ds));
  EXPECT_TRUE(torch::equal(scene_sflow->context_tokens(ds, 1, true), torch::full({2}, c.num_datasets, torch::kLong)));
  EXPECT_TRUE(torch::equal(scene_sflow->context_tokens(ds, 3), torch::full({2}, c.num_datasets, torch::kLong)));
  auto vocab = Vocabulary::build({"people stand together"});
  {  // Sampling, without gradients.
    // A trained-looking output layer, so that the velocity depends on the tokens.
    torch::NoGradGuard no_grad;
    sflow->denoiser->out->weight.normal_(0.0, 0.5);
    auto cond = text->forward(ids_of(vocab, {"people stand together", "people stand together"}, c.text_max_len));
    FlowSampleOptions o;
    o.steps = {4};
    o.guidance = 1.0;
    auto pair = torch::randn({2, 1, 4, 4}), group = torch::randn({2, 3, 4, 4});
    auto pair_before = sflow->sample(pair, cond, ds, o), group_before = sflow->sample(group, cond, ds, o);
    // Only the group token moves (not by a constant: the layer norms would remove that).
    sflow->denoiser->dataset_embed->weight[c.num_datasets].add_(torch::randn({c.flow_width}));
    EXPECT_TRUE(torch::equal(sflow->sample(pair, cond, ds, o), pair_before));
    EXPECT_GT(max_abs_diff(sflow->sample(group, cond, ds, o), group_before), 1e-3);
  }
  // Training reaches the group token from a group context, and not from a pair.
  sflow->train();
  auto pair = torch::randn({2, 1, 4, 4}), group = torch::randn({2, 3, 4, 4});
  auto ids = ids_of(vocab, {"people stand together", "people stand together"}, c.text_max_len);
  for (auto& p : sflow->parameters()) p.mutable_grad() = torch::Tensor();
  sflow->training_loss(text, ids, pair, torch::randn({2, 4, 4}), ds).total.backward();
  auto g = sflow->denoiser->dataset_embed->weight.grad();
  EXPECT_EQ(g[c.num_datasets].abs().sum().item<double>(), 0.0);
  sflow->training_loss(text, ids, group, torch::randn({2, 4, 4}), ds).total.backward();
  EXPECT_GT(sflow->denoiser->dataset_embed->weight.grad()[c.num_datasets].abs().sum().item<double>(), 0.0);
  // Marked by scene, a group's second person reaches it too; a pair still does not.
  {
    torch::NoGradGuard no_grad;  // a zero output layer would pass no gradient back to any token
    scene_sflow->denoiser->out->weight.normal_(0.0, 0.5);
  }
  scene_sflow->train();
  scene_sflow->training_loss(text, ids, pair, torch::randn({2, 4, 4}), ds).total.backward();
  EXPECT_EQ(scene_sflow->denoiser->dataset_embed->weight.grad()[c.num_datasets].abs().sum().item<double>(), 0.0);
  scene_sflow->training_loss(text, ids, pair, torch::randn({2, 4, 4}), ds, c10::nullopt, /*group_scene=*/true)
      .total.backward();
  EXPECT_GT(scene_sflow->denoiser->dataset_embed->weight.grad()[c.num_datasets].abs().sum().item<double>(), 0.0);
}

// The start noise draws where a group's next person begins; a pair's second
// person still starts at C itself, whatever the generator.
TEST_F(FlowTest, GroupStartNoiseMovesGroupStartsOnly) {
  auto c = tiny_config();
  c.sflow_group_start_noise = 0.5;
  SFlow sflow(c);
  TextEncoder text(c);
  torch::NoGradGuard no_grad;
  sflow->denoiser->out->weight.normal_(0.0, 0.5);
  auto vocab = Vocabulary::build({"people stand together"});
  auto cond = text->forward(ids_of(vocab, {"people stand together", "people stand together"}, c.text_max_len));
  auto ds = torch::ones({2}, torch::kLong);
  auto pair = torch::randn({2, 1, 4, 4}), group = torch::randn({2, 3, 4, 4});
  auto sample = [&](const torch::Tensor& prev, uint64_t seed) {
    FlowSampleOptions o;
    o.steps = {4};
    o.guidance = 1.0;
    o.generator = at::detail::createCPUGenerator(seed);
    return sflow->sample(prev, cond, ds, o);
  };
  EXPECT_TRUE(torch::equal(sample(pair, 1), sample(pair, 2)));
  EXPECT_TRUE(torch::equal(sample(group, 1), sample(group, 1)));
  EXPECT_GT(max_abs_diff(sample(group, 1), sample(group, 2)), 1e-3);
  // With no noise the group's start is C again: the draw no longer matters.
  sflow->config.sflow_group_start_noise = 0.0;
  EXPECT_TRUE(torch::equal(sample(group, 1), sample(group, 2)));
  c.sflow_group_start_noise = -0.1;
  EXPECT_THROW(c.validate(), InvalidArgument);
}

// S-Flow evaluates both guidance branches before guided_until and, after it,
// the conditional branch plus the guidance difference it last evaluated:
// checked against Euler steps written out by hand from the denoiser itself.
TEST_F(FlowTest, SFlowGuidesTheStartOfItsPathAndHoldsTheLastDifference) {
  auto c = tiny_config();
  SFlow sflow(c);
  TextEncoder text(c);
  torch::NoGradGuard no_grad;
  sflow->denoiser->out->weight.normal_(0.0, 0.5);  // so that the branches differ
  auto vocab = Vocabulary::build({"a person walks up and waves"});
  auto cond = text->forward(ids_of(vocab, {"a person walks up and waves", "waves"}, c.text_max_len));
  auto pair = cat_conditions(cond, text->empty(2));
  auto ds = torch::ones({2}, torch::kLong);
  auto prev = torch::randn({2, 1, 4, 4});
  const double scale = 2.5;
  const int steps = 10;
  auto by_hand = [&](double guided_until) {
    auto x = sflow->context(prev);  // a pair's second person starts at C
    const FlowPrefix conditional = sampling_prefix(sflow->denoiser, ds, cond);
    const FlowPrefix unconditional = sampling_prefix(sflow->denoiser, ds, text->empty(2));
    torch::Tensor difference;
    for (int m = 0; m < steps; ++m) {
      const double t = m * (1.0 / steps);
      auto tb = torch::full({2}, t);
      auto vc = sflow->denoiser->forward(x, tb, conditional, sflow->level);
      if (t < guided_until - 1e-9 || !difference.defined())
        difference = vc - sflow->denoiser->forward(x, tb, unconditional, sflow->level);
      x = x + (1.0 / steps) * (vc + (scale - 1.0) * difference);
    }
    return x;
  };
  FlowSampleOptions o;
  o.steps = {steps};
  o.guidance = scale;
  int evaluations = 0;
  o.after_evaluation = [&] { ++evaluations; };
  auto every_step = sflow->sample(prev, pair, ds, o);
  EXPECT_LT(max_abs_diff(every_step, by_hand(1.0)), 1e-5);
  EXPECT_EQ(evaluations, steps);
  o.guided_until = 0.5;
  evaluations = 0;
  auto first_half = sflow->sample(prev, pair, ds, o);
  EXPECT_LT(max_abs_diff(first_half, by_hand(0.5)), 1e-5);
  EXPECT_EQ(evaluations, steps) << "progress counts every evaluation, guided or not";
  EXPECT_GT(max_abs_diff(first_half, every_step), 1e-4) << "the held difference is not the evaluated one";
  // Even the shortest guided part evaluates both branches once: the first step.
  o.guided_until = 1e-6;
  EXPECT_LT(max_abs_diff(sflow->sample(prev, pair, ds, o), by_hand(1e-6)), 1e-5);
  // At scale 1 only the conditional branch is needed, stacked or not.
  o.guidance = 1.0;
  o.guided_until = 1.0;
  EXPECT_LT(max_abs_diff(sflow->sample(prev, pair, ds, o), sflow->sample(prev, cond, ds, o)), 1e-6);
}

TEST_F(FlowTest, TinySFlowLearnsAFixedOffsetReaction) {
  auto c = tiny_config();
  c.text_dropout = 0.0;
  // Both paths train; at lambda_recon = 1 the context path's irreducible variance (C - eps is
  // not predictable from pure noise) dominates this tiny network's 600 steps.
  c.lambda_recon = 0.1;
  SFlow sflow(c);
  TextEncoder text(c);
  auto vocab = Vocabulary::build({"the second person mirrors the first"});
  const int64_t B = 32;
  auto ids = ids_of(vocab, {"the second person mirrors the first"}, c.text_max_len).expand({B, -1}).contiguous();
  // The reaction lies well away from the context: where W is close to C, the reaction path
  // near t = 1 and the context path (which also ends at C) overlap and L_recon competes with L_trans.
  auto offset = 2.0 * torch::randn({1, 4, 4});
  auto ds = torch::ones({B}, torch::kLong);
  std::vector<torch::Tensor> params = sflow->parameters();
  for (auto& p : text->parameters()) params.push_back(p);
  torch::optim::Adam opt(params, torch::optim::AdamOptions(3e-3));
  for (int step = 0; step < 600; ++step) {
    // Latents of earlier agents sit away from the noise distribution (as motion latents do),
    // so the reaction path and the context path are distinguishable at t = 0.
    auto prev = 2.0 + 0.5 * torch::randn({B, 1, 4, 4});
    auto l = sflow->training_loss(text, ids, prev, prev.squeeze(1) + offset, ds);
    opt.zero_grad();
    l.total.backward();
    opt.step();
  }
  torch::NoGradGuard no_grad;
  sflow->eval();
  auto prev = 2.0 + 0.5 * torch::randn({8, 1, 4, 4});
  FlowSampleOptions o;
  o.steps = {10};
  o.guidance = 1.0;
  auto w = sflow->sample(prev, text->forward(ids.slice(0, 0, 8)), torch::ones({8}, torch::kLong), o);
  auto err = (w - prev.squeeze(1) - offset).abs().mean().item<double>();
  EXPECT_LT(err, 0.15 * offset.abs().mean().item<double>()) << "error " << err;
}

// Inside a scope, linear() runs on the weights packed for oneDNN and gives
// libtorch's result up to rounding, for one row, a scene's 14 or 38, a batch's
// hundreds, 3-d and non-contiguous inputs alike; outside a scope, while
// gradients are recorded and under bf16 autocast it is libtorch's linear itself.
TEST_F(PackedLinearTest, FollowsLibtorchsLinearAndOnlyInsideAScope) {
  torch::nn::Linear layer(256, 768);
  auto packed = PackedWeights::pack(*layer);
  ASSERT_EQ(packed->size(), 1u);
  torch::NoGradGuard no_grad;
  for (const auto& x : {torch::randn({1, 256}), torch::randn({14, 256}), torch::randn({38, 256}),
                        torch::randn({448, 256}), torch::randn({2, 19, 256}), torch::randn({256, 40}).t()}) {
    const auto expected = layer->forward(x);
    PackedWeightsScope scope(packed.get());
    const auto y = linear(*layer, x);
    ASSERT_EQ(y.sizes(), expected.sizes());
    EXPECT_LT(max_abs_diff(y, expected), 1e-4 * expected.abs().max().item<double>()) << x.sizes();
    EXPECT_TRUE(torch::equal(linear(*layer, x), y)) << "the same input, the same bytes";
  }
  const auto x = torch::randn({14, 256});
  EXPECT_TRUE(torch::equal(linear(*layer, x), layer->forward(x))) << "outside a scope";
  PackedWeightsScope scope(packed.get());
  {
    torch::AutoGradMode recording(true);
    EXPECT_TRUE(torch::equal(linear(*layer, x), layer->forward(x))) << "while gradients are recorded";
  }
  {
    PackedWeightsScope none(nullptr);
    EXPECT_TRUE(torch::equal(linear(*layer, x), layer->forward(x))) << "in a scope without weights";
  }
  // The packed copy is taken on first use and kept: the layer's weights must
  // not change afterwards (the Generator never trains its model).
  EXPECT_THROW(linear(*layer, torch::randn({3, 100})), c10::Error) << "a wrong width fails as in libtorch";
  const auto before = linear(*layer, x);
  layer->weight.zero_();
  EXPECT_TRUE(torch::equal(linear(*layer, x), before));
  EXPECT_LT(max_abs_diff(layer->forward(x), layer->bias.expand({14, 768})), 1e-6);
}

// Inside a scope, linear_gelu() is gelu(linear()) in one packed pass.
TEST_F(PackedLinearTest, LinearThenGeluFollowsLibtorch) {
  torch::nn::Linear layer(256, 512);
  auto packed = PackedWeights::pack(*layer);
  torch::NoGradGuard no_grad;
  for (const auto& x : {torch::randn({1, 256}), torch::randn({14, 256}), torch::randn({2, 19, 256})}) {
    const auto expected = torch::gelu(layer->forward(x));
    EXPECT_TRUE(torch::equal(linear_gelu(*layer, x), expected)) << "outside a scope it is libtorch's";
    PackedWeightsScope scope(packed.get());
    const auto y = linear_gelu(*layer, x);
    ASSERT_EQ(y.sizes(), expected.sizes());
    EXPECT_LT(max_abs_diff(y, expected), 1e-5 * expected.abs().max().item<double>()) << x.sizes();
  }
}

// Inside a scope the transformer blocks run generation's own attention and
// layer norm (umf/model/short_sequence_kernels.h); they give libtorch's result
// up to rounding for a single token, a scene's 7 and 19, the VAE's 66 and the
// 200 that run on several threads; with and without padded keys, pre- and
// post-norm, in plain and skip stacks.
TEST_F(PackedLinearTest, GenerationKernelsFollowLibtorchsTransformer) {
  torch::set_num_threads(2);
  for (bool norm_first : {true, false}) {
    TransformerStack stack(TransformerOptions{64, 4, 128, 0.0, norm_first}, 2);
    SkipTransformer skip(TransformerOptions{64, 2, 128, 0.0, norm_first}, 3);
    stack->eval();
    skip->eval();
    auto packed_stack = PackedWeights::pack(*stack);
    auto packed_skip = PackedWeights::pack(*skip);
    torch::NoGradGuard no_grad;
    for (int64_t L : {1, 7, 19, 66, 200}) {
      const auto x = torch::randn({3, L, 64});
      // The second sequence keeps its first key only, the third its first half.
      auto valid = torch::ones({3, L}, torch::kBool);
      valid[1].slice(0, 1).fill_(false);
      valid[2].slice(0, (L + 1) / 2).fill_(false);
      for (const auto& keys : {torch::Tensor(), valid}) {
        const auto expected_stack = stack->forward(x, keys), expected_skip = skip->forward(x, keys);
        torch::Tensor got_stack, got_skip;
        {
          PackedWeightsScope scope(packed_stack.get());
          got_stack = stack->forward(x, keys);
        }
        {
          PackedWeightsScope scope(packed_skip.get());
          got_skip = skip->forward(x, keys);
        }
        const std::string what = "L " + std::to_string(L) + (keys.defined() ? " masked" : "") +
                                 (norm_first ? " pre-norm" : " post-norm");
        EXPECT_LT(max_abs_diff(got_stack, expected_stack), 2e-5 * expected_stack.abs().max().item<double>()) << what;
        EXPECT_LT(max_abs_diff(got_skip, expected_skip), 2e-5 * expected_skip.abs().max().item<double>()) << what;
        PackedWeightsScope scope(packed_stack.get());
        EXPECT_TRUE(torch::equal(stack->forward(x, keys), got_stack)) << what << ": the same input, the same bytes";
      }
    }
  }
  torch::set_num_threads(1);
}

// Attention in sixteen lanes (AVX-512) gives the same bits as in eight, so
// that a generated file does not depend on the CPU's vector width: for a
// scene's 19 tokens, the context adapter's 144 and the VAE's 66 and 200, with
// masked keys, a query whose keys are all masked (NaN in both), and head
// widths of 16, 32 and 64.
TEST(ShortSequenceKernels, AttentionInSixteenLanesIsTheSameBitsAsInEight) {
  if (!attention_has_wide_lanes()) GTEST_SKIP() << "this CPU has no AVX-512";
  torch::manual_seed(7);
  struct Shape {
    int64_t B, L, H, dh;
  };
  for (const Shape& shape : std::vector<Shape>{{2, 19, 2, 64}, {1, 144, 2, 32}, {3, 66, 4, 64}, {2, 200, 4, 16}, {2, 9, 1, 16}}) {
    const auto [B, L, H, dh] = shape;
    const auto qkv = torch::randn({B * L, 3 * H * dh}) * 3.0;
    auto valid = torch::ones({B, L}, torch::kBool);
    valid[0].slice(0, L / 3).fill_(false);
    if (B > 1) valid[1].fill_(false);  // every key masked: NaN, in both widths
    for (bool masked : {false, true}) {
      auto wide = torch::empty({B * L, H * dh}), eight = torch::empty({B * L, H * dh});
      const bool* keys = masked ? valid.data_ptr<bool>() : nullptr;
      attend_short_sequences(qkv.data_ptr<float>(), keys, B, L, H, dh, wide.data_ptr<float>(), true);
      attend_short_sequences(qkv.data_ptr<float>(), keys, B, L, H, dh, eight.data_ptr<float>(), false);
      const std::string what = std::to_string(B) + " x " + std::to_string(L) + ", " + std::to_string(H) + " heads of " +
                               std::to_string(dh) + (masked ? ", masked" : "");
      EXPECT_EQ(std::memcmp(wide.data_ptr<float>(), eight.data_ptr<float>(), wide.numel() * sizeof(float)), 0) << what;
      if (masked && B > 1) EXPECT_TRUE(torch::isnan(wide[L]).all().item<bool>()) << what;
      if (!masked) EXPECT_FALSE(torch::isnan(wide).any().item<bool>()) << what;
    }
  }
}

// A pre-norm stack split between two threads (tensor_parallel_stack.h) gives
// libtorch's result up to rounding, with and without padded keys, and the
// same bytes on one thread, on two, on a new thread's whole machine and on
// several threads at once: the halves and the order of their sums do not
// depend on who runs them.
TEST_F(PackedLinearTest, TensorParallelStackGivesTheSameBytesOnAnyThreadCount) {
  TransformerStack stack(TransformerOptions{64, 4, 128, 0.0, true}, 3);
  stack->eval();
  auto split = TensorParallelStack::split(*stack);
  ASSERT_TRUE(split);
  torch::NoGradGuard no_grad;
  for (auto [B, L] : std::vector<std::pair<int64_t, int64_t>>{{2, 7}, {2, 19}, {5, 13}, {1, 1}}) {
    const auto x = torch::randn({B, L, 64});
    auto valid = torch::ones({B, L}, torch::kBool);
    if (B > 1) valid[1].slice(0, (L + 1) / 2).fill_(false);
    for (const auto& keys : {torch::Tensor(), valid}) {
      const std::string what = std::to_string(B) + " x " + std::to_string(L) + (keys.defined() ? " masked" : "");
      const auto expected = stack->forward(x, keys);
      torch::set_num_threads(1);
      const auto one = split->forward(x, keys);
      torch::set_num_threads(2);
      const auto two = split->forward(x, keys);
      torch::Tensor fresh;
      std::thread([&] {
        torch::NoGradGuard no_grad_here;
        fresh = split->forward(x, keys);
      }).join();
      ASSERT_TRUE(one.defined() && two.defined() && fresh.defined()) << what;
      EXPECT_LT(max_abs_diff(two, expected), 2e-5 * expected.abs().max().item<double>()) << what;
      EXPECT_TRUE(torch::equal(one, two)) << what << ": one thread and two";
      EXPECT_TRUE(torch::equal(fresh, two)) << what << ": a new thread";
    }
  }
  // Several threads running the same split at once (two generators on one
  // model), each on its own team, get the bytes of one alone.
  {
    const auto x = torch::randn({2, 19, 64});
    torch::set_num_threads(2);
    const auto expected = split->forward(x, {});
    std::vector<int> mismatches(4, 0);
    std::vector<std::thread> threads;
    for (int t = 0; t < 4; ++t)
      threads.emplace_back([&, t] {
        torch::NoGradGuard no_grad_here;
        for (int i = 0; i < 25; ++i) mismatches[t] += !torch::equal(split->forward(x, {}), expected);
      });
    for (auto& thread : threads) thread.join();
    EXPECT_EQ(std::accumulate(mismatches.begin(), mismatches.end(), 0), 0) << "threads at once";
  }
  EXPECT_THROW(split->forward(torch::randn({2, 7, 64}), torch::ones({2, 6}, torch::kBool)), c10::Error)
      << "a key mask of the wrong size";
  EXPECT_FALSE(split->forward(torch::randn({2, 7, 32}), {}).defined()) << "another width is not this stack's";
  torch::set_num_threads(1);
  // Post-norm blocks, an odd number of heads and heads narrower than 8 cannot be split.
  EXPECT_FALSE(TensorParallelStack::split(*TransformerStack(TransformerOptions{64, 4, 128, 0.0, false}, 2)));
  EXPECT_FALSE(TensorParallelStack::split(*TransformerStack(TransformerOptions{48, 3, 96, 0.0, true}, 2)));
  EXPECT_FALSE(TensorParallelStack::split(*TransformerStack(TransformerOptions{32, 8, 64, 0.0, true}, 2)));
}

// The split runs only where the stack is evaluated: a stack training with
// dropout keeps libtorch's blocks, so that the dropout still happens.
TEST_F(PackedLinearTest, TensorParallelStackLeavesDropoutToTraining) {
  TransformerStack stack(TransformerOptions{64, 4, 128, 0.5, true}, 2);
  auto packed = PackedWeights::pack(*stack);
  ASSERT_TRUE(packed->find(stack.get()));
  torch::NoGradGuard no_grad;
  PackedWeightsScope scope(packed.get());
  const auto x = torch::randn({2, 7, 64});
  stack->train();
  EXPECT_FALSE(tensor_parallel_forward(*stack, x, {}).defined());
  EXPECT_FALSE(torch::equal(stack->forward(x, {}), stack->forward(x, {}))) << "dropout draws anew";
  stack->eval();
  EXPECT_TRUE(tensor_parallel_forward(*stack, x, {}).defined());
  EXPECT_TRUE(torch::equal(stack->forward(x, {}), stack->forward(x, {})));
}

// Threads that share packed layers, and threads that come and go (each binds
// its own arguments), get the same bytes as one thread alone.
TEST_F(PackedLinearTest, PackedLayersServeSeveralThreadsAtOnce) {
  torch::nn::Linear layer(64, 96);
  auto packed = PackedWeights::pack(*layer);
  const auto x = torch::randn({14, 64});
  torch::Tensor expected;
  // On a thread of its own, as the others: a new thread's OpenMP team is as
  // large as the machine, not the test's one thread.
  std::thread([&] {
    torch::NoGradGuard no_grad;
    PackedWeightsScope scope(packed.get());
    expected = linear(*layer, x);
  }).join();
  std::vector<int> mismatches(40, 0);
  for (int round = 0; round < 5; ++round) {
    std::vector<std::thread> threads;
    for (int t = 0; t < 8; ++t)
      threads.emplace_back([&, slot = round * 8 + t] {
        torch::NoGradGuard no_grad;
        PackedWeightsScope scope(packed.get());
        for (int i = 0; i < 20; ++i) mismatches[slot] += !torch::equal(linear(*layer, x), expected);
      });
    for (auto& thread : threads) thread.join();
  }
  EXPECT_EQ(std::accumulate(mismatches.begin(), mismatches.end(), 0), 0);
}
