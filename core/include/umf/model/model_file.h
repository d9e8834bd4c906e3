// The whole UMF model (text encoder, VAE, P-Flow, S-Flow) and its one-file
// format, version 3: a tensor file (umf/core/tensor_file.h, data only, never
// code) of format "umf-model" holding every weight under its module name, and
// as metadata the configuration, the normalisation statistics, the
// vocabulary, fps and training metadata. Loading checks the configuration
// against sane limits and the file's size, then builds the modules from it,
// so small and paper-sized models load the same way.
#pragma once

#include <string>

#include <nlohmann/json.hpp>
#include <torch/torch.h>

#include "umf/core/features.h"
#include "umf/model/model_config.h"
#include "umf/model/motion_vae.h"
#include "umf/model/pflow.h"
#include "umf/model/sflow.h"
#include "umf/model/text_encoder.h"
#include "umf/model/vocabulary.h"

namespace umf {

struct UmfModelImpl : torch::nn::Module {
  explicit UmfModelImpl(const UmfConfig& config);

  UmfConfig config;
  TextEncoder text{nullptr};
  MotionVae vae{nullptr};
  PFlow pflow{nullptr};
  SFlow sflow{nullptr};
};
TORCH_MODULE(UmfModel);

struct ModelMetadata {
  UmfConfig config;
  NormalizationStats stats;
  Vocabulary vocabulary;
  nlohmann::json training = nlohmann::json::object();  // steps, losses, data, time, ...
  // True only when every stage has been trained; never set for a fresh model.
  bool trained = false;
};

struct LoadedModel {
  UmfModel model{nullptr};
  ModelMetadata metadata;
};

// How weights are stored. Half precision halves the file (the embedded default
// model must stay small); loading always gives float32 modules.
enum class WeightPrecision { kFloat32, kFloat16 };

// Writes atomically (a temporary file in the same folder, then rename).
// Throws InvalidArgument when the metadata does not fit the model
// (config differs, vocabulary larger than the embedding, stats not 262-d).
void save_model(const std::string& path, UmfModel& model, const ModelMetadata& metadata,
                WeightPrecision precision = WeightPrecision::kFloat32);

// Throws DataError naming the path and the problem for a missing, truncated,
// damaged (checksum), foreign or inconsistent file, and for an old (version
// 1-2) TorchScript archive, which is never read here because loading one
// runs the code it carries.
LoadedModel load_model(const std::string& path);

// Reads an old TorchScript-archive model file (versions 1-2) and writes it
// as a version-3 file at the same precision. Loading such an archive runs
// the code stored in it: only for files whose origin the user trusts.
void convert_legacy_model(const std::string& in, const std::string& out);

}  // namespace umf
