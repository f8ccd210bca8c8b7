// The shipped models: the files are upstream's (their checksums), and the
// in-memory Clip rewrite turns upstream's heads into exactly the bytes of the
// OpenCV-4.6-ready heads whose checksums ../shared/models/README.md gives.
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <sstream>
#include <string>

#include <gtest/gtest.h>
#include <openssl/evp.h>

#include "pipeline/detect/detector.h"
#include "pipeline/detect/model_files.h"
#include "pipeline/detect/onnx/clip_rewrite.h"

#ifndef MOTIONTRACK_SOURCE_DIR
#error "MOTIONTRACK_SOURCE_DIR must be defined"
#endif

namespace motiontrack {
namespace {

namespace fs = std::filesystem;
const fs::path kModels = fs::path(MOTIONTRACK_SOURCE_DIR) / "models";

std::string read_file(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

std::string sha256_hex(const std::string& bytes) {
  unsigned char digest[EVP_MAX_MD_SIZE];
  unsigned int n = 0;
  EXPECT_EQ(EVP_Digest(bytes.data(), bytes.size(), digest, &n, EVP_sha256(), nullptr), 1);
  static const char* hex = "0123456789abcdef";
  std::string out;
  for (unsigned i = 0; i < n; ++i) {
    out += hex[digest[i] >> 4];
    out += hex[digest[i] & 15];
  }
  return out;
}

TEST(Models, ShippedFilesMatchTheirChecksums) {
  std::ifstream sums(kModels / "SHA256SUMS");
  ASSERT_TRUE(sums) << "models/SHA256SUMS is missing";
  int checked = 0;
  std::string sum, name;
  while (sums >> sum >> name) {
    SCOPED_TRACE(name);
    ASSERT_TRUE(fs::is_regular_file(kModels / name));
    EXPECT_EQ(sha256_hex(read_file(kModels / name)), sum);
    ++checked;
  }
  EXPECT_EQ(checked, 6); // two backbones, two heads; YOLOX-nano and its class names
}

TEST(Models, RewrittenUpstreamHeadsAreTheOpenCvReadyHeads) {
  // The checksums of the converted heads published with the models.
  const std::pair<const char*, const char*> heads[] = {
      {"nanotrack-v2", "b353464983f1f3e2ca347b026cbc7d8e46fff4e4897b4bd4f9bdfe07446d6f58"},
      {"nanotrack-v3", "26894a7412e9a0592fefc50791a13c3bafd4ad1fc332a96671ce02a1aec239cc"}};
  for (const auto& [kind, sum] : heads) {
    SCOPED_TRACE(kind);
    const auto r = rewrite_clip_as_attributes(read_file(kModels / kind / "upstream-head.onnx"));
    EXPECT_EQ(r.rewritten, std::string(kind) == "nanotrack-v2" ? 12 : 14);
    EXPECT_EQ(sha256_hex(r.model), sum);
  }
}

TEST(Models, BackbonesHaveNoClipToRewrite) {
  for (const char* kind : {"nanotrack-v2", "nanotrack-v3"}) {
    const std::string bytes = read_file(kModels / kind / "backbone.onnx");
    const auto r = rewrite_clip_as_attributes(bytes);
    EXPECT_EQ(r.rewritten, 0);
    EXPECT_EQ(r.model, bytes);
  }
}

TEST(Models, ShippedFolderLoadsAsNanoTrack) {
  for (const auto kind : {DetectorKind::NanoTrackV2, DetectorKind::NanoTrackV3}) {
    DetectorParams p;
    p.kind = kind;
    p.model_dir = (kModels / to_string(kind)).string();
    ASSERT_TRUE(has_nanotrack_model(p.model_dir));
    EXPECT_EQ(nanotrack_head_file(p.model_dir).filename(), "upstream-head.onnx");
    auto d = Detector::create(p); // probes a template and a detection
    EXPECT_EQ(d->name(), to_string(kind));
  }
}

// --- the rewrite on small hand-made graphs ---

void varint(std::string& out, uint64_t v) {
  while (v >= 0x80) {
    out += char((v & 0x7f) | 0x80);
    v >>= 7;
  }
  out += char(v);
}
void bytes_field(std::string& out, int number, const std::string& payload) {
  varint(out, uint64_t(number) << 3 | 2);
  varint(out, payload.size());
  out += payload;
}
std::string float_scalar(const std::string& name, float v) {
  std::string t;
  varint(t, 2 << 3); // data_type = FLOAT
  varint(t, 1);
  bytes_field(t, 8, name);
  std::string raw(4, '\0');
  std::memcpy(raw.data(), &v, 4);
  bytes_field(t, 9, raw);
  return t;
}
std::string node(const std::string& op, std::initializer_list<std::string> inputs,
                 const std::string& output, const std::string& name) {
  std::string n;
  for (const auto& i : inputs)
    bytes_field(n, 1, i);
  bytes_field(n, 2, output);
  bytes_field(n, 3, name);
  bytes_field(n, 4, op);
  return n;
}
std::string model_with(const std::string& graph) {
  std::string m;
  varint(m, 1 << 3); // ir_version
  varint(m, 7);
  bytes_field(m, 7, graph);
  return m;
}

TEST(OnnxClipRewrite, BoundsFromInitialisersAndConstantsBecomeAttributes) {
  std::string g;
  std::string constant = node("Constant", {}, "hi", "c");
  std::string value_attr;
  bytes_field(value_attr, 1, "value");
  bytes_field(value_attr, 5, float_scalar("", 6.0f));
  bytes_field(constant, 5, value_attr);
  bytes_field(g, 1, constant);
  bytes_field(g, 1, node("Clip", {"x", "lo", "hi"}, "y", "clip1"));
  bytes_field(g, 1, node("Clip", {"y", "", "hi"}, "z", "clip2")); // no lower bound
  bytes_field(g, 5, float_scalar("lo", -1.5f));
  const auto r = rewrite_clip_as_attributes(model_with(g));
  EXPECT_EQ(r.rewritten, 2);
  // The rewritten model is again a model the rewrite reads, with nothing left to do.
  const auto again = rewrite_clip_as_attributes(r.model);
  EXPECT_EQ(again.rewritten, 0);
  EXPECT_EQ(again.model, r.model);
  // clip1 carries min -1.5 and max 6; clip2 only max.
  const auto count = [&](const std::string& s) {
    size_t n = 0;
    for (size_t p = r.model.find(s); p != std::string::npos; p = r.model.find(s, p + 1))
      ++n;
    return n;
  };
  EXPECT_EQ(count(std::string("\x0a\x03min", 5)), 1u);
  EXPECT_EQ(count(std::string("\x0a\x03max", 5)), 2u);
}

TEST(OnnxClipRewrite, NonConstantBoundIsRefusedNamingTheNode) {
  std::string g;
  bytes_field(g, 1, node("Clip", {"x", "computed", ""}, "y", "the_clip"));
  try {
    rewrite_clip_as_attributes(model_with(g));
    FAIL() << "accepted a Clip whose bound is not a constant";
  } catch (const OnnxRewriteError& e) {
    EXPECT_NE(std::string(e.what()).find("the_clip"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("computed"), std::string::npos) << e.what();
  }
}

TEST(OnnxClipRewrite, MalformedBytesAreRefusedNotRead) {
  const std::string good = read_file(kModels / "nanotrack-v2" / "upstream-head.onnx");
  ASSERT_GT(good.size(), 1000u);
  // Cut inside the graph, a length that runs past the end, a group wire type.
  EXPECT_THROW(rewrite_clip_as_attributes(good.substr(0, good.size() / 2)), OnnxRewriteError);
  EXPECT_THROW(rewrite_clip_as_attributes(std::string("\x3a\xff\xff\xff\x0f", 5)),
               OnnxRewriteError);
  EXPECT_THROW(rewrite_clip_as_attributes(std::string("\x0b", 1)), OnnxRewriteError);
  EXPECT_THROW(rewrite_clip_as_attributes(std::string(12, '\xff')), OnnxRewriteError);
}

} // namespace
} // namespace motiontrack
