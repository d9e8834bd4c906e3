// The evaluator's networks and its motion preprocessing, shared by embedding
// (evaluator.cpp) and training (evaluator_train.cpp). Private to core/src/eval.
#pragma once

#include <string>
#include <vector>

#include <nlohmann/json.hpp>
#include <torch/torch.h>

#include "umf/eval/evaluator.h"
#include "umf/model/transformer.h"
#include "umf/model/vocabulary.h"

namespace umf {

// Per person and frame: pelvis position (3), joints relative to the pelvis
// (21 x 3), joint velocities in m/s (22 x 3).
constexpr int kEvaluatorFrameFeatures = 3 + 21 * 3 + 22 * 3;

// One scene as motion tokens: [people, tokens, frame_patch * features].
torch::Tensor evaluator_motion_tokens(const PeopleMotion& people, const EvaluatorConfig& config);

struct EvaluatorNetImpl : torch::nn::Module {
  explicit EvaluatorNetImpl(const EvaluatorConfig& config);

  // scenes: each [people, tokens, patch * features] -> [B, embed_dim], unit rows.
  torch::Tensor embed_motion(const std::vector<torch::Tensor>& scenes);
  // ids: [B, L] token ids, 0 = padding -> [B, embed_dim], unit rows.
  torch::Tensor embed_text(const torch::Tensor& ids);

  EvaluatorConfig config;
  torch::nn::Linear motion_in{nullptr}, motion_out{nullptr}, text_out{nullptr};
  torch::nn::Embedding person_embed{nullptr}, word_embed{nullptr};
  torch::Tensor time_pos, text_pos, cls;
  TransformerStack motion_stack{nullptr}, text_stack{nullptr};
};
TORCH_MODULE(EvaluatorNet);

// Caption -> padded id rows, with the evaluator's own vocabulary.
torch::Tensor evaluator_text_ids(const Vocabulary& vocabulary, const std::vector<std::string>& captions, int max_len);

// The evaluator file: weights plus "umf_evaluator_format" and a JSON string
// with the configuration and vocabulary. Writes atomically.
void save_evaluator(const std::string& path, EvaluatorNet& net, const Vocabulary& vocabulary,
                    const nlohmann::json& training);
struct LoadedEvaluator {
  EvaluatorNet net{nullptr};
  Vocabulary vocabulary;
  nlohmann::json training;
};
LoadedEvaluator load_evaluator(const std::string& path);

void to_json(nlohmann::json& j, const EvaluatorConfig& c);
void from_json(const nlohmann::json& j, EvaluatorConfig& c);

}  // namespace umf
