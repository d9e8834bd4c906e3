#include "umf/model/packed_linear.h"

#include <omp.h>

#include <string>

#include <ATen/autocast_mode.h>

#include "packed_linear_kernel.h"
#include "umf/model/tensor_parallel_stack.h"
#include "umf/model/transformer.h"

namespace umf {

const dnnl::engine& cpu_engine() {
  static const dnnl::engine engine(dnnl::engine::kind::cpu, 0);
  return engine;
}

namespace {

thread_local const PackedWeights* active_weights = nullptr;

}  // namespace

PackedLinear::PackedLinear(const torch::Tensor& weight, const torch::Tensor& bias)
    : weight_(weight.detach().contiguous()),
      bias_(bias.defined() ? bias.detach().contiguous() : bias),
      in_(weight.size(1)),
      out_(weight.size(0)) {}

torch::Tensor PackedLinear::forward(const torch::Tensor& x, bool then_gelu) const {
  const Plan& plan = plan_for(x.numel() / in_, then_gelu);
  if (!plan.fast) return {};
  auto rows = x.reshape({-1, in_}).contiguous();
  auto y = torch::empty({rows.size(0), out_}, rows.options());
  run(plan, rows.data_ptr<float>(), rows.size(0), y.data_ptr<float>());
  auto shape = x.sizes().vec();
  shape.back() = out_;
  return y.view(shape);
}

namespace {

// This thread's OpenMP team set to one while alive, and back after, however the scope ends.
class OneThreadScope {
 public:
  explicit OneThreadScope(bool active) : team_(active ? omp_get_max_threads() : 0) {
    if (team_) omp_set_num_threads(1);
  }
  ~OneThreadScope() {
    if (team_) omp_set_num_threads(team_);
  }
  OneThreadScope(const OneThreadScope&) = delete;
  OneThreadScope& operator=(const OneThreadScope&) = delete;

 private:
  int team_;
};

}  // namespace

void PackedLinear::multiply(const float* x, int64_t rows, float* y, bool then_gelu) const {
  const Plan& plan = plan_for(rows, then_gelu);
  TORCH_CHECK(plan.fast, "packed linear: no fast product for ", rows, " rows (call prepare first)");
  run(plan, x, rows, y);
}

void PackedLinear::run(const Plan& plan, const float* x, int64_t rows, float* y) const {
  // Each thread binds a plan's arguments once and then only points them at
  // this call's rows: making the memory objects, their map and a stream on
  // every call cost 4 us, more than the product of one row.
  const auto a = arguments_for(plan);
  a->src.set_data_handle(const_cast<float*>(x));
  a->dst.set_data_handle(y);
  thread_local dnnl::stream stream(cpu_engine());
  // A small product is quicker on the calling thread alone than handed to
  // the pool and waited for: below a million multiply-adds (the time
  // embedding's 2 rows, a latent's 32 x 32 -> 256) by 1-5 us of 3-9.
  OneThreadScope alone(rows * in_ * out_ < kOneThreadMultiplyAdds && !omp_in_parallel() && omp_get_max_threads() > 1);
  plan.matmul.execute(stream, a->map);
  stream.wait();
}

std::shared_ptr<PackedLinear::Arguments> PackedLinear::arguments_for(const Plan& plan) const {
  std::lock_guard<std::mutex> lock(mutex_);
  auto it = plan.arguments.find(std::this_thread::get_id());
  if (it != plan.arguments.end()) return it->second;
  if (plan.arguments.size() >= kThreadsKept) plan.arguments.clear();
  auto a = std::make_shared<Arguments>();
  a->src = dnnl::memory(plan.src, cpu_engine(), DNNL_MEMORY_NONE);
  a->dst = dnnl::memory(plan.dst, cpu_engine(), DNNL_MEMORY_NONE);
  a->map = {{DNNL_ARG_SRC, a->src}, {DNNL_ARG_WEIGHTS, *plan.weights}, {DNNL_ARG_DST, a->dst}};
  if (bias_.defined()) a->map.emplace(DNNL_ARG_BIAS, dnnl::memory(plan.bias, cpu_engine(), bias_.data_ptr<float>()));
  if (plan.scratchpad.get_size() > 0) a->map.emplace(DNNL_ARG_SCRATCHPAD, dnnl::memory(plan.scratchpad, cpu_engine()));
  return plan.arguments.emplace(std::this_thread::get_id(), a).first->second;
}

const PackedLinear::Plan& PackedLinear::plan_for(int64_t rows, bool then_gelu) const {
  using dt = dnnl::memory::data_type;
  using tag = dnnl::memory::format_tag;
  std::lock_guard<std::mutex> lock(mutex_);
  const std::pair<int64_t, bool> key(rows, then_gelu);
  if (auto it = plans_.find(key); it != plans_.end()) return it->second;
  Plan plan;
  plan.src = dnnl::memory::desc({rows, in_}, dt::f32, tag::ab);
  plan.dst = dnnl::memory::desc({rows, out_}, dt::f32, tag::ab);
  plan.bias = dnnl::memory::desc({1, out_}, dt::f32, tag::ab);
  const dnnl::memory::desc any_weights({in_, out_}, dt::f32, tag::any);
  const auto desc = bias_.defined() ? dnnl::matmul::desc(plan.src, any_weights, plan.bias, plan.dst)
                                    : dnnl::matmul::desc(plan.src, any_weights, plan.dst);
  dnnl::primitive_attr attributes;
  // Each thread brings its own scratch memory (in its Arguments): the
  // library's own is one per primitive, and threads running the same
  // primitive at once overwrote each other's there (one product in 90 came
  // out different when a small one ran on one thread each).
  attributes.set_scratchpad_mode(dnnl::scratchpad_mode::user);
  if (then_gelu) {
    dnnl::post_ops gelu;
    gelu.append_eltwise(1.0f, dnnl::algorithm::eltwise_gelu_erf, 0.0f, 0.0f);
    attributes.set_post_ops(gelu);
  }
  dnnl::matmul::primitive_desc pd;
  try {
    pd = dnnl::matmul::primitive_desc(desc, attributes, cpu_engine());
  } catch (const dnnl::error&) {
    return plans_.emplace(key, std::move(plan)).first->second;  // not fast: libtorch's linear
  }
  // oneDNN's reference kernels are far slower than the BLAS: keep libtorch's linear then.
  plan.fast = std::string(pd.impl_info_str()).rfind("ref", 0) != 0;
  if (plan.fast) {
    for (const auto& packed : packed_)
      if (packed.get_desc() == pd.weights_desc()) plan.weights = &packed;
    if (!plan.weights) {
      // W [out, in] in row-major order is the [in, out] matrix in column-major order (tag ba).
      dnnl::memory plain({{in_, out_}, dt::f32, tag::ba}, cpu_engine(), weight_.data_ptr<float>());
      packed_.emplace_back(pd.weights_desc(), cpu_engine());
      dnnl::stream stream(cpu_engine());
      dnnl::reorder(plain, packed_.back()).execute(stream, plain, packed_.back());
      stream.wait();
      plan.weights = &packed_.back();
    }
    plan.scratchpad = pd.scratchpad_desc();
    plan.matmul = dnnl::matmul(pd);
  }
  return plans_.emplace(key, std::move(plan)).first->second;
}

std::shared_ptr<PackedWeights> PackedWeights::pack(torch::nn::Module& model) {
  auto weights = std::make_shared<PackedWeights>();
  try {
    cpu_engine();
  } catch (const dnnl::error&) {
    return weights;
  }
  for (const auto& module : model.modules(/*include_self=*/true)) {
    if (const auto* layer = dynamic_cast<const torch::nn::LinearImpl*>(module.get()))
      if (layer->weight.scalar_type() == torch::kFloat)
        weights->layers_.emplace(layer, std::make_unique<PackedLinear>(layer->weight, layer->bias));
    if (auto* stack = dynamic_cast<TransformerStackImpl*>(module.get()))
      if (auto split = TensorParallelStack::split(*stack)) weights->stacks_.emplace(stack, std::move(split));
  }
  return weights;
}

PackedWeights::~PackedWeights() = default;

const PackedLinear* PackedWeights::find(const torch::nn::LinearImpl* layer) const {
  auto it = layers_.find(layer);
  return it == layers_.end() ? nullptr : it->second.get();
}

const TensorParallelStack* PackedWeights::find(const TransformerStackImpl* stack) const {
  auto it = stacks_.find(stack);
  return it == stacks_.end() ? nullptr : it->second.get();
}

PackedWeightsScope::PackedWeightsScope(const PackedWeights* weights) : previous_(active_weights) {
  active_weights = weights;
}

PackedWeightsScope::~PackedWeightsScope() { active_weights = previous_; }

bool generation_kernels_active() {
  return active_weights && !torch::GradMode::is_enabled() && !at::autocast::is_cpu_enabled();
}

namespace {

// The packed product, or an undefined tensor where libtorch's linear must run.
torch::Tensor packed_product(torch::nn::LinearImpl& layer, const torch::Tensor& x, bool then_gelu) {
  if (generation_kernels_active() && x.numel() > 0 && x.dim() >= 1 && x.size(-1) == layer.weight.size(1) &&
      x.scalar_type() == torch::kFloat && x.device().is_cpu() && !x.requires_grad())
    if (const PackedLinear* packed = active_weights->find(&layer)) return packed->forward(x, then_gelu);
  return {};
}

}  // namespace

torch::Tensor linear(torch::nn::LinearImpl& layer, const torch::Tensor& x) {
  if (auto y = packed_product(layer, x, false); y.defined()) return y;
  return layer.forward(x);
}

torch::Tensor linear_gelu(torch::nn::LinearImpl& layer, const torch::Tensor& x) {
  if (auto y = packed_product(layer, x, true); y.defined()) return y;
  return torch::gelu(layer.forward(x));
}

torch::Tensor tensor_parallel_forward(TransformerStackImpl& stack, const torch::Tensor& x,
                                      const torch::Tensor& key_valid) {
  if (!generation_kernels_active() || x.requires_grad()) return {};
  for (const auto& block : *stack.blocks)
    if ((stack.is_training() || block->is_training()) && block->as<TransformerBlock>()->options.dropout > 0.0)
      return {};
  const TensorParallelStack* split = active_weights->find(&stack);
  return split ? split->forward(x, key_valid) : torch::Tensor();
}

}  // namespace umf
