// Checkpoint round trip, refusal of another architecture, dict import
// (C++- and Python-written), extra-row copy.
#include <cstdlib>
#include <filesystem>

#include "model_test_util.hpp"
#include "test_support.hpp"
#include "omnidist/core/error.hpp"
#include "omnidist/model/checkpoint.hpp"
#include "omnidist/model/torch_compat.hpp"
#include "omnidist/model/weights_import.hpp"

using namespace omnidist::model;
using omnidist::test::cfg_path;

namespace {
std::string tmp(const std::string& name) {
  auto dir = std::filesystem::path(OMNIDIST_BINARY_DIR) / "test_tmp";
  std::filesystem::create_directories(dir);
  return (dir / name).string();
}
bool same_state(const StateDict& a, const StateDict& b) {
  if (a.size() != b.size()) return false;
  for (const auto& [k, v] : a)
    if (!b.count(k) || !torch::equal(v, b.at(k))) return false;
  return true;
}
}  // namespace

TEST_CASE("checkpoint round trip with EMA, optimizer and extras", "[model][checkpoint]") {
  torch::manual_seed(3);
  Yolo net(YoloOptions(cfg_path("yolov7-tiny.yaml")).nc(2).camera_height(true));
  Yolo ema(YoloOptions(cfg_path("yolov7-tiny.yaml")).nc(2).camera_height(true));
  torch::optim::SGD sgd(net->parameters(), torch::optim::SGDOptions(0.01).momentum(0.9).nesterov(true));
  // One step so the optimizer has momentum buffers.
  auto out = net->forward(torch::rand({1, 3, 64, 64}));
  (out.levels[0].sum() + out.height_logit.sum()).backward();
  sgd.step();

  Checkpoint c;
  c.model = state_dict(*net);
  c.ema = state_dict(*ema);
  c.optimizer = serialize_optimizer(sgd);
  c.epoch = 7;
  c.config_yaml = "model:\n  cfg: yolov7-tiny.yaml\n";
  c.tensors["rng"] = torch::arange(10, torch::kUInt8);
  c.strings["scheduler"] = "cosine";
  c.scalars["best_fitness"] = 0.25;
  const auto path = tmp("round.ckpt");
  save_checkpoint(path, c);
  CHECK_FALSE(std::filesystem::exists(path + ".tmp"));

  Checkpoint r = load_checkpoint(path);
  CHECK(r.epoch == 7);
  CHECK(r.config_yaml == c.config_yaml);
  CHECK(same_state(r.model, c.model));
  CHECK(same_state(r.ema, c.ema));
  CHECK(torch::equal(r.tensors.at("rng"), c.tensors.at("rng")));
  CHECK(r.strings.at("scheduler") == "cosine");
  CHECK(r.scalars.at("best_fitness") == 0.25);
  CHECK(r.optimizer == c.optimizer);

  Yolo net2(YoloOptions(cfg_path("yolov7-tiny.yaml")).nc(2).camera_height(true));
  load_model_state(*net2, r);
  CHECK(same_state(state_dict(*net2), c.model));
  torch::optim::SGD sgd2(net2->parameters(), torch::optim::SGDOptions(0.01).momentum(0.9).nesterov(true));
  deserialize_optimizer(sgd2, r.optimizer);
  // Same momentum state: one more identical step keeps both models equal
  // (a fresh optimizer would not, its first step has no momentum).
  auto x = torch::rand({1, 3, 64, 64});
  for (auto* pair : {&sgd, &sgd2}) pair->zero_grad();
  auto o1 = net->forward(x);
  auto o2 = net2->forward(x);
  (o1.levels[0].sum() + o1.height_logit.sum()).backward();
  (o2.levels[0].sum() + o2.height_logit.sum()).backward();
  sgd.step();
  sgd2.step();
  auto s1 = state_dict(*net), s2 = state_dict(*net2);
  CHECK(torch::allclose(s1["model.77.m.0.weight"], s2["model.77.m.0.weight"]));
  CHECK(torch::allclose(s1["model.0.conv.weight"], s2["model.0.conv.weight"]));
}

TEST_CASE("a checkpoint of another architecture is refused by key", "[model][checkpoint]") {
  Yolo tiny(YoloOptions(cfg_path("yolov7-tiny.yaml")).nc(2));
  Checkpoint c;
  c.model = state_dict(*tiny);
  const auto path = tmp("tiny.ckpt");
  save_checkpoint(path, c);
  auto r = load_checkpoint(path);
  Yolo other(YoloOptions(cfg_path("yolov7-tiny.yaml")).nc(3));
  try {
    load_model_state(*other, r);
    FAIL("loaded a nc=2 checkpoint into nc=3");
  } catch (const omnidist::Error& e) {
    const std::string msg = e.what();
    INFO(msg);
    CHECK(msg.find("model.77.m.0.weight") != std::string::npos);
    CHECK(msg.find("[24, 128, 1, 1]") != std::string::npos);
  }
  Yolo withh(YoloOptions(cfg_path("yolov7-tiny.yaml")).nc(2).camera_height(true));
  CHECK_THROWS_WITH(load_model_state(*withh, r), Catch::Contains("missing: height_head.0.bias"));
  // A plain dict is not a checkpoint.
  save_state_dict_file(tmp("plain.pt"), c.model);
  CHECK_THROWS_WITH(load_checkpoint(tmp("plain.pt")), Catch::Contains("not an OmniDist checkpoint"));
}

TEST_CASE("dict import round trip (torch::pickle_save)", "[model][import]") {
  torch::manual_seed(4);
  Yolo src(YoloOptions(cfg_path("yolov7-tiny.yaml")).nc(2).distance(false));
  auto sd = state_dict(*src);
  sd["model.0.conv.weight"] = sd["model.0.conv.weight"].to(torch::kDouble);  // a foreign dtype still loads
  save_state_dict_file(tmp("tiny_nc2.pt"), sd, head_layout(*src));

  Yolo dst(YoloOptions(cfg_path("yolov7-tiny.yaml")).nc(2).distance(false));
  HeadLayout recorded;
  read_state_dict_file(tmp("tiny_nc2.pt"), &recorded);
  CHECK(recorded.nc == 2);
  CHECK(recorded.extras == 0);
  auto rep = import_weights(*dst, tmp("tiny_nc2.pt"));
  INFO(rep.summary());
  CHECK(rep.complete());
  CHECK(rep.partially_loaded.empty());
  CHECK(rep.unexpected.empty());
  CHECK(rep.loaded.size() == sd.size());
  for (const auto& [k, v] : state_dict(*dst)) CHECK(torch::equal(v, sd[k].to(v.dtype())));
  // Our checkpoint is accepted too (EMA preferred).
  Checkpoint c;
  c.model = state_dict(*dst);
  save_checkpoint(tmp("as_ckpt.ckpt"), c);
  CHECK(read_state_dict_file(tmp("as_ckpt.ckpt")).size() == sd.size());
}

TEST_CASE("head rows are shared with the official head, extras left at init", "[model][import]") {
  torch::manual_seed(5);
  // Official layout: no = 5 + nc; ours: 5 + nc + 1 (distance) per anchor.
  Yolo official(YoloOptions(cfg_path("yolov7-tiny.yaml")).nc(2).distance(false));
  Yolo ours(YoloOptions(cfg_path("yolov7-tiny.yaml")).nc(2).distance(true));
  auto before = state_dict(*ours);
  for (auto& [k, v] : before) v = v.clone();
  auto sd = state_dict(*official);
  sd["model.77.stray"] = torch::zeros({1});
  sd["model.0.conv.weight"] = torch::zeros({1, 2, 3, 3});
  auto rep = import_state_dict(*ours, sd, HeadLayout{2, 0});
  INFO(rep.summary());
  CHECK(rep.unexpected == std::vector<std::string>{"model.77.stray"});
  REQUIRE(rep.mismatched.size() == 1);
  CHECK(rep.mismatched[0].key == "model.0.conv.weight");
  CHECK(rep.mismatched[0].theirs == std::vector<int64_t>({1, 2, 3, 3}));
  CHECK(rep.mismatched[0].ours == std::vector<int64_t>({32, 3, 3, 3}));
  CHECK(rep.missing.empty());
  CHECK(rep.partially_loaded.size() == 9);  // 3 × (m.weight, m.bias, im.implicit)
  auto now = state_dict(*ours);
  for (int j = 0; j < 3; ++j) {
    const auto w = "model.77.m." + std::to_string(j) + ".weight";
    const auto b = "model.77.m." + std::to_string(j) + ".bias";
    const auto im = "model.77.im." + std::to_string(j) + ".implicit";
    for (int a = 0; a < 3; ++a) {
      CHECK(torch::equal(now[w].narrow(0, a * 8, 7), sd[w].narrow(0, a * 7, 7)));
      CHECK(torch::equal(now[b].narrow(0, a * 8, 7), sd[b].narrow(0, a * 7, 7)));
      CHECK(torch::equal(now[im].narrow(1, a * 8, 7), sd[im].narrow(1, a * 7, 7)));
      // The distance row keeps its init.
      CHECK(torch::equal(now[w].narrow(0, a * 8 + 7, 1), before[w].narrow(0, a * 8 + 7, 1)));
      CHECK(torch::equal(now[b].narrow(0, a * 8 + 7, 1), before[b].narrow(0, a * 8 + 7, 1)));
    }
  }
  // The mismatched tensor is left untouched.
  CHECK(torch::equal(now["model.0.conv.weight"], before["model.0.conv.weight"]));
  // Another nc is a mismatch, never a partial copy.
  Yolo nc3(YoloOptions(cfg_path("yolov7-tiny.yaml")).nc(3).distance(true));
  auto rep3 = import_state_dict(*nc3, state_dict(*official), head_layout(*official));
  CHECK(rep3.partially_loaded.empty());
  CHECK(rep3.mismatched.size() == 9);
}

TEST_CASE("a plain dict's head is mapped by the layout it records, or refused when it records none",
          "[model][import]") {
  torch::manual_seed(6);
  auto nc_dist = [](int nc, bool dist) { return Yolo(YoloOptions(cfg_path("yolov7-tiny.yaml")).nc(nc).distance(dist)); };
  const auto clone_all = [](StateDict sd) {
    for (auto& [k, v] : sd) v = v.clone();
    return sd;
  };
  const std::string w0 = "model.77.m.0.weight";
  // A 2-class distance head (8 rows per anchor) has the rows of a 3-class
  // official head: recorded, it is another class count and stays at init.
  Yolo two_d = nc_dist(2, true);
  save_state_dict_file(tmp("two_d.pt"), state_dict(*two_d), head_layout(*two_d));
  save_state_dict_file(tmp("two_d_plain.pt"), state_dict(*two_d));
  Yolo three = nc_dist(3, false);
  const auto before = clone_all(state_dict(*three));
  auto rep = import_weights(*three, tmp("two_d.pt"));
  INFO(rep.summary());
  CHECK(rep.class_count_change == "file has 2 classes, model 3: detection head left at init");
  CHECK(rep.mismatched.size() == 9);
  CHECK(torch::equal(state_dict(*three)[w0], before.at(w0)));
  CHECK(torch::equal(state_dict(*three)["model.0.conv.weight"], state_dict(*two_d)["model.0.conv.weight"]));
  // Unrecorded, it is refused before anything is copied, naming the key to set.
  Yolo three_b = nc_dist(3, false);
  const auto before_b = clone_all(state_dict(*three_b));
  CHECK_THROWS_WITH(import_weights(*three_b, tmp("two_d_plain.pt")),
                    Catch::StartsWith(tmp("two_d_plain.pt") + ": ") && Catch::Contains("cannot be told apart") &&
                        Catch::Contains("' has 8 rows per anchor, box 4 + objectness 1 + 3 that are classes") &&
                        Catch::Contains("(3 official classes, or 2 classes and a distance, ...)") &&
                        Catch::Contains("model.weights_nc=N"));
  for (const auto& [k, v] : state_dict(*three_b)) CHECK(torch::equal(v, before_b.at(k)));
  // model.weights_nc says it: the same file then maps by meaning.
  auto rep_nc = import_weights(*three_b, tmp("two_d_plain.pt"), 2);
  CHECK(rep_nc.class_count_change == "file has 2 classes, model 3: detection head left at init");
  // ... and a wrong model.weights_nc against a recorded layout is an error naming both.
  CHECK_THROWS_WITH(import_weights(*three_b, tmp("two_d.pt"), 3),
                    Catch::Contains("records a head of 2 classes, model.weights_nc says 3"));
  // Into a 2-class distance model, weights_nc = 2 copies every row in place.
  Yolo two_d_b = nc_dist(2, true);
  auto rep_same = import_weights(*two_d_b, tmp("two_d_plain.pt"), 2);
  CHECK(rep_same.complete());
  CHECK(rep_same.class_count_change.empty());
  CHECK(torch::equal(state_dict(*two_d_b)[w0], state_dict(*two_d)[w0]));

  // An official nc=2 head (7 rows) into nc=1 + distance (7 rows): the car row
  // must not become the distance row.
  Yolo two = nc_dist(2, false);
  save_state_dict_file(tmp("two.pt"), state_dict(*two), head_layout(*two));
  save_state_dict_file(tmp("two_plain.pt"), state_dict(*two));
  Yolo one_d = nc_dist(1, true);
  const auto before_one = clone_all(state_dict(*one_d));
  auto rep1 = import_weights(*one_d, tmp("two.pt"));
  CHECK(rep1.class_count_change == "file has 2 classes, model 1: detection head left at init");
  CHECK(torch::equal(state_dict(*one_d)[w0], before_one.at(w0)));
  CHECK_THROWS_WITH(import_weights(*one_d, tmp("two_plain.pt")), Catch::Contains("cannot be told apart"));

  // A head with fewer rows than 5 + nc is another class count under any reading.
  Yolo one = nc_dist(1, false);
  save_state_dict_file(tmp("one_plain.pt"), state_dict(*one));
  Yolo three_c = nc_dist(3, true);
  auto rep_few = import_weights(*three_c, tmp("one_plain.pt"));
  CHECK(rep_few.class_count_change ==
        "file's head has 6 rows per anchor, fewer than 5 + the model's 3 classes: detection head left at init");

  // A recorded layout that is not one is an error naming the file and the key.
  StateDict bad = state_dict(*one);
  bad[kHeadLayoutKey] = torch::tensor({1.5, 0.0});
  save_state_dict_file(tmp("bad_layout.pt"), bad);
  CHECK_THROWS_WITH(read_state_dict_file(tmp("bad_layout.pt")),
                    Catch::StartsWith(tmp("bad_layout.pt") + ": 'omnidist.head_layout' must be two integers"));
  bad[kHeadLayoutKey] = torch::tensor({int64_t(-1), int64_t(0)});
  save_state_dict_file(tmp("bad_layout.pt"), bad);
  CHECK_THROWS_WITH(read_state_dict_file(tmp("bad_layout.pt")), Catch::Contains("is not a head layout"));
}

TEST_CASE("dict written by Python torch.save imports", "[model][import][python]") {
  const char* py = "/usr/bin/python3";
  if (!std::filesystem::exists(py) || std::system("/usr/bin/python3 -c 'import torch' >/dev/null 2>&1") != 0) {
    OD_SKIP_MISSING("/usr/bin/python3 with torch (Debian python3-torch)");
  }
  Yolo ours(YoloOptions(cfg_path("yolov7-tiny.yaml")).nc(1).distance(true));
  // Python writes a dict whose head is the official (no-distance) shape and whose
  // other tensors are filled with known values, as the converter script would.
  std::string script = tmp("write_dict.py");
  {
    std::ofstream f(script);
    f << "import sys, torch\n"
         "shapes = {}\n"
         "for line in open(sys.argv[1]):\n"
         "    k, s = line.split()\n"
         "    shapes[k] = [int(v) for v in s.split(',')] if s != '-' else []\n"
         "d = {}\n"
         "for i, (k, s) in enumerate(sorted(shapes.items())):\n"
         "    if k.endswith('num_batches_tracked'):\n"
         "        d[k] = torch.tensor(i, dtype=torch.long)\n"
         "    else:\n"
         "        n = 1\n"
         "        for v in s: n *= v\n"
         "        d[k] = (torch.arange(n, dtype=torch.float32) * 1e-3 + i).reshape(s)\n"
         "torch.save(d, sys.argv[2])\n";
  }
  {
    std::ofstream f(tmp("shapes.txt"));
    for (auto& [k, v] : state_dict(*ours)) {
      auto s = v.sizes().vec();
      if (k.find("model.77.m.") == 0 || k.find("model.77.im.") == 0) {
        const int d = k.find(".im.") != std::string::npos ? 1 : 0;
        s[d] = 3 * 6;  // official no = 5 + nc
      }
      f << k << " ";
      if (s.empty()) f << "-";
      for (std::size_t i = 0; i < s.size(); ++i) f << (i ? "," : "") << s[i];
      f << "\n";
    }
  }
  const std::string out = tmp("py_dict.pt");
  const std::string cmd = std::string(py) + " " + script + " " + tmp("shapes.txt") + " " + out;
  REQUIRE(std::system(cmd.c_str()) == 0);
  // Unmarked, its 6 rows per anchor could be 1 class + 1 extra as well as the
  // official 1 class: refused. The converter (which accepts a plain state dict
  // with --nc) records the layout.
  CHECK_THROWS_WITH(import_weights(*ours, out), Catch::Contains("cannot be told apart"));
  const std::string converted = tmp("py_dict_converted.pt");
  const std::string conv = std::string(py) + " " + OMNIDIST_SOURCE_DIR + "/scripts/convert_yolov7_weights.py " + out +
                           " " + converted;
  CHECK(std::system((conv + " >/dev/null 2>&1").c_str()) != 0);  // a plain dict needs --nc
  REQUIRE(std::system((conv + " --nc 1 >/dev/null").c_str()) == 0);
  HeadLayout layout;
  read_state_dict_file(converted, &layout);
  CHECK(layout.nc == 1);
  CHECK(layout.extras == 0);
  auto rep = import_weights(*ours, converted);
  INFO(rep.summary());
  CHECK(rep.complete());
  CHECK(rep.unexpected.empty());
  CHECK(rep.partially_loaded.size() == 9);
  auto now = state_dict(*ours);
  auto sd = read_state_dict_file(out);
  CHECK(torch::equal(now["model.0.conv.weight"], sd["model.0.conv.weight"]));
  CHECK(torch::equal(now["model.77.m.2.bias"].narrow(0, 7, 6), sd["model.77.m.2.bias"].narrow(0, 6, 6)));
}
