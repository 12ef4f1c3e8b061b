#include <catch2/catch.hpp>

#include <filesystem>
#include <fstream>

#include "omnidist/core/atomic_file.hpp"
#include "omnidist/core/config.hpp"
#include "omnidist/core/config_resume.hpp"
#include "omnidist/core/text.hpp"

namespace fs = std::filesystem;
using omnidist::Config;

#include "test_support.hpp"

namespace {
fs::path tmpdir(const std::string& name) { return omnidist::test::temp_dir(name); }
void write(const fs::path& p, const std::string& s) { omnidist::test::write_text(p, s); }
}  // namespace

TEST_CASE("defaults parse and have YOLOv7 values", "[config]") {
  Config c = Config::defaults();
  CHECK(c.get<double>("hyp.lr0") == Approx(0.01));
  CHECK(c.get<double>("hyp.momentum") == Approx(0.937));
  CHECK(c.get<int>("train.nbs") == 64);
  CHECK(c.get<std::string>("model.dist_norm") == "linear");
}

TEST_CASE("base inheritance, overrides and unknown keys", "[config]") {
  auto d = tmpdir("cfg");
  write(d / "a.yaml", "train:\n  epochs: 7\n  batch: 4\nhyp:\n  lr0: 0.02\n");
  write(d / "b.yaml", "base: a.yaml\ntrain:\n  batch: 8\n");
  Config c = Config::load((d / "b.yaml").string(), {"hyp.lr0=0.5", "model.camera_height=true"});
  CHECK(c.get<int>("train.epochs") == 7);       // from base
  CHECK(c.get<int>("train.batch") == 8);        // child wins
  CHECK(c.get<double>("hyp.lr0") == Approx(0.5));  // command line wins
  CHECK(c.get<bool>("model.camera_height"));
  CHECK(c.get<double>("hyp.momentum") == Approx(0.937));  // default

  write(d / "bad.yaml", "base: a.yaml\ntrain:\n  epochz: 3\n");
  try {
    Config::load((d / "bad.yaml").string());
    FAIL("expected an error");
  } catch (const omnidist::ConfigError& e) {
    CHECK(e.key() == "train.epochz");
    CHECK(std::string(e.what()).find("bad.yaml") != std::string::npos);
  }
  CHECK_THROWS_AS(Config::load((d / "a.yaml").string(), {"nope.x=1"}), omnidist::ConfigError);
  // free-form sections accept anything
  write(d / "ff.yaml", "ablation:\n  anything:\n    goes: 1\n");
  CHECK(Config::load((d / "ff.yaml").string()).get<int>("ablation.anything.goes") == 1);
}

TEST_CASE("YAML syntax errors name file and line", "[config]") {
  auto d = tmpdir("cfgsyn");
  write(d / "s.yaml", "train:\n  epochs: 3\n  batch: [1, 2\n");
  try {
    Config::load((d / "s.yaml").string());
    FAIL("expected an error");
  } catch (const omnidist::InputError& e) {
    CHECK(e.file().find("s.yaml") != std::string::npos);
    CHECK(e.line() >= 3);
  }
  write(d / "loop1.yaml", "base: loop2.yaml\n");
  write(d / "loop2.yaml", "base: loop1.yaml\n");
  CHECK_THROWS_AS(Config::load((d / "loop1.yaml").string()), omnidist::InputError);
  CHECK_THROWS_AS(Config::load((d / "missing.yaml").string()), omnidist::InputError);
}

TEST_CASE("did you mean: the closest name within a typo's distance, else nothing", "[config]") {
  using omnidist::closest_match;
  const std::vector<std::string> keys{"epochs", "batch", "nbs", "patience", "exist_ok"};
  CHECK(closest_match("epochz", keys) == "epochs");
  CHECK(closest_match("btach", keys) == "batch");    // a transposition is one edit
  CHECK(closest_match("Epochs", keys) == "epochs");  // case does not count
  CHECK(closest_match("nb", keys) == "nbs");
  CHECK(closest_match("lr0", keys).empty());         // nothing close
  CHECK(closest_match("xyz", keys).empty());
  CHECK(closest_match("tst", {"train", "val", "test"}) == "test");
  CHECK(omnidist::did_you_mean("paitence", keys) == "; did you mean 'patience'?");
  CHECK(omnidist::did_you_mean("zzzzzz", keys).empty());
  // Unknown config keys carry it.
  CHECK_THROWS_WITH(Config::defaults({"train.epochz=3"}), Catch::Contains("unknown key (set in command line); did you mean 'epochs'?"));
}

TEST_CASE("a key given twice in one mapping is an error naming both lines", "[config]") {
  auto d = tmpdir("cfgdup");
  write(d / "dup.yaml", "train:\n  epochs: 3\n  batch: 4\n  epochs: 5\n");
  try {
    Config::load((d / "dup.yaml").string());
    FAIL("expected an error");
  } catch (const omnidist::InputError& e) {
    CHECK(e.line() == 4);
    CHECK(std::string(e.what()).find("key 'epochs' appears twice in one mapping (first at line 2)") !=
          std::string::npos);
  }
  // The same key in two different sections is no repeat.
  write(d / "ok.yaml", "train:\n  epochs: 3\nablation:\n  x:\n    epochs: 5\n");
  CHECK(Config::load((d / "ok.yaml").string()).get<int>("train.epochs") == 3);
  write(d / "top.yaml", "hyp:\n  lr0: 0.1\nhyp:\n  lrf: 0.2\n");
  CHECK_THROWS_WITH(Config::load((d / "top.yaml").string()), Catch::Contains("key 'hyp' appears twice"));
}

TEST_CASE("typed getters, diff and dump round trip", "[config]") {
  Config a = Config::defaults({"train.epochs=5"});
  CHECK_THROWS_AS(a.get<int>("model.cfg"), omnidist::ConfigError);
  CHECK_THROWS_AS(a.get<int>("train.nothing"), omnidist::ConfigError);
  CHECK(a.get<int>("train.nothing", 3) == 3);
  Config b = Config::from_string(a.dump());
  CHECK(Config::diff(a, b).empty());
  b.apply_override("train.epochs=6");
  b.apply_override("hyp.lr0=0.1");
  auto d = Config::diff(a, b);
  REQUIRE(d.size() == 2);
  CHECK(d[0] == "hyp.lr0");
  CHECK(d[1] == "train.epochs");
  CHECK(Config::diff(a, b, {"train."}).size() == 1);
  b.apply_override("data.names=[a, b]");
  CHECK(b.get<std::vector<std::string>>("data.names").size() == 2);
}

TEST_CASE("resume_config_diff: a key added to default.yaml after a run was saved is no difference at its default",
          "[config]") {
  Config live = Config::defaults({"train.epochs=5"});
  YAML::Node old_root = YAML::Clone(live.root());
  old_root["train"].remove("precision_mode");  // a run saved before the key existed
  old_root["hyp"].remove("lr0");
  const Config saved = Config::from_string(YAML::Dump(old_root));
  REQUIRE(Config::diff(saved, live).size() == 2);  // plain diff sees both as absent
  CHECK(resume_config_diff(saved, live).empty());  // both are at their defaults now
  live.apply_override("hyp.lr0=0.1");  // absent from the saved run and not the default: a difference
  auto d = resume_config_diff(saved, live);
  REQUIRE(d.size() == 1);
  CHECK(d[0] == "hyp.lr0");
  live.apply_override("train.epochs=9");  // present in both: differs as before
  CHECK(resume_config_diff(saved, live).size() == 2);
}

TEST_CASE("atomic write replaces whole files and leaves no temp", "[core]") {
  auto d = tmpdir("atomic");
  auto p = (d / "sub" / "f.txt").string();
  omnidist::write_file_atomic(p, "first");
  omnidist::write_file_atomic(p, "second");
  CHECK(omnidist::read_file(p) == "second");
  int n = 0;
  for (auto& e : fs::directory_iterator(d / "sub")) (void)e, ++n;
  CHECK(n == 1);
  CHECK_THROWS_AS(omnidist::read_file((d / "none").string()), omnidist::InputError);
  // a writer that throws leaves the old file intact
  CHECK_THROWS(omnidist::write_atomic_via(p, [](const std::string& tmp) {
    std::ofstream(tmp) << "partial";
    throw std::runtime_error("killed");
  }));
  CHECK(omnidist::read_file(p) == "second");
}
