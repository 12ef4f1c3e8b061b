// Flag parsing (tools/cli.hpp, CLI11) through the real binary: a bad command
// line fails before any work and names the flag; --help comes from the
// declarations; key=value words stay config overrides.
#include <catch2/catch.hpp>

#include <string>
#include <utility>
#include <vector>

#include "cli_test_util.hpp"

namespace {
std::string exe() { return std::string(OMNIDIST_BINARY_DIR) + "/omnidist"; }
std::string model_cfg() { return std::string(OMNIDIST_SOURCE_DIR) + "/configs/models/yolov7-tiny.yaml"; }
}  // namespace

TEST_CASE("an unknown flag is an error naming it", "[cli][flags]") {
  auto [rc, out] = omnidist::test::run_capture(exe() + " info --model " + model_cfg() + " --no-such-flag");
  CHECK(rc == 1);
  CHECK(out.find("omnidist info: error: ") != std::string::npos);
  CHECK(out.find("--no-such-flag") != std::string::npos);
  CHECK(out.find("parameters:") == std::string::npos);  // nothing ran
  // A flag of another mode of the same command is refused too, naming it.
  auto [rc2, out2] = omnidist::test::run_capture(exe() + " dataset check /nonexistent --batches 3");
  CHECK(rc2 == 1);
  CHECK(out2.find("--batches is a flag of dataset bench") != std::string::npos);
}

TEST_CASE("a typo in a command, a flag, a config key or a split gets a suggestion", "[cli][flags]") {
  auto [rc, out] = omnidist::test::run_capture(exe() + " trian");
  CHECK(rc == 2);
  CHECK(out.find("unknown command 'trian'; did you mean 'train'?") != std::string::npos);
  auto [rc2, out2] = omnidist::test::run_capture(exe() + " info --model " + model_cfg() + " --nc 1 --fusee");
  CHECK(rc2 == 1);
  CHECK(out2.find("--fusee") != std::string::npos);
  CHECK(out2.find("did you mean '--fuse'?") != std::string::npos);
  auto [rc3, out3] = omnidist::test::run_capture(exe() + " info --model " + model_cfg() + " --nc 1 --zzzzzzzz");
  CHECK(rc3 == 1);
  CHECK(out3.find("did you mean") == std::string::npos);  // nothing close: no guess
  auto [rc4, out4] = omnidist::test::run_capture(exe() + " train train.epochz=3");
  CHECK(rc4 == 1);
  CHECK(out4.find("config key 'train.epochz': unknown key (set in command line); did you mean 'epochs'?") !=
        std::string::npos);
  // predict is detect under the name YOLOv8 users type.
  auto [rc5, out5] = omnidist::test::run_capture(exe() + " predict --help");
  CHECK(rc5 == 0);
  CHECK(out5.find("--source") != std::string::npos);
}

TEST_CASE("a flag takes its value whatever another command's flag of that name is", "[cli][flags]") {
  // `bench --train` takes no value; `convert --train ANN.json` does (the old global
  // list of value-less flags read ANN.json as an operand here).
  const auto d = omnidist::test::temp_dir("flags_coco");
  auto [rc, out] = omnidist::test::run_capture(exe() + " convert --from coco " + (d / "out").string() +
                                               " --d-max 10 --train " + (d / "none.json").string() + " --train-images " +
                                               d.string());
  CHECK(rc == 1);
  CHECK(out.find("none.json") != std::string::npos);  // it got as far as reading the file
  CHECK(out.find("usage:") == std::string::npos);
}

TEST_CASE("a flag without its value is an error naming it", "[cli][flags]") {
  for (const std::string tail : {" --nc", " --nc --fuse"}) {
    INFO(tail);
    auto [rc, out] = omnidist::test::run_capture(exe() + " info --model " + model_cfg() + tail);
    CHECK(rc == 1);
    CHECK(out.find("--nc") != std::string::npos);
    CHECK(out.find("parameters:") == std::string::npos);
  }
  // A value of the wrong type, and a required flag left out, name the flag as well.
  auto [rc, out] = omnidist::test::run_capture(exe() + " info --model " + model_cfg() + " --nc many");
  CHECK(rc == 1);
  CHECK(out.find("--nc") != std::string::npos);
  auto [rc2, out2] = omnidist::test::run_capture(exe() + " info --nc 3");
  CHECK(rc2 == 1);
  CHECK(out2.find("--model") != std::string::npos);
}

TEST_CASE("a numeric flag takes the range of the config key it stands for, before any work", "[cli][flags]") {
  const auto d = omnidist::test::temp_dir("flags_ranges");
  const std::string none = (d / "none.ckpt").string();
  const std::vector<std::pair<std::string, std::string>> cases = {
      {" train --nproc 0", "config key 'distributed.nproc': must be a whole number >= 1, got 0"},
      // The Ultralytics-style shortcuts are the overrides of their keys.
      {" train --epochs 0", "config key 'train.epochs': must be a whole number >= 1, got 0"},
      {" train --batch 0", "config key 'train.batch': must be a whole number >= 1, got 0"},
      {" train --imgsz 16", "config key 'data.imgsz': must be a whole number >= 32, got 16"},
      {" train --name ''", "config key 'name': must be a folder name (not empty, no '/'), got ''"},
      {" train --data " + none + " --project " + d.string(), none},
      {" detect --weights " + none + " --source " + d.string() + " --conf 1",
       "config key 'detect.conf': must be a number in [0, 1), got 1"},
      {" eval --predictions " + none + " eval.match_iou=1",
       "config key 'eval.match_iou': must be a number in [0, 1), got 1"},
      {" export --weights " + none + " --out " + (d / "m.onnx").string() + " --with-nms --iou 1.5",
       "config key 'detect.iou': must be a number in [0, 1], got 1.5"},
      {" bench --model " + model_cfg() + " --conf 1", "config key 'detect.conf': must be a number in [0, 1), got 1"},
  };
  for (const auto& [args, msg] : cases) {
    INFO(args);
    auto [rc, out] = omnidist::test::run_capture(exe() + args);
    CHECK(rc == 1);
    CHECK(out.find(msg) != std::string::npos);
  }
}

TEST_CASE("flag --help lists the declared flags with their help and defaults", "[cli][flags]") {
  auto [rc, out] = omnidist::test::run_capture(exe() + " synth --help");
  CHECK(rc == 0);
  CHECK(out.find("--supersample") != std::string::npos);
  CHECK(out.find("rays per pixel side") != std::string::npos);  // the declaration's help text
  CHECK(out.find("--log-level") != std::string::npos);          // the common flags
  CHECK(out.find("Rig range") != std::string::npos);            // the command's own paragraph
  // A required flag shows no default beside REQUIRED.
  for (std::size_t at = out.find("REQUIRED"); at != std::string::npos; at = out.find("REQUIRED", at + 1)) {
    const std::size_t bol = out.rfind('\n', at) + 1;
    const std::string line = out.substr(bol, out.find('\n', at) - bol);
    INFO(line);
    CHECK(line.find("[") == std::string::npos);
  }
  auto [rc2, out2] = omnidist::test::run_capture(exe() + " train --help");
  CHECK(rc2 == 0);
  CHECK(out2.find("--resume") != std::string::npos);
  CHECK(out2.find("overrides") != std::string::npos);  // the key=value words
}

TEST_CASE("key=value words are overrides and --flag=value is a flag's value", "[cli][flags]") {
  // log_level=warn is an override: the info lines of the run are gone.
  auto [rc, out] = omnidist::test::run_capture(exe() + " info --model=" + model_cfg() + " --nc=2 --log-level=warn");
  CHECK(rc == 0);
  CHECK(out.find("parameters:") != std::string::npos);
  CHECK(out.find("runtime:") == std::string::npos);
  // The value is checked where the config key is applied.
  auto [rc2, out2] = omnidist::test::run_capture(exe() + " info --model " + model_cfg() + " --log-level loud");
  CHECK(rc2 == 1);
  CHECK(out2.find("unknown log level 'loud'") != std::string::npos);
}
