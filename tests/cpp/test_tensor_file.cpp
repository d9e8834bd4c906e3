// The data-only weight file: a round trip returns every byte; a file that is
// damaged, truncated, foreign or that lies about its layout is refused with a
// DataError naming the file and the problem, before any of its bytes are used.
#include <filesystem>
#include <fstream>

#include <gtest/gtest.h>

#define XXH_INLINE_ALL
#include <xxhash.h>

#include "umf/core/error.h"
#include "umf/core/tensor_file.h"

using namespace umf;
namespace fs = std::filesystem;

namespace {
struct TensorFileTest : ::testing::Test {
  fs::path dir;
  void SetUp() override {
    dir = fs::temp_directory_path() / ("umf_tensor_file_" + std::to_string(::getpid()));
    fs::create_directories(dir);
  }
  void TearDown() override { fs::remove_all(dir); }
  std::string path(const std::string& name) const { return (dir / name).string(); }

  std::vector<float> weights = {1.5f, -2.0f, 3.25f, 0.0f, 7.0f, 8.0f};
  std::vector<int64_t> ids = {4, 5, 6};

  std::string write_good(const std::string& name) {
    write_tensor_file(path(name), "test-format", 7, {{"note", "hello"}},
                      {{"w", TensorDtype::kFloat32, {2, 3}, weights.data(), weights.size() * 4},
                       {"ids", TensorDtype::kInt64, {3}, ids.data(), ids.size() * 8}});
    return path(name);
  }
  static std::string read_bytes(const std::string& p) {
    std::ifstream in(p, std::ios::binary);
    return {std::istreambuf_iterator<char>(in), {}};
  }
  static void write_bytes(const std::string& p, const std::string& bytes) {
    std::ofstream(p, std::ios::binary) << bytes;
  }
  static void put_u64(std::string& s, size_t at, uint64_t v) {
    for (int i = 0; i < 8; ++i) s[at + i] = static_cast<char>((v >> (8 * i)) & 0xff);
  }
  // A file with the given header text (its checksum made right) and data.
  static void write_raw(const std::string& p, const std::string& header, const std::string& data) {
    std::string s = "UMFTNSR1" + std::string(16, '\0') + header;
    put_u64(s, 8, header.size());
    put_u64(s, 16, XXH3_64bits(header.data(), header.size()));
    s.resize((s.size() + 63) / 64 * 64, '\0');
    write_bytes(p, s + data);
  }
  // The good file's header, parsed, to be edited into a lie.
  nlohmann::json good_header() {
    auto bytes = read_bytes(write_good("src.umft"));
    uint64_t n = 0;
    for (int i = 7; i >= 0; --i) n = (n << 8) | static_cast<unsigned char>(bytes[8 + i]);
    return nlohmann::json::parse(bytes.substr(24, n));
  }
  std::string good_data() {
    auto bytes = read_bytes(write_good("src.umft"));
    uint64_t n = 0;
    for (int i = 7; i >= 0; --i) n = (n << 8) | static_cast<unsigned char>(bytes[8 + i]);
    return bytes.substr((24 + n + 63) / 64 * 64);
  }
  std::string error_of(const std::string& p) {
    try {
      TensorFile::open(p, "test-format");
    } catch (const DataError& e) {
      return e.what();
    }
    return "no DataError";
  }
};
}  // namespace

TEST_F(TensorFileTest, RoundTripReturnsEveryByte) {
  auto f = TensorFile::open(write_good("a.umft"), "test-format");
  EXPECT_EQ(f.version(), 7);
  EXPECT_EQ(f.metadata().at("note"), "hello");
  const auto& w = f.at("w");
  EXPECT_EQ(w.dtype, TensorDtype::kFloat32);
  EXPECT_EQ(w.shape, (std::vector<int64_t>{2, 3}));
  ASSERT_EQ(w.bytes, weights.size() * 4);
  EXPECT_EQ(std::memcmp(w.data, weights.data(), w.bytes), 0);
  EXPECT_EQ(std::memcmp(f.at("ids").data, ids.data(), 24), 0);
  EXPECT_EQ(reinterpret_cast<uintptr_t>(w.data) % 64, 0u);  // aligned for any dtype
  EXPECT_TRUE(TensorFile::has_magic(path("a.umft")));
  EXPECT_FALSE(fs::exists(path("a.umft.tmp") + std::to_string(::getpid())));
}

TEST_F(TensorFileTest, WriterRefusesBytesThatDoNotMatchTheShape) {
  EXPECT_THROW(write_tensor_file(path("x"), "f", 1, {}, {{"w", TensorDtype::kFloat32, {2, 2}, weights.data(), 12}}),
               InvalidArgument);
  EXPECT_THROW(write_tensor_file(path("x"), "f", 1, {},
                                 {{"w", TensorDtype::kFloat32, {1}, weights.data(), 4},
                                  {"w", TensorDtype::kFloat32, {1}, weights.data(), 4}}),
               InvalidArgument);
  EXPECT_FALSE(fs::exists(path("x")));
}

TEST_F(TensorFileTest, AnyFlippedByteIsRefused) {
  const auto bytes = read_bytes(write_good("good.umft"));
  int refused = 0;
  // Every byte of the prelude and header and each tensor's bytes (padding
  // bytes carry nothing and are not checked).
  for (size_t i = 0; i < bytes.size(); ++i) {
    auto damaged = bytes;
    damaged[i] = static_cast<char>(damaged[i] ^ 0x10);
    write_bytes(path("bad.umft"), damaged);
    try {
      TensorFile::open(path("bad.umft"), "test-format");  // opens only when the byte was padding
    } catch (const DataError& e) {
      ++refused;
      EXPECT_NE(std::string(e.what()).find(path("bad.umft")), std::string::npos);
    }
  }
  const auto header_end = 24 + good_header().dump().size();
  const size_t data_start = (header_end + 63) / 64 * 64;
  // 24 + header bytes + 24 weight bytes + 24 id bytes are all significant.
  EXPECT_EQ(refused, static_cast<int>(header_end + 48)) << "of " << bytes.size() << " bytes, data at " << data_start;
}

TEST_F(TensorFileTest, LiesAboutLayoutAreRefusedByName) {
  const auto data = good_data();
  auto refuse = [&](nlohmann::json h, const std::string& expect, const std::string& extra_data = "") {
    write_raw(path("lie.umft"), h.dump(), data + extra_data);
    auto e = error_of(path("lie.umft"));
    EXPECT_NE(e.find(expect), std::string::npos) << e;
  };
  auto h = good_header();
  h["tensors"]["w"]["offsets"] = {uint64_t{1} << 28, (uint64_t{1} << 28) + 24};
  refuse(h, "runs past");
  h = good_header();
  h["tensors"]["w"]["offsets"] = {0, 20};
  refuse(h, "do not hold its shape");
  h = good_header();
  h["tensors"]["w"]["shape"] = {int64_t{1} << 62, 4};
  refuse(h, "negative or too large");
  h = good_header();
  h["tensors"]["w"]["shape"] = {-2, -3};
  refuse(h, "negative or too large");
  h = good_header();
  h["tensors"]["ids"]["offsets"] = h["tensors"]["w"]["offsets"];
  h["tensors"]["ids"]["dtype"] = "float32";
  h["tensors"]["ids"]["shape"] = {6};
  h["tensors"]["ids"]["xxh3"] = h["tensors"]["w"]["xxh3"];
  refuse(h, "share bytes");
  h = good_header();
  h["tensors"]["w"]["dtype"] = "pickle";
  refuse(h, "unknown dtype");
  h = good_header();
  h["tensors"]["w"]["offsets"] = {8, 32};
  refuse(h, "aligned");
  h = good_header();
  h["format"] = "other-format";
  refuse(h, "not a test-format file");
  h = good_header();
  h["tensors"]["w"]["xxh3"] = "0000000000000000";
  refuse(h, "checksum mismatch");

  // A header claiming more bytes than the file has.
  auto bytes = read_bytes(write_good("g.umft"));
  put_u64(bytes, 8, uint64_t{1} << 40);
  write_bytes(path("long.umft"), bytes);
  EXPECT_NE(error_of(path("long.umft")).find("runs past the file"), std::string::npos);
  // Deep nesting never reaches the JSON parser.
  write_raw(path("deep.umft"), std::string(100000, '[') + std::string(100000, ']'), "");
  EXPECT_NE(error_of(path("deep.umft")).find("nests deeper"), std::string::npos);
}

TEST_F(TensorFileTest, ForeignAndShortFilesAreRefused) {
  write_bytes(path("json.umft"), "{\"not\": \"a tensor file\"}");
  EXPECT_NE(error_of(path("json.umft")).find("no UMFTNSR1 magic"), std::string::npos);
  write_bytes(path("short.umft"), "UMF");
  EXPECT_NE(error_of(path("short.umft")).find("too short"), std::string::npos);
  EXPECT_NE(error_of(path("absent.umft")).find("cannot open"), std::string::npos);
  EXPECT_NE(error_of(dir.string()).find("not a regular file"), std::string::npos);
  auto bytes = read_bytes(write_good("g.umft"));
  write_bytes(path("cut.umft"), bytes.substr(0, bytes.size() - 10));
  EXPECT_NE(error_of(path("cut.umft")).find("truncated"), std::string::npos);
}
