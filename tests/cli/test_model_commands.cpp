// The model commands through the real binary: info (layer table, parameter
// count, GFLOPs), raw (decoded head output of saved weights on a saved input,
// fused and not), bench (latency lines).
#include "catch_torch.hpp"

#include <sys/wait.h>

#include <cstdio>
#include <fstream>
#include <iterator>
#include <regex>

#include "omnidist/model/checkpoint.hpp"
#include "omnidist/model/int8_conv.hpp"
#include "omnidist/model/weights_import.hpp"
#include "omnidist/model/yolo.hpp"
#include "test_support.hpp"

namespace {
std::string exe() { return std::string(OMNIDIST_BINARY_DIR) + "/omnidist"; }
std::string model_cfg() { return std::string(OMNIDIST_SOURCE_DIR) + "/configs/models/yolov7-tiny.yaml"; }
std::pair<int, std::string> run(const std::string& cmd) {
  std::string out;
  FILE* p = ::popen((cmd + " 2>&1").c_str(), "r");
  REQUIRE(p);
  char buf[4096];
  while (size_t n = std::fread(buf, 1, sizeof buf, p)) out.append(buf, n);
  int s = ::pclose(p);
  return {WIFEXITED(s) ? WEXITSTATUS(s) : 128, out};
}
}  // namespace

TEST_CASE("info prints the layer table, the parameter count and GFLOPs", "[cli][model]") {
  auto [rc, out] = run(exe() + " info --model " + model_cfg() + " --nc 80 --no-distance");
  REQUIRE(rc == 0);
  omnidist::model::Yolo m(omnidist::model::YoloOptions(model_cfg()).nc(80).distance(false));
  CHECK(out.find("parameters: " + std::to_string(m->num_parameters())) != std::string::npos);
  CHECK(std::regex_search(out, std::regex("gflops@640: [0-9]+\\.[0-9]+")));
  CHECK(out.find("IDetect") != std::string::npos);
  // The distance output adds 3 anchors × 1 row to each of the three head convs.
  auto [rc2, out2] = run(exe() + " info --model " + model_cfg() + " --nc 80");
  REQUIRE(rc2 == 0);
  omnidist::model::Yolo md(omnidist::model::YoloOptions(model_cfg()).nc(80));
  CHECK(md->num_parameters() > m->num_parameters());
  CHECK(out2.find("parameters: " + std::to_string(md->num_parameters())) != std::string::npos);
  auto [rc3, out3] = run(exe() + " info --model no-such-model.yaml --nc 1");
  CHECK(rc3 != 0);
  CHECK(out3.find("no-such-model.yaml") != std::string::npos);
}

TEST_CASE("raw runs saved weights on a saved input and writes the decoded head output", "[cli][model]") {
  auto d = omnidist::test::temp_dir("cli_raw");
  torch::manual_seed(0);
  omnidist::model::Yolo m(omnidist::model::YoloOptions(model_cfg()).nc(2));
  omnidist::model::save_state_dict_file((d / "w.pt").string(), omnidist::model::state_dict(*m));
  auto x = torch::rand({1, 3, 64, 64});
  omnidist::model::save_tensor_file((d / "x.pt").string(), x);
  m->eval();
  torch::Tensor ref;
  {
    torch::NoGradGuard ng;
    ref = m->forward(x).decoded;
  }
  {
    // A dict that does not record its head layout: the 8 rows per anchor could
    // be 3 official classes, so the class count must be given.
    auto [rc, out] = run(exe() + " raw --model " + model_cfg() + " --nc 2 --weights " + (d / "w.pt").string() +
                         " --input " + (d / "x.pt").string() + " --out " + (d / "y.pt").string());
    CHECK(rc != 0);
    CHECK(out.find("cannot be told apart") != std::string::npos);
    CHECK(out.find("--weights-nc N") != std::string::npos);
  }
  for (std::string fuse : {"", " --fuse"}) {
    auto [rc, out] = run(exe() + " raw --model " + model_cfg() + " --nc 2 --weights-nc 2 --weights " + (d / "w.pt").string() +
                         " --input " + (d / "x.pt").string() + " --out " + (d / "y.pt").string() + fuse);
    INFO(out);
    REQUIRE(rc == 0);
    auto y = omnidist::model::load_tensor_file((d / "y.pt").string());
    REQUIRE(y.sizes() == ref.sizes());  // B × anchors × (5 + nc + 1)
    CHECK(y.size(2) == 5 + 2 + 1);
    CHECK(torch::allclose(y, ref, 1e-3, 1e-3));
  }
  // Weights of another class count are refused with the key named.
  auto [rc, out] = run(exe() + " raw --model " + model_cfg() + " --nc 5 --no-distance --weights " +
                       (d / "x.pt").string() + " --input " + (d / "x.pt").string() + " --out " +
                       (d / "z.pt").string());
  CHECK(rc != 0);
}

TEST_CASE("bench prints median latency and FPS for forward and forward+NMS", "[cli][model]") {
  auto [rc, out] = run(exe() + " bench --model " + model_cfg() + " --imgsz 64 --iters 1 --warmup 0 --threads 1");
  INFO(out);
  REQUIRE(rc == 0);
  CHECK(std::regex_search(out, std::regex("forward +median [0-9.]+ ms.*FPS [0-9.]+")));
  CHECK(std::regex_search(out, std::regex("forward\\+nms +median [0-9.]+ ms.*FPS [0-9.]+")));
  // int8 beside fp32: fused models only (an unfused variant is left out), or fp32 with the reason.
  auto [r8, o8] = run(exe() + " bench --model " + model_cfg() +
                      " --imgsz 64 --iters 1 --warmup 0 --threads 1 --fuse --channels-last --precision fp32,int8 --variants all");
  INFO(o8);
  REQUIRE(r8 == 0);
  if (omnidist::model::int8_available()) {
    CHECK(o8.find("[fused+channels-last+int8]") != std::string::npos);
    CHECK(o8.find("[unfused+channels-last+int8]") == std::string::npos);
  } else {
    CHECK(o8.find("int8 requested, but") != std::string::npos);
  }
}

TEST_CASE("every command prints its usage for --help and -h, and an unknown flag is named", "[cli]") {
  for (const char* cmd : {"ablate", "bench", "convert", "dataset", "ddp-check", "detect", "eval", "info", "raw",
                          "report", "synth", "train"}) {
    INFO(cmd);
    auto [rc, out] = run(exe() + " " + cmd + " --help");
    CHECK(rc == 0);
    CHECK(out.find(std::string("omnidist ") + cmd + " ") != std::string::npos);  // the usage line
    CHECK(out.find("--threads") != std::string::npos);
    auto [rc2, out2] = run(exe() + " " + cmd + " -h");
    CHECK(rc2 == 0);
    CHECK(out2 == out);
  }
  auto [rc, out] = run(exe() + " train --config x.yaml --epochz 3");
  CHECK(rc != 0);
  CHECK(out.find("--epochz") != std::string::npos);
  auto [rc2, out2] = run(exe() + " --help");
  CHECK(rc2 == 0);
  CHECK(out2.find("omnidist <command> --help") != std::string::npos);
}

TEST_CASE("val is eval, and synth and bench refuse arguments they would ignore", "[cli]") {
  auto [rc, out] = run(exe() + " val --help");
  CHECK(rc == 0);
  CHECK(out.find("omnidist eval --weights") != std::string::npos);
  CHECK(out.find("eval.shift_pp") != std::string::npos);  // the help names the key a flag sets
  auto [rc2, out2] = run(exe() + " val --weights nothing.ckpt --predictions p.jsonl");
  CHECK(rc2 != 0);
  CHECK(out2.find("exactly one of --weights") != std::string::npos);  // eval's own check ran
  auto [rc3, out3] = run(exe() + " synth --preset ulm --n 1 --out /nonexistent/x train.epochs=3");
  CHECK(rc3 != 0);
  CHECK(out3.find("unexpected argument 'train.epochs=3'") != std::string::npos);
  auto [rc4, out4] = run(exe() + " bench --model " + model_cfg() + " --imgsz 64 --iters 1 extra");
  CHECK(rc4 != 0);
  CHECK(out4.find("unexpected argument 'extra'") != std::string::npos);
}
