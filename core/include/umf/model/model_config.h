// Every size of the UMF model in one place: the motion VAE, the text encoder,
// the P-Flow and S-Flow denoisers, the pyramid and the sampling budgets. A
// model file stores this struct (as JSON), so one code path builds the small
// embedded default and a paper-sized model alike.
//
// Torch-free: the CLI and the loaders may include it without pulling libtorch.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

namespace umf {

struct UmfConfig {
  // ---- motion representation
  int feature_dim = 262;      // InterHuman per-person layout
  float fps = 30.0f;
  int max_frames = 300;       // longest clip the positional encodings cover
  // true: the VAE reads and writes each person's rows in the root-relative
  // view (umf/core/features.h, to_root_relative), where a leg's swing around
  // the pelvis is not drowned by metres of travel; the 262-d rows in and out
  // of the model stay global. false in both presets and in files written
  // before this field.
  bool root_relative_positions = false;

  // ---- motion VAE (skip transformer, multi-token latent, latent adapter)
  int vae_hidden = 256;
  int vae_layers = 5;         // odd: (L-1)/2 in-blocks, 1 middle, (L-1)/2 out-blocks
  int vae_heads = 4;
  int vae_ff = 512;
  bool vae_norm_first = true; // pre-norm blocks; false = post-norm as MLD
  double vae_dropout = 0.1;
  int vae_frame_patch = 1;    // consecutive frames per VAE token (1 = one token per frame)
  int latent_tokens = 16;     // p, laid out as a square grid (16 = 4 x 4)
  int latent_dim = 32;        // r
  double lambda_kl = 1e-4;
  double lambda_velocity = 1.0;   // L1, metres per frame
  double lambda_foot = 1.0;       // L1, metres per frame, planted feet
  double lambda_bone = 1.0;       // L1, metres
  double lambda_pose = 0.0;       // L1, metres, joints relative to the pelvis (not in the paper)

  // ---- text encoder (word-level, trained by the project)
  int vocab_size = 2048;
  int text_width = 256;
  int text_layers = 2;
  int text_heads = 4;
  int text_ff = 512;
  int text_max_len = 32;      // tokens including BOS and EOS

  // ---- flow denoisers (P-Flow and S-Flow share the family, not the weights)
  int flow_width = 256;
  int pflow_layers = 7;
  int sflow_layers = 7;
  int flow_heads = 4;
  int flow_ff = 512;
  double flow_dropout = 0.0;
  int num_datasets = 2;       // data-set token: 0 single-person, 1 multi-person
  int adapter_width = 128;    // S-Flow context adapter
  int adapter_layers = 2;
  int adapter_heads = 4;
  int max_agents = 16;        // agent-index embedding of the context adapter
  // false: the flows see the prompt as its one pooled token, as the official
  // code does, so a low-resolution pyramid step costs about a third of a
  // full one; true: every text token enters the flow sequence too (the
  // layout of model files written before this field existed).
  bool flow_text_tokens = false;

  // ---- pyramid (P-Flow)
  int pyramid_stages = 2;     // K; 1 = plain rectified flow
  double gamma = -0.2;        // off-diagonal correlation of the jump noise

  // ---- training
  double text_dropout = 0.1;  // classifier-free guidance
  double lambda_recon = 1.0;  // S-Flow context-reconstruction weight

  // ---- ablations (paper Table 5)
  bool sflow_context_recon = true;  // false: L_trans only
  bool sflow_use_adapter = true;    // false: C is the previous agent's latent itself
  bool sflow_share_pflow = false;   // true: S-Flow runs P-Flow's transformer
  // true: S-Flow gets one more data-set token, used whenever two or more
  // earlier people are its context (groups), so that what it learns from
  // group scenes does not pull a pair's second person along (false in files
  // written before this field existed).
  bool sflow_group_token = false;
  // true (with sflow_group_token): the group token also marks a group
  // scene's second person, whose context is one person, as it marks every
  // later one; pairs alone see the pair token. Generation knows a scene of
  // three or more from the number of people asked for (false in files
  // written before this field existed).
  bool sflow_group_token_scene = false;
  // Standard deviation of noise added to S-Flow's start C for contexts of two
  // or more people (training and sampling alike), so that the draw picks
  // which side of the group the next person takes (0: start at C itself).
  double sflow_group_start_noise = 0.0;

  // ---- sampling defaults
  std::vector<int> pflow_steps = {45, 5};  // per stage, lowest resolution first
  int sflow_steps = 10;
  double guidance = 3.0;

  // Side of the latent token grid (4 for p = 16).
  int grid_side() const;
  // Throws InvalidArgument naming the first inconsistent field, or a size
  // past the sane limits of check_limits().
  void validate() const;
  void check_limits() const;
  // A lower bound on the parameters the configuration builds (the weight
  // matrices of its transformer stacks and the word embedding): a model file
  // holding fewer is refused before anything is built.
  int64_t min_parameters() const;

  // Sized so that all stages train on 2 CPU cores in under 2 hours.
  static UmfConfig default_small();
  // The official code's sizes (DESIGN section 5).
  static UmfConfig paper();
};

void to_json(nlohmann::json& j, const UmfConfig& c);
// Every field must be present (flow_text_tokens, added later, defaults to
// true when absent); throws nlohmann::json::exception otherwise.
void from_json(const nlohmann::json& j, UmfConfig& c);

}  // namespace umf
