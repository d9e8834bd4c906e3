// The one-file model format: a save/load round trip reproduces outputs bit for
// bit; missing, truncated, foreign and inconsistent files throw DataError
// naming the path and the problem.
#include <filesystem>
#include <fstream>

#include <gtest/gtest.h>
#include <torch/torch.h>

#include "model_test_util.h"
#include "umf/core/error.h"
#include "umf/model/model_file.h"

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
  EXPECT_NE(foreign.find("not a readable model archive"), std::string::npos) << foreign;

  // A valid torch archive that is not a UMF model.
  torch::serialize::OutputArchive other;
  torch::nn::Linear(3, 3)->save(other);
  other.save_to(path("linear.pt"));
  auto not_umf = error_of([&] { load_model(path("linear.pt")); });
  EXPECT_NE(not_umf.find("not a UMF model file"), std::string::npos) << not_umf;

  // Weights of one size, metadata claiming another.
  auto bigger = c;
  bigger.flow_width = 64;
  write_archive(model, bigger, 1, "mixed.umf");
  auto mismatch = error_of([&] { load_model(path("mixed.umf")); });
  EXPECT_NE(mismatch.find("weights do not match"), std::string::npos) << mismatch;

  EXPECT_NE(error_of([&] { load_model(dir.string()); }).find("not a file"), std::string::npos);
}

TEST_F(ModelFileTest, VersionOneFilesLoadWithEveryTextTokenInTheFlows) {
  // A version 1 file: flows built with text tokens, no flow_text_tokens field.
  auto c = test::tiny_config();
  c.flow_text_tokens = true;
  UmfModel model(c);
  nlohmann::json config = c;
  config.erase("flow_text_tokens");
  auto write_version = [&](int64_t version, const std::string& name) { return write_archive(model, config, version, name); };
  auto loaded = load_model(write_version(1, "v1.umf"));
  EXPECT_TRUE(loaded.metadata.config.flow_text_tokens);
  EXPECT_TRUE(torch::equal(loaded.model->pflow->denoiser->prefix_pos, model->pflow->denoiser->prefix_pos));
  // A file from a newer build says so.
  auto newer = error_of([&] { load_model(write_version(99, "v99.umf")); });
  EXPECT_NE(newer.find("newer than this build"), std::string::npos) << newer;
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
