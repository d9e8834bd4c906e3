#include "umf/model/packed_linear.h"

#include <list>
#include <map>
#include <mutex>
#include <string>
#include <thread>

#include <ATen/autocast_mode.h>
#include <oneapi/dnnl/dnnl.hpp>

namespace umf {
namespace {

const dnnl::engine& cpu_engine() {
  static const dnnl::engine engine(dnnl::engine::kind::cpu, 0);
  return engine;
}

thread_local const PackedWeights* active_weights = nullptr;

}  // namespace

// y = x W^T + b with W [out, in] reordered for oneDNN's matmul, and
// optionally GELU(y) in the same pass. A primitive is made for each row count
// (and GELU or not) the first time it is seen; each names the weight layout it
// wants, and each layout is packed once.
class PackedLinear {
 public:
  PackedLinear(const torch::Tensor& weight, const torch::Tensor& bias)
      : weight_(weight.detach().contiguous()),
        bias_(bias.defined() ? bias.detach().contiguous() : bias),
        in_(weight.size(1)),
        out_(weight.size(0)) {}

  // Undefined when oneDNN cannot run this shape here, or only with its slow
  // reference code: the caller then uses libtorch's linear.
  torch::Tensor forward(const torch::Tensor& x, bool then_gelu) const {
    const Plan& plan = plan_for(x.numel() / in_, then_gelu);
    if (!plan.fast) return {};
    auto rows = x.reshape({-1, in_}).contiguous();
    auto y = torch::empty({rows.size(0), out_}, rows.options());
    // Each thread binds a plan's arguments once and then only points them at
    // this call's rows: making the memory objects, their map and a stream on
    // every call cost 4 us, more than the product of one row.
    const auto a = arguments_for(plan);
    a->src.set_data_handle(rows.data_ptr<float>());
    a->dst.set_data_handle(y.data_ptr<float>());
    thread_local dnnl::stream stream(cpu_engine());
    plan.matmul.execute(stream, a->map);
    stream.wait();
    auto shape = x.sizes().vec();
    shape.back() = out_;
    return y.view(shape);
  }

 private:
  // One thread's memory objects for a plan; `map` holds the same objects.
  struct Arguments {
    dnnl::memory src, dst;
    std::unordered_map<int, dnnl::memory> map;
  };

  struct Plan {
    dnnl::memory::desc src, bias, dst;
    dnnl::matmul matmul;
    const dnnl::memory* weights = nullptr;
    bool fast = false;
    // Guarded by PackedLinear::mutex_.
    mutable std::map<std::thread::id, std::shared_ptr<Arguments>> arguments;
  };

  // Threads that come and go (the add-on generates on a new one each time)
  // would grow the map without end: past this many it starts again.
  static constexpr size_t kThreadsKept = 16;

  std::shared_ptr<Arguments> arguments_for(const Plan& plan) const {
    std::lock_guard<std::mutex> lock(mutex_);
    auto it = plan.arguments.find(std::this_thread::get_id());
    if (it != plan.arguments.end()) return it->second;
    if (plan.arguments.size() >= kThreadsKept) plan.arguments.clear();
    auto a = std::make_shared<Arguments>();
    a->src = dnnl::memory(plan.src, cpu_engine(), DNNL_MEMORY_NONE);
    a->dst = dnnl::memory(plan.dst, cpu_engine(), DNNL_MEMORY_NONE);
    a->map = {{DNNL_ARG_SRC, a->src}, {DNNL_ARG_WEIGHTS, *plan.weights}, {DNNL_ARG_DST, a->dst}};
    if (bias_.defined()) a->map.emplace(DNNL_ARG_BIAS, dnnl::memory(plan.bias, cpu_engine(), bias_.data_ptr<float>()));
    return plan.arguments.emplace(std::this_thread::get_id(), a).first->second;
  }

  const Plan& plan_for(int64_t rows, bool then_gelu) const {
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
      plan.matmul = dnnl::matmul(pd);
    }
    return plans_.emplace(key, std::move(plan)).first->second;
  }

  torch::Tensor weight_, bias_;  // share the layer's storage: the weights must not change
  int64_t in_, out_;
  mutable std::mutex mutex_;
  mutable std::map<std::pair<int64_t, bool>, Plan> plans_;
  mutable std::list<dnnl::memory> packed_;  // a list keeps each element's address
};

std::shared_ptr<PackedWeights> PackedWeights::pack(torch::nn::Module& model) {
  auto weights = std::make_shared<PackedWeights>();
  try {
    cpu_engine();
  } catch (const dnnl::error&) {
    return weights;
  }
  for (const auto& module : model.modules(/*include_self=*/true))
    if (const auto* layer = dynamic_cast<const torch::nn::LinearImpl*>(module.get()))
      if (layer->weight.scalar_type() == torch::kFloat)
        weights->layers_.emplace(layer, std::make_unique<PackedLinear>(layer->weight, layer->bias));
  return weights;
}

PackedWeights::~PackedWeights() = default;

const PackedLinear* PackedWeights::find(const torch::nn::LinearImpl* layer) const {
  auto it = layers_.find(layer);
  return it == layers_.end() ? nullptr : it->second.get();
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

}  // namespace umf
