#include "umf/model/packed_linear.h"

#include <list>
#include <map>
#include <mutex>
#include <string>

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

// y = x W^T + b with W [out, in] reordered for oneDNN's matmul. A primitive is
// made for each row count the first time it is seen; each names the weight
// layout it wants, and each layout is packed once.
class PackedLinear {
 public:
  PackedLinear(const torch::Tensor& weight, const torch::Tensor& bias)
      : weight_(weight.detach().contiguous()),
        bias_(bias.defined() ? bias.detach().contiguous() : bias),
        in_(weight.size(1)),
        out_(weight.size(0)) {}

  // Undefined when oneDNN cannot run this shape here, or only with its slow
  // reference code: the caller then uses libtorch's linear.
  torch::Tensor forward(const torch::Tensor& x) const {
    const Plan& plan = plan_for(x.numel() / in_);
    if (!plan.fast) return {};
    auto rows = x.reshape({-1, in_}).contiguous();
    auto y = torch::empty({rows.size(0), out_}, rows.options());
    dnnl::memory src(plan.src, cpu_engine(), rows.data_ptr<float>()), dst(plan.dst, cpu_engine(), y.data_ptr<float>());
    std::unordered_map<int, dnnl::memory> args = {{DNNL_ARG_SRC, src}, {DNNL_ARG_WEIGHTS, *plan.weights}, {DNNL_ARG_DST, dst}};
    if (bias_.defined()) args.emplace(DNNL_ARG_BIAS, dnnl::memory(plan.bias, cpu_engine(), bias_.data_ptr<float>()));
    dnnl::stream stream(cpu_engine());
    plan.matmul.execute(stream, args);
    stream.wait();
    auto shape = x.sizes().vec();
    shape.back() = out_;
    return y.view(shape);
  }

 private:
  struct Plan {
    dnnl::memory::desc src, bias, dst;
    dnnl::matmul matmul;
    const dnnl::memory* weights = nullptr;
    bool fast = false;
  };

  const Plan& plan_for(int64_t rows) const {
    using dt = dnnl::memory::data_type;
    using tag = dnnl::memory::format_tag;
    std::lock_guard<std::mutex> lock(mutex_);
    if (auto it = plans_.find(rows); it != plans_.end()) return it->second;
    Plan plan;
    plan.src = dnnl::memory::desc({rows, in_}, dt::f32, tag::ab);
    plan.dst = dnnl::memory::desc({rows, out_}, dt::f32, tag::ab);
    plan.bias = dnnl::memory::desc({1, out_}, dt::f32, tag::ab);
    const dnnl::memory::desc any_weights({in_, out_}, dt::f32, tag::any);
    const auto desc = bias_.defined() ? dnnl::matmul::desc(plan.src, any_weights, plan.bias, plan.dst)
                                      : dnnl::matmul::desc(plan.src, any_weights, plan.dst);
    dnnl::matmul::primitive_desc pd;
    try {
      pd = dnnl::matmul::primitive_desc(desc, cpu_engine());
    } catch (const dnnl::error&) {
      return plans_.emplace(rows, std::move(plan)).first->second;  // not fast: libtorch's linear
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
    return plans_.emplace(rows, std::move(plan)).first->second;
  }

  torch::Tensor weight_, bias_;  // share the layer's storage: the weights must not change
  int64_t in_, out_;
  mutable std::mutex mutex_;
  mutable std::map<int64_t, Plan> plans_;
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

torch::Tensor linear(torch::nn::LinearImpl& layer, const torch::Tensor& x) {
  if (active_weights && x.numel() > 0 && x.dim() >= 1 && x.size(-1) == layer.weight.size(1) && x.scalar_type() == torch::kFloat &&
      x.device().is_cpu() && !x.requires_grad() && !torch::GradMode::is_enabled() && !at::autocast::is_cpu_enabled())
    if (const PackedLinear* packed = active_weights->find(&layer))
      if (auto y = packed->forward(x); y.defined()) return y;
  return layer.forward(x);
}

}  // namespace umf
