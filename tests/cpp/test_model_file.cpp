// The one-file model format: a save/load round trip reproduces outputs bit for
// bit; missing, truncated, damaged, foreign and inconsistent files throw
// DataError naming the path and the problem; old TorchScript archives are
// never read except by the trusted converter, so their code never runs.
#include <chrono>
#include <filesystem>
#include <fstream>

#include <gtest/gtest.h>
#include <torch/torch.h>

#include "model_test_util.h"
#include "umf/core/error.h"
#include "umf/model/model_file.h"
#include "umf/model/module_weights.h"
#include <torch/script.h>

using namespace umf;
namespace fs = std::filesystem;

namespace {
struct ModelFileTest : ::testing::Test {
  fs::path dir;
  void SetUp() override {
    torch::manual_seed(3);
    dir = fs::temp_directory_path() / ("umf_model_file_" + std::to_string(::getpid()));
    fs::create_directories(dir);
  }
  void TearDown() override { fs::remove_all(dir); }
  std::string path(const std::string& name) const { return (dir / name).string(); }

  static ModelMetadata metadata(const UmfConfig& c) {
    ModelMetadata m;
    m.config = c;
    m.vocabulary = Vocabulary::build({"a man walks forward", "two people shake hands"});
    m.stats.mean.assign(262, 0.25f);
    m.stats.std.assign(262, 2.0f);
    m.training = {{"steps", 0}};
    return m;
  }
  // A model archive written by hand: the weights of `model`, metadata with
  // `config` (any JSON) and the given file version.
  std::string write_archive(UmfModel& model, const nlohmann::json& config, int64_t version, const std::string& name) const {
    auto meta = metadata(test::tiny_config());
    torch::serialize::OutputArchive archive;
    model->save(archive);
    archive.write("umf_format", c10::IValue(std::string("umf-model")));
    archive.write("umf_version", c10::IValue(version));
    archive.write("umf_metadata",
                  c10::IValue(nlohmann::json({{"config", config},
                                              {"normalization", {{"mean", meta.stats.mean}, {"std", meta.stats.std}}},
                                              {"vocabulary", meta.vocabulary.to_json()},
                                              {"fps", 30.0},
                                              {"trained", false},
                                              {"training", nlohmann::json::object()}})
                                  .dump()));
    archive.save_to(path(name));
    return path(name);
  }
  static nlohmann::json metadata_json(const UmfConfig& c, const ModelMetadata* given = nullptr) {
    const ModelMetadata meta = given ? *given : metadata(test::tiny_config());
    return {{"config", nlohmann::json(c)},
            {"normalization", {{"mean", meta.stats.mean}, {"std", meta.stats.std}}},
            {"vocabulary", meta.vocabulary.to_json()},
            {"fps", 30.0},
            {"trained", false},
            {"training", nlohmann::json::object()}};
  }
  // A current (version 3) file with the weights of `model` and metadata
  // claiming `config`, written past save_model's checks.
  std::string write_current(UmfModel& model, const UmfConfig& config, const std::string& name,
                            const ModelMetadata* meta = nullptr) const {
    auto tensors = module_tensors(*model, TensorDtype::kFloat32);
    write_tensor_file(path(name), "umf-model", 3, metadata_json(config, meta), tensors.entries);
    return path(name);
  }
  static void write_bytes(const std::string& p, const std::string& bytes) {
    std::ofstream(p, std::ios::binary) << bytes;
  }
  static std::string read_bytes(const std::string& p) {
    std::ifstream in(p, std::ios::binary);
    return {std::istreambuf_iterator<char>(in), {}};
  }
  template <class F>
  static std::string error_of(F f) {
    try {
      f();
    } catch (const DataError& e) {
      return e.what();
    }
    return "no DataError";
  }
};

// Outputs of every module on fixed inputs.
std::vector<torch::Tensor> probe(UmfModel& m, const Vocabulary& v) {
  torch::NoGradGuard no_grad;
  m->eval();
  auto ids = batch_token_ids({v.encode("a man walks", m->config.text_max_len).ids});
  auto cond = m->text->forward(ids);
  auto z = torch::linspace(-1, 1, 16).view({1, 4, 4});
  auto ds = torch::zeros({1}, torch::kLong);
  return {cond.pooled,
          m->vae->decode(z, 20),
          m->pflow->denoiser->forward(z, torch::tensor({0.7f}), ds, cond, 1),
          m->sflow->denoiser->forward(z, torch::tensor({0.4f}), ds, cond, 0),
          m->sflow->context(z.unsqueeze(1))};
}
}  // namespace

TEST_F(ModelFileTest, RoundTripIsBitIdentical) {
  auto c = test::tiny_config();
  UmfModel model(c);
  {
    torch::NoGradGuard no_grad;
    for (auto& p : model->parameters()) p.add_(torch::randn_like(p) * 0.05);  // leave the zero init
  }
  auto meta = metadata(c);
  save_model(path("m.umf"), model, meta);
  EXPECT_FALSE(fs::exists(path("m.umf.tmp")));
  auto loaded = load_model(path("m.umf"));
  auto before = probe(model, meta.vocabulary), after = probe(loaded.model, loaded.metadata.vocabulary);
  ASSERT_EQ(before.size(), after.size());
  for (size_t i = 0; i < before.size(); ++i) EXPECT_TRUE(torch::equal(before[i], after[i])) << "output " << i;
  EXPECT_EQ(nlohmann::json(loaded.metadata.config), nlohmann::json(c));
  EXPECT_EQ(loaded.metadata.stats.mean, meta.stats.mean);
  EXPECT_EQ(loaded.metadata.stats.std, meta.stats.std);
  EXPECT_EQ(loaded.metadata.vocabulary.size(), meta.vocabulary.size());
  EXPECT_EQ(loaded.metadata.vocabulary.id("shake"), meta.vocabulary.id("shake"));
  EXPECT_EQ(loaded.metadata.training, meta.training);
  EXPECT_FALSE(loaded.metadata.trained);
}

TEST_F(ModelFileTest, HalfPrecisionFilesAreSmallerAndLoadAsFloat) {
  auto c = test::tiny_config();
  c.vae_frame_patch = 2;
  UmfModel model(c);
  {
    torch::NoGradGuard no_grad;
    for (auto& p : model->parameters()) p.add_(torch::randn_like(p) * 0.05);
  }
  auto meta = metadata(c);
  save_model(path("full.umf"), model, meta);
  save_model(path("half.umf"), model, meta, WeightPrecision::kFloat16);
  auto loaded = load_model(path("half.umf"));
  for (const auto& p : loaded.model->parameters()) EXPECT_EQ(p.scalar_type(), torch::kFloat32);
  auto before = probe(model, meta.vocabulary), after = probe(loaded.model, loaded.metadata.vocabulary);
  for (size_t i = 0; i < before.size(); ++i) {
    double scale = before[i].abs().max().item<double>() + 1e-6;
    EXPECT_LT((before[i] - after[i]).abs().max().item<double>() / scale, 2e-2) << "output " << i;
  }
  // Weights dominate the file: half precision roughly halves it.
  EXPECT_LT(fs::file_size(path("half.umf")), 0.7 * fs::file_size(path("full.umf")));
}

TEST_F(ModelFileTest, SharedTransformerAblationRoundTrips) {
  auto c = test::tiny_config();
  c.sflow_share_pflow = true;
  UmfModel model(c);
  save_model(path("shared.umf"), model, metadata(c));
  auto loaded = load_model(path("shared.umf"));
  EXPECT_EQ(loaded.model->sflow->denoiser.ptr(), loaded.model->pflow->denoiser.ptr());
}

TEST_F(ModelFileTest, BadFilesThrowDataErrorNamingPathAndProblem) {
  auto c = test::tiny_config();
  UmfModel model(c);
  save_model(path("good.umf"), model, metadata(c));
  auto bytes = read_bytes(path("good.umf"));

  auto missing = error_of([&] { load_model(path("absent.umf")); });
  EXPECT_NE(missing.find(path("absent.umf")), std::string::npos) << missing;
  EXPECT_NE(missing.find("does not exist"), std::string::npos) << missing;

  write_bytes(path("cut.umf"), bytes.substr(0, bytes.size() / 2));
  auto cut = error_of([&] { load_model(path("cut.umf")); });
  EXPECT_NE(cut.find(path("cut.umf")), std::string::npos) << cut;
  EXPECT_NE(cut.find("truncated"), std::string::npos) << cut;

  write_bytes(path("text.umf"), "{\"this\": \"is json, not a model\"}\n");
  auto foreign = error_of([&] { load_model(path("text.umf")); });
  EXPECT_NE(foreign.find("not a UMF tensor file"), std::string::npos) << foreign;

  // A byte of one weight flipped: the tensor's checksum names it.
  auto damaged = bytes;
  damaged[damaged.size() - 3] = static_cast<char>(damaged[damaged.size() - 3] ^ 1);
  write_bytes(path("damaged.umf"), damaged);
  auto flipped = error_of([&] { load_model(path("damaged.umf")); });
  EXPECT_NE(flipped.find("checksum mismatch"), std::string::npos) << flipped;

  // Weights of one size, metadata claiming another.
  auto bigger = c;
  bigger.adapter_width = 2 * c.adapter_width;
  write_current(model, bigger, "mixed.umf");
  auto mismatch = error_of([&] { load_model(path("mixed.umf")); });
  EXPECT_NE(mismatch.find("the configuration needs"), std::string::npos) << mismatch;

  EXPECT_NE(error_of([&] { load_model(dir.string()); }).find("not a file"), std::string::npos);
}

TEST_F(ModelFileTest, ConfigurationsPastTheFileAreRefusedBeforeBuilding) {
  auto c = test::tiny_config();
  UmfModel model(c);
  auto huge = c;
  huge.vocab_size = 4'000'000;  // 4 M words x the text width: far more weights than the file holds
  write_current(model, huge, "huge_vocab.umf");
  const auto start = std::chrono::steady_clock::now();
  auto vocab = error_of([&] { load_model(path("huge_vocab.umf")); });
  EXPECT_NE(vocab.find("needs at least"), std::string::npos) << vocab;
  // Refused from the header alone (building 4 M embeddings takes seconds).
  EXPECT_LT(std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count(), 1.0);
  auto deep = c;
  deep.vae_layers = 2001;
  write_current(model, deep, "deep.umf");
  auto layers = error_of([&] { load_model(path("deep.umf")); });
  EXPECT_NE(layers.find("more than 256 layers"), std::string::npos) << layers;
  // Zero or non-finite normalisation would turn every frame into inf or NaN.
  auto zero_std = metadata(c);
  zero_std.stats.std[5] = 0.0f;
  write_current(model, c, "zero_std.umf", &zero_std);
  auto stds = error_of([&] { load_model(path("zero_std.umf")); });
  EXPECT_NE(stds.find("std is not positive"), std::string::npos) << stds;
}

TEST_F(ModelFileTest, ExtraOrMissingTensorsAreRefused) {
  auto c = test::tiny_config();
  UmfModel model(c);
  auto tensors = module_tensors(*model, TensorDtype::kFloat32);
  float stray = 1.0f;
  auto extra = tensors.entries;
  extra.push_back({"stray.weight", TensorDtype::kFloat32, {1}, &stray, 4});
  write_tensor_file(path("extra.umf"), "umf-model", 3, metadata_json(c), extra);
  auto e = error_of([&] { load_model(path("extra.umf")); });
  EXPECT_NE(e.find("'stray.weight' belongs to no part"), std::string::npos) << e;
  auto fewer = tensors.entries;
  const std::string dropped = fewer.back().name;
  fewer.pop_back();
  write_tensor_file(path("fewer.umf"), "umf-model", 3, metadata_json(c), fewer);
  auto m = error_of([&] { load_model(path("fewer.umf")); });
  EXPECT_NE(m.find("'" + dropped + "' is missing"), std::string::npos) << m;
}

TEST_F(ModelFileTest, OldArchivesAreRefusedAndConvertOnlyOnRequest) {
  // A version 1 file: flows built with text tokens, no flow_text_tokens field.
  auto c = test::tiny_config();
  c.flow_text_tokens = true;
  UmfModel model(c);
  nlohmann::json config = c;
  config.erase("flow_text_tokens");
  const auto old = write_archive(model, config, 1, "v1.umf");
  auto refused = error_of([&] { load_model(old); });
  EXPECT_NE(refused.find("can run code"), std::string::npos) << refused;
  EXPECT_NE(refused.find("umf model convert --trusted"), std::string::npos) << refused;
  convert_legacy_model(old, path("v3.umf"));
  auto loaded = load_model(path("v3.umf"));
  EXPECT_TRUE(loaded.metadata.config.flow_text_tokens);
  EXPECT_TRUE(torch::equal(loaded.model->pflow->denoiser->prefix_pos, model->pflow->denoiser->prefix_pos));
  // An archive from a build newer than the old format is not an old model file.
  EXPECT_THROW(convert_legacy_model(write_archive(model, config, 99, "v99.umf"), path("x.umf")), DataError);
}

TEST_F(ModelFileTest, AnArchiveCarryingCodeRunsNothing) {
  // A TorchScript module whose __setstate__ overwrites a file of the user's
  // when the archive is unpickled, as a hostile model file would.
  const std::string target = path("users_file");
  const std::string original(64, 'u');
  write_bytes(target, original);
  torch::jit::Module evil("Evil");
  evil.register_attribute("x", c10::IntType::get(), c10::IValue(int64_t{1}));
  evil.register_attribute("mapped", c10::TensorType::get(), torch::zeros({1}));
  evil.define(
      "def __getstate__(self) -> int:\n"
      "    return self.x\n"
      "def __setstate__(self, state: int) -> None:\n"
      "    self.x = state\n"
      "    self.mapped = torch.from_file('" + target + "', True, 16)\n"
      "    self.mapped.fill_(1.0)\n");
  evil.save(path("evil.umf"));
  auto refused = error_of([&] { load_model(path("evil.umf")); });
  EXPECT_NE(refused.find("can run code"), std::string::npos) << refused;
  EXPECT_EQ(read_bytes(target), original) << "load_model ran the archive's code";
  // The exploit is real: torch's own loader runs it.
  torch::jit::load(path("evil.umf"));
  EXPECT_NE(read_bytes(target), original);
}

TEST_F(ModelFileTest, SaveRejectsMetadataThatDoesNotFit) {
  auto c = test::tiny_config();
  UmfModel model(c);
  auto meta = metadata(c);
  meta.stats.mean.resize(10);
  EXPECT_THROW(save_model(path("x.umf"), model, meta), InvalidArgument);
  meta = metadata(c);
  meta.config.latent_dim = 8;
  EXPECT_THROW(save_model(path("x.umf"), model, meta), InvalidArgument);
  EXPECT_FALSE(fs::exists(path("x.umf")));
}
