#include "umf/model/tensor_parallel_stack.h"

#include <omp.h>

#include <algorithm>
#include <atomic>
#include <exception>

#include "packed_linear_kernel.h"
#include "umf/model/short_sequence_kernels.h"

namespace umf {
namespace {

constexpr int kHalves = 2;

// Past this many rows on more than two threads, oneDNN's own threading of
// each product uses them all and wins.
constexpr int64_t kRowsForTwoThreadsOnly = 64;

// Rows [begin, end) of `count` for part `part` of `parts`.
std::pair<int64_t, int64_t> share_of(int64_t count, int part, int parts) {
  return {count * part / parts, count * (part + 1) / parts};
}

}  // namespace

// One half of a block: its products, packed. qkv: the q, k and v columns of
// its heads (laid out as the attention kernel reads a qkv row, for its heads
// alone); out: the output projection's columns that read its heads, no bias;
// ff1: its units, with bias and GELU; ff2: the columns that read its units,
// no bias. The two biases left out are added once, with the partial sums.
struct TensorParallelStack::Block {
  struct Half {
    std::unique_ptr<PackedLinear> qkv, out, ff1, ff2;
  };
  Half halves[kHalves];
  torch::Tensor gamma1, beta1, gamma2, beta2, out_bias, ff2_bias;
  double eps1 = 1e-5, eps2 = 1e-5;
};

TensorParallelStack::~TensorParallelStack() = default;

std::unique_ptr<TensorParallelStack> TensorParallelStack::split(TransformerStackImpl& stack) {
  if (stack.blocks->size() == 0) return nullptr;
  std::unique_ptr<TensorParallelStack> s(new TensorParallelStack());
  const auto& first = *stack.blocks[0]->as<TransformerBlock>();
  s->width_ = first.options.width;
  s->heads_ = first.options.heads;
  s->ff_ = first.options.ff;
  const int64_t d = s->width_, H = s->heads_, F = s->ff_;
  if (H % kHalves != 0 || F % kHalves != 0 || d % H != 0 || (d / H) % 8 != 0) return nullptr;
  auto affine = [&](const torch::nn::LayerNormImpl& n) {
    return n.options.elementwise_affine() && n.options.normalized_shape() == std::vector<int64_t>{d} &&
           n.weight.scalar_type() == torch::kFloat;
  };
  if (!affine(*stack.norm)) return nullptr;
  torch::NoGradGuard no_grad;
  auto copy = [](const torch::Tensor& t) { return t.detach().contiguous().clone(); };
  for (size_t l = 0; l < stack.blocks->size(); ++l) {
    const auto* block_module = stack.blocks[l]->as<TransformerBlock>();
    if (!block_module) return nullptr;
    const auto& b = *block_module;
    auto usable = [](const torch::nn::Linear& layer) {
      return layer->weight.scalar_type() == torch::kFloat && layer->bias.defined();
    };
    if (!b.options.norm_first || b.options.width != d || b.options.heads != H || b.attn->heads != H ||
        b.options.ff != F || !affine(*b.norm1) || !affine(*b.norm2) || !usable(b.attn->qkv) || !usable(b.attn->out) ||
        !usable(b.ff1) || !usable(b.ff2))
      return nullptr;
    Block block;
    const int64_t dh = d / kHalves, fh = F / kHalves;
    for (int h = 0; h < kHalves; ++h) {
      // The qkv rows are [q | k | v], each H heads of d / H: this half's heads in each third.
      std::vector<torch::Tensor> w, bias;
      for (int third = 0; third < 3; ++third) {
        w.push_back(b.attn->qkv->weight.slice(0, third * d + h * dh, third * d + (h + 1) * dh));
        bias.push_back(b.attn->qkv->bias.slice(0, third * d + h * dh, third * d + (h + 1) * dh));
      }
      auto& half = block.halves[h];
      half.qkv = std::make_unique<PackedLinear>(copy(torch::cat(w)), copy(torch::cat(bias)));
      half.out = std::make_unique<PackedLinear>(copy(b.attn->out->weight.slice(1, h * dh, (h + 1) * dh)), torch::Tensor());
      half.ff1 = std::make_unique<PackedLinear>(copy(b.ff1->weight.slice(0, h * fh, (h + 1) * fh)),
                                                copy(b.ff1->bias.slice(0, h * fh, (h + 1) * fh)));
      half.ff2 = std::make_unique<PackedLinear>(copy(b.ff2->weight.slice(1, h * fh, (h + 1) * fh)), torch::Tensor());
    }
    block.gamma1 = copy(b.norm1->weight);
    block.beta1 = copy(b.norm1->bias);
    block.gamma2 = copy(b.norm2->weight);
    block.beta2 = copy(b.norm2->bias);
    block.eps1 = b.norm1->options.eps();
    block.eps2 = b.norm2->options.eps();
    block.out_bias = copy(b.attn->out->bias);
    block.ff2_bias = copy(b.ff2->bias);
    s->blocks_.push_back(std::move(block));
  }
  s->final_gamma_ = copy(stack.norm->weight);
  s->final_beta_ = copy(stack.norm->bias);
  s->final_eps_ = stack.norm->options.eps();
  return s;
}

namespace {

// One thread's residual stream and its layer-normed copy.
struct ThreadRows {
  std::vector<float> x, h, normed;
};
// One half's products in flight.
struct HalfRows {
  std::vector<float> qkv, attended, units;
};

// out = residual + ((first + second) + bias), row by row: in this order on
// both threads, so that both keep the same residual stream to the bit.
void add_partial_sums(const float* residual, const float* first, const float* second, const float* bias, int64_t rows,
                      int64_t width, float* out) {
  for (int64_t r = 0; r < rows; ++r)
    for (int64_t c = 0; c < width; ++c) {
      const int64_t i = r * width + c;
      out[i] = residual[i] + ((first[i] + second[i]) + bias[c]);
    }
}

}  // namespace

torch::Tensor TensorParallelStack::forward(const torch::Tensor& x, const torch::Tensor& key_valid) const {
  if (x.dim() != 3 || x.size(2) != width_ || x.scalar_type() != torch::kFloat || !x.device().is_cpu() || x.numel() == 0)
    return {};
  const int64_t B = x.size(0), L = x.size(1), rows = B * L, d = width_, F = ff_;
  const int threads = omp_in_parallel() ? 1 : std::max(1, at::get_num_threads());
  if (threads > kHalves && rows > kRowsForTwoThreadsOnly) return {};
  // Every primitive is made here, before the threads start, so that the team
  // only runs them; once per row count, not at every step.
  {
    std::lock_guard<std::mutex> lock(prepared_mutex_);
    if (!prepared_rows_.count(rows)) {
      for (const Block& block : blocks_)
        for (const auto& half : block.halves)
          if (!half.qkv->prepare(rows, false) || !half.out->prepare(rows, false) || !half.ff1->prepare(rows, true) ||
              !half.ff2->prepare(rows, false))
            return {};
      prepared_rows_.insert(rows);
    }
  }
  const auto input = x.contiguous();
  torch::Tensor valid;
  if (key_valid.defined()) {
    TORCH_CHECK(key_valid.numel() == rows, "tensor-parallel stack: the key mask does not fit");
    valid = key_valid.to(torch::kBool).contiguous();
  }
  auto y = torch::empty({B, L, d}, input.options());

  // The calling thread's scratch, kept between calls: fresh memory each step
  // costs page faults (docs/RESULTS.md, "A further person's own costs").
  // Inside the parallel region a thread_local names the running thread's
  // own copy: the team works through these references to the caller's.
  thread_local std::vector<ThreadRows> callers_thread_rows(kHalves);
  thread_local std::vector<HalfRows> callers_half_rows(kHalves);
  thread_local std::vector<float> callers_partial;  // [2 meetings][2 halves][rows, d]
  std::vector<ThreadRows>& thread_rows = callers_thread_rows;
  std::vector<HalfRows>& half_rows = callers_half_rows;
  std::vector<float>& partial = callers_partial;
  const int team = std::min(threads, kHalves);
  for (int t = 0; t < team; ++t) {
    thread_rows[t].x.resize(rows * d);
    thread_rows[t].h.resize(rows * d);
    thread_rows[t].normed.resize(rows * d);
  }
  for (auto& h : half_rows) {
    h.qkv.resize(rows * 3 * d / kHalves);
    h.attended.resize(rows * d / kHalves);
    h.units.resize(rows * F / kHalves);
  }
  partial.resize(2 * kHalves * rows * d);

  const float* in = input.data_ptr<float>();
  const bool* mask = valid.defined() ? valid.data_ptr<bool>() : nullptr;
  float* out = y.data_ptr<float>();
  float* sums = partial.data();
  auto partial_of = [&](int meeting, int half) { return sums + (meeting * kHalves + half) * rows * d; };
  std::atomic<bool> failed(false);
  std::exception_ptr error;
  // A thread that fails goes on to every barrier without working, so that the other is not left waiting.
  auto guarded = [&](const auto& work) {
    if (failed.load(std::memory_order_relaxed)) return;
    try {
      work();
    } catch (...) {
#pragma omp critical(umf_tensor_parallel_error)
      if (!error) error = std::current_exception();
      failed = true;
    }
  };

#pragma omp parallel num_threads(team)
  {
    const int t = omp_get_thread_num(), n = omp_get_num_threads();
    ThreadRows& mine = thread_rows[t];
    std::copy(in, in + rows * d, mine.x.begin());
    for (const Block& block : blocks_) {
      // This thread's halves: both on a team of one.
      auto for_my_halves = [&](const auto& work) {
        for (int h = t; h < kHalves; h += n) work(block.halves[h], half_rows[h], h);
      };
      guarded([&] {
        layer_norm_rows(mine.x.data(), block.gamma1.data_ptr<float>(), block.beta1.data_ptr<float>(), rows, d,
                        block.eps1, mine.normed.data());
        for_my_halves([&](const Block::Half& half, HalfRows& work, int h) {
          half.qkv->multiply(mine.normed.data(), rows, work.qkv.data(), false);
          attend_short_sequences(work.qkv.data(), mask, B, L, heads_ / kHalves, d / heads_, work.attended.data());
          half.out->multiply(work.attended.data(), rows, partial_of(0, h), false);
        });
      });
#pragma omp barrier
      guarded([&] {
        add_partial_sums(mine.x.data(), partial_of(0, 0), partial_of(0, 1), block.out_bias.data_ptr<float>(), rows, d,
                         mine.h.data());
        layer_norm_rows(mine.h.data(), block.gamma2.data_ptr<float>(), block.beta2.data_ptr<float>(), rows, d,
                        block.eps2, mine.normed.data());
        for_my_halves([&](const Block::Half& half, HalfRows& work, int h) {
          half.ff1->multiply(mine.normed.data(), rows, work.units.data(), true);
          half.ff2->multiply(work.units.data(), rows, partial_of(1, h), false);
        });
      });
#pragma omp barrier
      guarded([&] {
        add_partial_sums(mine.h.data(), partial_of(1, 0), partial_of(1, 1), block.ff2_bias.data_ptr<float>(), rows, d,
                         mine.x.data());
      });
    }
    guarded([&] {
      const auto [first, end] = share_of(rows, t, n);
      layer_norm_rows(mine.x.data() + first * d, final_gamma_.data_ptr<float>(), final_beta_.data_ptr<float>(),
                      end - first, d, final_eps_, out + first * d);
    });
  }
  if (error) std::rethrow_exception(error);
  return y;
}

}  // namespace umf
