#include "umf/model/text_encoder.h"

#include "umf/core/error.h"

namespace umf {

TextCondition cat_conditions(const TextCondition& a, const TextCondition& b) {
  // a.tokens: [Ba, La, d], b.tokens: [Bb, Lb, d] -> [Ba + Bb, max(La, Lb), d]
  const int64_t L = std::max(a.tokens.size(1), b.tokens.size(1));
  auto pad = [L](const TextCondition& c) {
    const int64_t extra = L - c.tokens.size(1);
    if (extra == 0) return std::make_pair(c.tokens, c.valid);
    return std::make_pair(torch::constant_pad_nd(c.tokens, {0, 0, 0, extra}),
                          torch::constant_pad_nd(c.valid, {0, extra}, 0));
  };
  auto [ta, va] = pad(a);
  auto [tb, vb] = pad(b);
  return {torch::cat({ta, tb}), torch::cat({va, vb}), torch::cat({a.pooled, b.pooled})};
}

torch::Tensor batch_token_ids(const std::vector<std::vector<int64_t>>& ids) {
  size_t L = 0;
  for (const auto& v : ids) L = std::max(L, v.size());
  auto out = torch::full({static_cast<int64_t>(ids.size()), static_cast<int64_t>(L)}, Vocabulary::kPad, torch::kLong);
  auto acc = out.accessor<int64_t, 2>();
  for (size_t b = 0; b < ids.size(); ++b)
    for (size_t i = 0; i < ids[b].size(); ++i) acc[b][i] = ids[b][i];
  return out;
}

TextEncoderImpl::TextEncoderImpl(const UmfConfig& c) : width(c.text_width), max_len(c.text_max_len) {
  embed = register_module("embed", torch::nn::Embedding(c.vocab_size, c.text_width));
  pos = register_parameter("pos", torch::randn({c.text_max_len, c.text_width}) * 0.02);
  TransformerOptions o{c.text_width, c.text_heads, c.text_ff, 0.0, true};
  stack = register_module("stack", TransformerStack(o, c.text_layers));
  pool = register_module("pool", torch::nn::Linear(c.text_width, c.text_width));
  null_token = register_parameter("null_token", torch::randn({1, 1, c.text_width}) * 0.02);
  null_pooled = register_parameter("null_pooled", torch::randn({1, c.text_width}) * 0.02);
  torch::NoGradGuard no_grad;
  embed->weight.normal_(0.0, 0.02);
}

TextCondition TextEncoderImpl::forward(const torch::Tensor& ids) {
  // ids: [B, L] -> h: [B, L, d]
  TORCH_CHECK(ids.dim() == 2, "text ids must be [B, L]");
  if (ids.size(1) > max_len) throw InvalidArgument("text encoder: prompt has " + std::to_string(ids.size(1)) +
                                                   " tokens, the model holds " + std::to_string(max_len));
  const int64_t L = ids.size(1);
  auto valid = ids.ne(Vocabulary::kPad);
  auto h = embed->forward(ids) + pos.slice(0, 0, L).unsqueeze(0);
  h = stack->forward(h, valid);
  // pooled at EOS (the last real token when a prompt has no EOS): [B, d]
  auto is_eos = ids.eq(Vocabulary::kEos);
  auto last_valid = valid.to(torch::kLong).sum(1).sub(1).clamp_min(0);
  auto eos_index = torch::where(is_eos.any(1), is_eos.to(torch::kLong).argmax(1), last_valid);
  auto pooled = h.gather(1, eos_index.view({-1, 1, 1}).expand({-1, 1, h.size(2)})).squeeze(1);
  return {h, valid, pool->forward(pooled)};
}

TextCondition TextEncoderImpl::empty(int64_t batch) {
  // -> tokens [B, 1, d], valid [B, 1], pooled [B, d]
  return {null_token.expand({batch, 1, width}), torch::ones({batch, 1}, torch::kBool),
          null_pooled.expand({batch, width})};
}

TextCondition TextEncoderImpl::drop(const TextCondition& cond, double p, c10::optional<at::Generator> gen) {
  // cond.tokens: [B, L, d]; a dropped sample keeps the null token at 0 and masks the rest.
  const int64_t B = cond.batch(), L = cond.tokens.size(1);
  if (p <= 0.0) return cond;
  auto dropped = torch::rand({B}, gen, torch::kFloat).lt(p);
  auto null_tokens = torch::constant_pad_nd(null_token.expand({B, 1, width}), {0, 0, 0, L - 1});
  auto null_valid = torch::zeros({B, L}, torch::kBool);
  null_valid.select(1, 0).fill_(true);
  auto d3 = dropped.view({B, 1, 1}), d2 = dropped.view({B, 1});
  return {torch::where(d3, null_tokens, cond.tokens), torch::where(d2, null_valid, cond.valid),
          torch::where(d2, null_pooled.expand({B, width}), cond.pooled)};
}

}  // namespace umf
