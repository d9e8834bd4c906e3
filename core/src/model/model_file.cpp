#include "umf/model/model_file.h"

#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "umf/core/error.h"
#include "umf/core/npy.h"
#include "umf/core/tensor_file.h"
#include "umf/model/module_weights.h"

namespace umf {

namespace {
constexpr const char* kFormat = "umf-model";
// Version 3 is the tensor file (umf/core/tensor_file.h). Versions 1 and 2 were
// TorchScript archives, read only by the trusted converter (version 2 added
// UmfConfig::flow_text_tokens; version 1 files read as true).
constexpr int64_t kVersion = 3;
constexpr int64_t kLegacyVersion = 2;
constexpr int64_t kOldestVersion = 1;

void check_metadata(const UmfModelImpl& model, const ModelMetadata& m) {
  if (nlohmann::json(m.config) != nlohmann::json(model.config))
    throw InvalidArgument("model file: metadata config differs from the model's");
  if (m.vocabulary.size() > m.config.vocab_size)
    throw InvalidArgument("model file: vocabulary of " + std::to_string(m.vocabulary.size()) +
                          " words does not fit the embedding of " + std::to_string(m.config.vocab_size));
  if (static_cast<int>(m.stats.mean.size()) != m.config.feature_dim ||
      static_cast<int>(m.stats.std.size()) != m.config.feature_dim)
    throw InvalidArgument("model file: normalisation statistics must have " + std::to_string(m.config.feature_dim) +
                          " dimensions");
}

// Module::save's layout (one nested archive per sub-module), with every
// floating-point tensor cast to half.
void save_half(const torch::nn::Module& module, torch::serialize::OutputArchive& archive) {
  for (const auto& p : module.named_parameters(/*recurse=*/false))
    archive.write(p.key(), p.value().is_floating_point() ? p.value().to(torch::kHalf) : p.value());
  for (const auto& b : module.named_buffers(/*recurse=*/false))
    archive.write(b.key(), b.value().is_floating_point() ? b.value().to(torch::kHalf) : b.value(), /*is_buffer=*/true);
  for (const auto& child : module.named_children()) {
    torch::serialize::OutputArchive nested;
    save_half(*child.value(), nested);
    archive.write(child.key(), nested);
  }
}
}  // namespace

UmfModelImpl::UmfModelImpl(const UmfConfig& c) : config(c) {
  c.validate();
  text = register_module("text", TextEncoder(c));
  vae = register_module("vae", MotionVae(c));
  pflow = register_module("pflow", PFlow(c));
  sflow = register_module("sflow", SFlow(c, c.sflow_share_pflow ? pflow->denoiser : FlowDenoiser(nullptr)));
}

namespace {
bool is_zip_archive(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  char head[4] = {};
  return in.read(head, 4) && head[0] == 'P' && head[1] == 'K' && head[2] == 3 && head[3] == 4;
}

void check_stats(const NormalizationStats& stats) {
  for (size_t i = 0; i < stats.mean.size(); ++i)
    if (!std::isfinite(stats.mean[i]) || !std::isfinite(stats.std[i]) || !(stats.std[i] > 0.0f))
      throw InvalidArgument("normalisation statistic " + std::to_string(i) + " is not finite or its std is not positive");
}

ModelMetadata metadata_from_json(const nlohmann::json& meta) {
  ModelMetadata m;
  m.config = meta.at("config").get<UmfConfig>();
  m.config.validate();
  m.stats.mean = meta.at("normalization").at("mean").get<std::vector<float>>();
  m.stats.std = meta.at("normalization").at("std").get<std::vector<float>>();
  m.vocabulary = Vocabulary::from_json(meta.at("vocabulary"));
  m.trained = meta.at("trained").get<bool>();
  m.training = meta.at("training");
  return m;
}
}  // namespace

void save_model(const std::string& path, UmfModel& model, const ModelMetadata& m, WeightPrecision precision) {
  check_metadata(*model, m);
  nlohmann::json meta = {{"config", m.config},
                         {"normalization", {{"mean", m.stats.mean}, {"std", m.stats.std}}},
                         {"vocabulary", m.vocabulary.to_json()},
                         {"fps", m.config.fps},
                         {"trained", m.trained},
                         {"training", m.training}};
  const bool half = precision == WeightPrecision::kFloat16;
  meta["weights"] = half ? "float16" : "float32";
  ModuleTensors tensors = module_tensors(*model, half ? TensorDtype::kFloat16 : TensorDtype::kFloat32);
  write_tensor_file(path, kFormat, kVersion, meta, tensors.entries);
}

LoadedModel load_model(const std::string& path) {
  if (!std::filesystem::exists(path)) throw DataError(path, "model file does not exist");
  if (!std::filesystem::is_regular_file(path)) throw DataError(path, "model path is not a file");
  if (is_zip_archive(path))
    throw DataError(path, "an old (version 1-2) model file: a TorchScript archive, which can run code when it is "
                          "loaded, so it is not read. If you trust where it came from, convert it once with "
                          "`umf model convert --trusted --in OLD --out NEW`");
  const TensorFile file = TensorFile::open(path, kFormat);
  if (file.version() != kVersion)
    throw DataError(path, "model file version " + std::to_string(file.version()) + " is not the version this build reads (" +
                              std::to_string(kVersion) + ")");
  LoadedModel out;
  try {
    out.metadata = metadata_from_json(file.metadata());
    check_stats(out.metadata.stats);
  } catch (const nlohmann::json::exception& e) {
    throw DataError(path, std::string("malformed model metadata: ") + e.what());
  } catch (const InvalidArgument& e) {
    throw DataError(path, std::string("malformed model metadata: ") + e.what());
  }
  int64_t stored = 0;
  for (const auto& [name, record] : file.tensors()) stored += record.numel();
  if (stored < out.metadata.config.min_parameters())
    throw DataError(path, "its configuration needs at least " + std::to_string(out.metadata.config.min_parameters()) +
                              " weights, the file holds " + std::to_string(stored));
  try {
    out.model = UmfModel(out.metadata.config);
    check_metadata(*out.model, out.metadata);
  } catch (const InvalidArgument& e) {
    throw DataError(path, std::string("inconsistent model metadata: ") + e.what());
  }
  load_module_tensors(*out.model, file);
  out.model->eval();
  return out;
}

// The version 1-2 reader: runs the archive's code (trusted files only).
LoadedModel load_legacy_model(const std::string& path, WeightPrecision* stored);

void convert_legacy_model(const std::string& in, const std::string& out) {
  WeightPrecision stored = WeightPrecision::kFloat32;
  LoadedModel m = load_legacy_model(in, &stored);
  save_model(out, m.model, m.metadata, stored);
}

LoadedModel load_legacy_model(const std::string& path, WeightPrecision* stored) {
  if (!std::filesystem::exists(path)) throw DataError(path, "model file does not exist");
  if (!std::filesystem::is_regular_file(path)) throw DataError(path, "model path is not a file");
  torch::serialize::InputArchive archive;
  try {
    archive.load_from(path);
  } catch (const c10::Error& e) {
    throw DataError(path, "not a readable model archive (truncated or foreign file)");
  }
  c10::IValue format, version, meta_value;
  if (!archive.try_read("umf_format", format) || !format.isString() || format.toStringRef() != kFormat)
    throw DataError(path, "not a UMF model file (no umf_format entry)");
  if (!archive.try_read("umf_version", version) || !version.isInt())
    throw DataError(path, "unsupported UMF model file version");
  if (version.toInt() > kLegacyVersion)
    throw DataError(path, "archive version " + std::to_string(version.toInt()) + " is not an old model file (" +
                              std::to_string(kOldestVersion) + " to " + std::to_string(kLegacyVersion) + ")");
  if (version.toInt() < kOldestVersion) throw DataError(path, "unsupported UMF model file version");
  if (!archive.try_read("umf_metadata", meta_value) || !meta_value.isString())
    throw DataError(path, "model file has no metadata");

  LoadedModel out;
  bool half = false;
  try {
    auto meta = nlohmann::json::parse(meta_value.toStringRef());
    out.metadata.config = meta.at("config").get<UmfConfig>();
    out.metadata.stats.mean = meta.at("normalization").at("mean").get<std::vector<float>>();
    out.metadata.stats.std = meta.at("normalization").at("std").get<std::vector<float>>();
    out.metadata.vocabulary = Vocabulary::from_json(meta.at("vocabulary"));
    out.metadata.trained = meta.at("trained").get<bool>();
    out.metadata.training = meta.at("training");
    half = meta.value("weights", std::string("float32")) == "float16";
    if (stored) *stored = half ? WeightPrecision::kFloat16 : WeightPrecision::kFloat32;
  } catch (const nlohmann::json::exception& e) {
    throw DataError(path, std::string("malformed model metadata: ") + e.what());
  } catch (const InvalidArgument& e) {
    throw DataError(path, std::string("malformed model metadata: ") + e.what());
  }
  try {
    out.model = UmfModel(out.metadata.config);
    check_metadata(*out.model, out.metadata);
  } catch (const InvalidArgument& e) {
    throw DataError(path, std::string("inconsistent model metadata: ") + e.what());
  }
  // Module::load replaces tensors whatever their shape, so the shapes the
  // configuration implies are recorded first and checked afterwards.
  std::vector<std::pair<std::string, std::vector<int64_t>>> expected;
  for (const auto& p : out.model->named_parameters()) expected.emplace_back(p.key(), p.value().sizes().vec());
  for (const auto& b : out.model->named_buffers()) expected.emplace_back(b.key(), b.value().sizes().vec());
  // Stored tensors replace the modules' own in place, so the dtypes must agree.
  if (half) out.model->to(torch::kHalf);
  try {
    out.model->load(archive);
  } catch (const c10::Error& e) {
    std::string what = e.what_without_backtrace();
    throw DataError(path, "weights do not match the stored configuration: " + what.substr(0, what.find('\n')));
  }
  out.model->to(torch::kFloat32);  // half-precision files load as float32 modules
  auto params = out.model->named_parameters();
  auto buffers = out.model->named_buffers();
  for (const auto& [name, sizes] : expected) {
    const torch::Tensor* t = params.find(name);
    if (!t) t = buffers.find(name);
    if (!t || t->sizes().vec() != sizes)
      throw DataError(path, "weights do not match the stored configuration: tensor '" + name + "' has shape " +
                                (t ? c10::str(t->sizes()) : std::string("(missing)")) + ", expected " +
                                c10::str(c10::IntArrayRef(sizes)));
  }
  out.model->eval();
  return out;
}

}  // namespace umf
