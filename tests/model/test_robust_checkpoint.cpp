// Damaged checkpoints and imports by meaning: the content checksum
// catches flipped bytes; a checkpoint of another class count never lands its
// distance row in a class row.
#include <filesystem>
#include <fstream>
#include <random>

#include "model_test_util.hpp"
#include "omnidist/core/error.hpp"
#include "omnidist/model/checkpoint.hpp"
#include "omnidist/model/weights_import.hpp"
#include "test_support.hpp"

using namespace omnidist::model;
using omnidist::test::cfg_path;

namespace {
std::string slurp(const std::string& p) {
  std::ifstream f(p, std::ios::binary);
  return std::string((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
}
void spit(const std::string& p, const std::string& s) { std::ofstream(p, std::ios::binary) << s; }
}  // namespace

TEST_CASE("a checkpoint with flipped bytes is refused on load", "[model][checkpoint][robust]") {
  auto d = omnidist::test::temp_dir("ckpt_flip");
  Checkpoint c;
  c.model["w"] = torch::zeros({1 << 18});  // 1 MiB of zero bytes: a run to damage
  c.model["b"] = torch::arange(10, torch::kFloat32);
  c.epoch = 4;
  c.config_yaml = "model: {nc: 1}\n";
  c.scalars["best_fitness"] = 0.25;
  const std::string good = (d / "good.ckpt").string();
  save_checkpoint(good, c);
  auto back = load_checkpoint(good);  // intact: loads, checksum matches
  CHECK(back.epoch == 4);
  CHECK(torch::equal(back.model.at("b"), c.model.at("b")));

  const std::string bytes = slurp(good);
  const auto run = bytes.find(std::string(4096, '\0'));
  REQUIRE(run != std::string::npos);
  // One flipped bit inside a tensor's storage: the zip/pickle readers accept it.
  std::string one = bytes;
  one[run + 2048] ^= 0x10;
  spit((d / "one.ckpt").string(), one);
  CHECK_THROWS_WITH(load_checkpoint((d / "one.ckpt").string()), Catch::Contains("checksum"));
  // 4000 random flips anywhere: refused, whatever reader notices first.
  std::mt19937 rng(7);
  std::string many = bytes;
  for (int k = 0; k < 4000; ++k) many[rng() % many.size()] ^= char(1 + rng() % 255);
  spit((d / "many.ckpt").string(), many);
  CHECK_THROWS_AS(load_checkpoint((d / "many.ckpt").string()), omnidist::Error);
  // A truncated file too.
  spit((d / "cut.ckpt").string(), bytes.substr(0, bytes.size() / 2));
  CHECK_THROWS_AS(load_checkpoint((d / "cut.ckpt").string()), omnidist::Error);
}

TEST_CASE("an nc=1 checkpoint into an nc=2 model maps head rows by meaning", "[model][import][robust]") {
  torch::manual_seed(11);
  // Ours, nc=1 + distance: 7 rows per anchor, the same count as the official
  // layout of nc=2 (5 + 2): row 6 is distance, not the second class.
  Yolo one(YoloOptions(cfg_path("yolov7-tiny.yaml")).nc(1).distance(true));
  Checkpoint c;
  c.model = state_dict(*one);
  c.config_yaml = "model:\n  nc: 1\n  distance: true\n";
  auto d = omnidist::test::temp_dir("import_meaning");
  const std::string path = (d / "nc1.ckpt").string();
  save_checkpoint(path, c);

  Yolo two(YoloOptions(cfg_path("yolov7-tiny.yaml")).nc(2).distance(true));
  auto before = state_dict(*two);
  for (auto& [k, v] : before) v = v.clone();
  auto rep = import_weights(*two, path);
  INFO(rep.summary());
  CHECK_FALSE(rep.class_count_change.empty());
  CHECK(rep.summary().find("class count changed") != std::string::npos);
  CHECK(rep.partially_loaded.empty());
  CHECK(rep.mismatched.size() == 9);  // 3 × (m.weight, m.bias, im.implicit), left at init
  auto now = state_dict(*two);
  for (int j = 0; j < 3; ++j) {
    const auto w = "model.77.m." + std::to_string(j) + ".weight";
    CHECK(torch::equal(now[w], before[w]));
  }
  CHECK(torch::equal(now["model.0.conv.weight"], c.model["model.0.conv.weight"]));

  // Same class count, the file without the distance row: shared rows copied.
  Yolo nodist(YoloOptions(cfg_path("yolov7-tiny.yaml")).nc(1).distance(false));
  Checkpoint c2;
  c2.model = state_dict(*nodist);
  c2.config_yaml = "model:\n  nc: 1\n  distance: false\n";
  save_checkpoint((d / "nodist.ckpt").string(), c2);
  Yolo target(YoloOptions(cfg_path("yolov7-tiny.yaml")).nc(1).distance(true));
  auto rep2 = import_weights(*target, (d / "nodist.ckpt").string());
  INFO(rep2.summary());
  CHECK(rep2.class_count_change.empty());
  CHECK(rep2.partially_loaded.size() == 9);
  const auto w = "model.77.m.0.weight";
  auto t = state_dict(*target);
  for (int a = 0; a < 3; ++a) CHECK(torch::equal(t[w].narrow(0, a * 7, 6), c2.model[w].narrow(0, a * 6, 6)));

  // nc=2 file into nc=1 + distance (7 rows each): equal shapes, still refused.
  Yolo two_nodist(YoloOptions(cfg_path("yolov7-tiny.yaml")).nc(2).distance(false));
  Checkpoint c3;
  c3.model = state_dict(*two_nodist);
  c3.config_yaml = "model: {nc: 2, distance: false}\n";
  save_checkpoint((d / "nc2.ckpt").string(), c3);
  Yolo one_b(YoloOptions(cfg_path("yolov7-tiny.yaml")).nc(1).distance(true));
  auto rep3 = import_weights(*one_b, (d / "nc2.ckpt").string());
  CHECK_FALSE(rep3.class_count_change.empty());
  CHECK(rep3.mismatched.size() == 9);
}

TEST_CASE("fuzz finding: a 1.7 KB checkpoint whose memo index asks LibTorch for 31 GB", "[model][checkpoint][robust]") {
  const std::string dir = std::string(OMNIDIST_SOURCE_DIR) + "/tests/model/fuzz_regressions/";
  // fuzz/fuzz_checkpoint.cpp's first crash: LONG_BINPUT 1952673544 inside
  // data.pkl. The pre-check (model/pickle_file.hpp) refuses it by name.
  const std::string f = dir + "checkpoint_memo_index_31gb.ckpt";
  CHECK_THROWS_WITH(load_checkpoint(f), Catch::Equals(f + ": damaged pickle: memo index beyond the stream"));
  CHECK_THROWS_WITH(read_state_dict_file(f), Catch::Equals(f + ": damaged pickle: memo index beyond the stream"));
  // A zip64 record whose directory offset (with no 0xFFFFFFFF in the plain
  // record) ran miniz's read past the buffer (ASan heap-buffer-overflow).
  const std::string z = dir + "checkpoint_zip64_directory.ckpt";
  CHECK_THROWS_WITH(load_checkpoint(z), Catch::Equals(z + ": damaged zip archive: central directory outside the file"));
  // A storage declared as 4 longs (32 bytes) over a 4-byte record: LibTorch
  // would fill 32 bytes from 4 (ASan heap-buffer-overflow in the checksum).
  const std::string r = dir + "checkpoint_storage_past_record.ckpt";
  CHECK_THROWS_WITH(load_checkpoint(r), Catch::Equals(r + ": damaged checkpoint: storage '2' declares 4 elements of 8 "
                                                          "bytes but its record holds 4 bytes"));
  // Not a zip at all (the legacy format, or garbage).
  auto d = omnidist::test::temp_dir("ckpt_notzip");
  spit((d / "x.ckpt").string(), "\x80\x02}q\x00.");
  CHECK_THROWS_WITH(load_checkpoint((d / "x.ckpt").string()), Catch::Contains("not a torch.save zip archive"));
}

TEST_CASE("fuzz findings: tensor views outside their storage stop at the view check", "[model][checkpoint][robust]") {
  // Made by fuzz_regressions/make_checkpoint_regressions.py: each file's
  // checksum is valid over what the loader would read, so the view check
  // (check_tensor_view), not the checksum, is what refuses it.
  const std::string dir = std::string(OMNIDIST_SOURCE_DIR) + "/tests/model/fuzz_regressions/";
  // Offset 2 pushes a [2, 3] view past the end of its 6-float storage (the
  // checksum used to read past the buffer: ASan heap-buffer-overflow).
  const std::string g = dir + "checkpoint_hash_overflow.ckpt";
  const std::string g_msg = g + ": damaged checkpoint: model['m.0.weight'] (shape [2, 3], strides [3, 1], storage "
                                "offset 2) reads outside its storage of 24 bytes";
  CHECK_THROWS_WITH(load_checkpoint(g), Catch::Equals(g_msg));
  CHECK_THROWS_WITH(read_state_dict_file(g), Catch::Equals(g_msg));
  // Stride 2^62: the highest element's end, byte 2^64 + 12, wrapped to 12 in
  // the 64-bit range the earlier check computed, and passed.
  const std::string st = dir + "checkpoint_hash_strides.ckpt";
  CHECK_THROWS_WITH(load_checkpoint(st), Catch::Equals(st + ": damaged checkpoint: model['m.0.weight'] (shape [2, 3], "
                                                            "strides [4611686018427387904, 1], storage offset 0) reads "
                                                            "outside its storage of 24 bytes"));
  // Intact, from the same generator: a broadcast row (stride 0) at offset 1
  // loads, checksum included, with the values it views.
  auto ok = load_checkpoint(dir + "checkpoint_broadcast_view.ckpt");
  const auto w = ok.model.at("m.0.weight");
  CHECK(w.strides().vec() == std::vector<int64_t>{0, 1});
  CHECK(torch::equal(w, torch::tensor({1.f, 2.f, 3.f}).expand({2, 3})));
  CHECK(ok.strings.at("scheduler") == "cosine");
}
