#include "umf/model/model_config.h"

#include <cmath>

#include "umf/core/error.h"

namespace umf {

// Every serialised field, in one list, so that writing and reading cannot drift apart.
#define UMF_CONFIG_FIELDS(X)                                                              \
  X(feature_dim) X(fps) X(max_frames) X(root_relative_positions) X(vae_hidden) X(vae_layers) X(vae_heads) X(vae_ff)  \
  X(vae_norm_first) X(vae_dropout) X(vae_frame_patch) X(latent_tokens) X(latent_dim) X(lambda_kl)            \
  X(lambda_velocity) X(lambda_foot) X(lambda_bone) X(lambda_pose) X(vocab_size) X(text_width)            \
  X(text_layers) X(text_heads) X(text_ff) X(text_max_len) X(flow_width) X(pflow_layers)   \
  X(sflow_layers) X(flow_heads) X(flow_ff) X(flow_dropout) X(num_datasets)                \
  X(adapter_width) X(adapter_layers) X(adapter_heads) X(max_agents) X(pyramid_stages)     \
  X(gamma) X(text_dropout) X(lambda_recon) X(sflow_context_recon) X(sflow_use_adapter)    \
  X(sflow_share_pflow) X(sflow_group_token) X(sflow_group_token_scene) X(sflow_group_start_noise) \
  X(flow_text_tokens) X(pflow_steps) X(sflow_steps) X(guidance)

void to_json(nlohmann::json& j, const UmfConfig& c) {
  j = nlohmann::json::object();
#define UMF_WRITE(f) j[#f] = c.f;
  UMF_CONFIG_FIELDS(UMF_WRITE)
#undef UMF_WRITE
}

void from_json(const nlohmann::json& j, UmfConfig& c) {
  // Files written before flow_text_tokens existed fed every text token to the flows.
  nlohmann::json filled = j;
  if (filled.is_object() && !filled.contains("flow_text_tokens")) filled["flow_text_tokens"] = true;
  // Files written before lambda_pose existed were trained without it.
  if (filled.is_object() && !filled.contains("lambda_pose")) filled["lambda_pose"] = 0.0;
  // Files written before sflow_group_token existed had one S-Flow token for every context.
  if (filled.is_object() && !filled.contains("sflow_group_token")) filled["sflow_group_token"] = false;
  if (filled.is_object() && !filled.contains("sflow_group_start_noise")) filled["sflow_group_start_noise"] = 0.0;
  if (filled.is_object() && !filled.contains("sflow_group_token_scene")) filled["sflow_group_token_scene"] = false;
  if (filled.is_object() && !filled.contains("root_relative_positions")) filled["root_relative_positions"] = false;
#define UMF_READ(f) filled.at(#f).get_to(c.f);
  UMF_CONFIG_FIELDS(UMF_READ)
#undef UMF_READ
}

int UmfConfig::grid_side() const {
  int side = static_cast<int>(std::lround(std::sqrt(static_cast<double>(latent_tokens))));
  return side * side == latent_tokens ? side : -1;
}

namespace {
void require(bool ok, const std::string& what) {
  if (!ok) throw InvalidArgument("model configuration: " + what);
}
}  // namespace

void UmfConfig::validate() const {
  require(feature_dim > 0, "feature_dim must be positive");
  require(fps > 0.0f, "fps must be positive");
  require(max_frames >= 2, "max_frames must be at least 2");
  require(vae_layers >= 1 && vae_layers % 2 == 1, "vae_layers must be odd (in-blocks, middle, out-blocks)");
  require(vae_heads > 0 && vae_hidden % vae_heads == 0, "vae_hidden must be divisible by vae_heads");
  require(latent_tokens > 0 && grid_side() > 0, "latent_tokens must be a square number (a token grid)");
  require(latent_dim > 0, "latent_dim must be positive");
  require(vocab_size >= 4, "vocab_size must hold at least the 4 special tokens");
  require(text_heads > 0 && text_width % text_heads == 0, "text_width must be divisible by text_heads");
  require(text_max_len >= 2, "text_max_len must hold BOS and EOS");
  require(flow_heads > 0 && flow_width % flow_heads == 0, "flow_width must be divisible by flow_heads");
  require(flow_width % 2 == 0, "flow_width must be even (sinusoidal time embedding)");
  require(pflow_layers >= 1 && sflow_layers >= 1 && text_layers >= 1 && adapter_layers >= 1,
          "every transformer needs at least one layer");
  require(adapter_heads > 0 && adapter_width % adapter_heads == 0, "adapter_width must be divisible by adapter_heads");
  require(num_datasets >= 1 && max_agents >= 2, "num_datasets >= 1 and max_agents >= 2");
  require(!(sflow_group_token && sflow_share_pflow),
          "sflow_group_token needs S-Flow's own transformer (sflow_share_pflow is set)");
  require(!sflow_group_token_scene || sflow_group_token, "sflow_group_token_scene needs sflow_group_token");
  require(sflow_group_start_noise >= 0.0 && std::isfinite(sflow_group_start_noise),
          "sflow_group_start_noise must be 0 or more");
  require(pyramid_stages >= 1, "pyramid_stages must be at least 1");
  require(vae_frame_patch >= 1 && vae_frame_patch <= 16, "vae_frame_patch must lie in [1, 16]");
  require(grid_side() % (1 << (pyramid_stages - 1)) == 0,
          "the token grid side must be divisible by 2^(pyramid_stages - 1)");
  require(gamma < 0.0 && gamma > -1.0 / 3.0, "gamma must lie in (-1/3, 0) so the jump covariance is positive definite");
  require(static_cast<int>(pflow_steps.size()) == pyramid_stages, "pflow_steps needs one budget per pyramid stage");
  for (int s : pflow_steps) require(s >= 1, "every pyramid stage needs at least one step");
  require(sflow_steps >= 1, "sflow_steps must be at least 1");
  require(text_dropout >= 0.0 && text_dropout < 1.0, "text_dropout must lie in [0, 1)");
  check_limits();
}

void UmfConfig::check_limits() const {
  // Far past any model this project trains, near enough that a hostile file
  // cannot make the loader build terabytes of weights.
  for (int w : {vae_hidden, text_width, flow_width, adapter_width}) require(w <= 8192, "a width above 8192");
  for (int f : {vae_ff, text_ff, flow_ff}) require(f <= 65536, "a feed-forward width above 65536");
  for (int l : {vae_layers, text_layers, pflow_layers, sflow_layers, adapter_layers})
    require(l <= 256, "more than 256 layers in one stack");
  require(feature_dim <= 4096 && latent_tokens <= 4096 && latent_dim <= 8192, "a feature or latent size above 4096");
  require(vocab_size <= 4'000'000 && text_max_len <= 4096, "a vocabulary above 4 M words or a text above 4096 tokens");
  require(max_frames <= 100000 && max_agents <= 1024 && num_datasets <= 64, "frames, agents or data sets past the limits");
  require(pyramid_stages <= 8 && sflow_steps <= 100000, "more than 8 pyramid stages or 100,000 steps");
  for (int s : pflow_steps) require(s <= 100000, "more than 100,000 steps in a pyramid stage");
  require(std::isfinite(fps) && fps <= 1000.0f, "fps above 1000");
  require(std::isfinite(guidance) && std::fabs(guidance) <= 100.0, "guidance beyond 100");
}

int64_t UmfConfig::min_parameters() const {
  auto stack = [](int64_t layers, int64_t width, int64_t ff) { return layers * (4 * width * width + 2 * width * ff); };
  int64_t n = int64_t{vocab_size} * text_width + stack(text_layers, text_width, text_ff);
  n += stack(vae_layers, vae_hidden, vae_ff) + stack(pflow_layers, flow_width, flow_ff);
  if (!sflow_share_pflow) n += stack(sflow_layers, flow_width, flow_ff);
  return n;
}

UmfConfig UmfConfig::default_small() {
  // CPU budget: 20 fps (HumanML3D's own rate) and 4 frames per VAE token cut
  // the VAE's sequence to a fifth of 30 fps frame-per-token for 10 s clips.
  UmfConfig c;
  c.fps = 20.0f;
  c.max_frames = 200;
  c.vae_frame_patch = 4;
  // root_relative_positions stays false: it gives a walk's swing ten times
  // its share of the normalised variance, yet the VAE still decodes walks
  // with the legs together, and the pelvis trajectory 4-6x worse
  // (docs/RESULTS.md, "Motion as a viewer sees it").
  // A lighter context-reconstruction term lets the reaction path dominate:
  // with 1.0 each further person landed closer to the earlier ones
  // (docs/RESULTS.md, "A lower lambda_recon places people better").
  c.lambda_recon = 0.25;
  // The geometric terms are L1 in metres: at weight 1 their gradient on the
  // normalised output outweighs the reconstruction's and the VAE settles on
  // the mean pose (no raised hands, no jumps; docs/RESULTS.md, "Why gestures
  // and jumps fail"). At 0.01 the VAE learns the poses.
  c.lambda_velocity = 0.01;
  c.lambda_foot = 0.01;
  c.lambda_bone = 0.01;
  return c;
}

UmfConfig UmfConfig::paper() {
  UmfConfig c;
  c.vae_hidden = 512;
  c.vae_layers = 9;
  c.vae_heads = 4;
  c.vae_ff = 1024;
  c.vae_norm_first = false;
  c.latent_tokens = 16;
  c.latent_dim = 64;
  c.vocab_size = 8192;
  c.text_width = 768;
  c.text_layers = 2;
  c.text_heads = 8;
  c.text_ff = 2048;
  c.text_max_len = 77;
  c.flow_width = 512;
  c.pflow_layers = 13;
  c.sflow_layers = 13;
  c.flow_heads = 4;
  c.flow_ff = 1024;
  c.adapter_width = 512;
  c.adapter_heads = 4;
  return c;
}

}  // namespace umf
