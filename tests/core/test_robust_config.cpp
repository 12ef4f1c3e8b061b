// Hostile configs and files: numeric ranges named by key, a scalar
// where a section belongs, a UTF-8 BOM, the run-folder lock, the signal guard.
#include <catch2/catch.hpp>

#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cmath>
#include <functional>
#include <set>
#include <tuple>
#include <vector>

#include "omnidist/core/atomic_file.hpp"
#include "omnidist/core/config.hpp"
#include "omnidist/core/config_ranges.hpp"
#include "omnidist/core/interrupt.hpp"
#include "omnidist/core/run_lock.hpp"
#include "omnidist/core/text.hpp"
#include "test_support.hpp"

using omnidist::Config;

TEST_CASE("numeric config values out of range are errors naming the key", "[core][config][robust]") {
  CHECK_THROWS_WITH(Config::defaults({"train.nbs=0"}), Catch::Contains("'train.nbs'") && Catch::Contains(">= 1"));
  CHECK_THROWS_WITH(Config::defaults({"train.batch=0"}), Catch::Contains("'train.batch'"));
  CHECK_THROWS_WITH(Config::defaults({"hyp.lr0=-1"}), Catch::Contains("'hyp.lr0'"));
  CHECK_THROWS_WITH(Config::defaults({"hyp.lr0=.inf"}), Catch::Contains("'hyp.lr0'"));
  CHECK_THROWS_WITH(Config::defaults({"hyp.momentum=.nan"}), Catch::Contains("'hyp.momentum'"));
  CHECK_THROWS_WITH(Config::defaults({"train.epochs=2.5"}), Catch::Contains("whole number"));
  CHECK_THROWS_WITH(Config::defaults({"eval.iou=abc"}), Catch::Contains("'eval.iou'"));
  CHECK_THROWS_WITH(Config::defaults({"hyp.fliplr=1.5"}), Catch::Contains("'hyp.fliplr'"));
  // A class count the allocator would meet first (3 TB for 2e9) is a range error.
  CHECK_THROWS_WITH(Config::defaults({"model.nc=2e9"}),
                    Catch::Equals("config key 'model.nc': must be a whole number in [0, 10000], got 2e9"));
  CHECK_THROWS_WITH(Config::defaults({"model.weights_nc=-2"}), Catch::Contains("'model.weights_nc'"));
  // The run folder's name is a folder name.
  CHECK_THROWS_WITH(Config::defaults({"name="}),
                    Catch::Equals("config key 'name': must be a folder name (not empty, no '/'), got ''"));
  CHECK_THROWS_WITH(Config::defaults({"name=a/b"}), Catch::Contains("'name'"));
  CHECK_THROWS_WITH(Config::defaults({"name=.."}), Catch::Contains("'name'"));
  // The edges of a range are accepted.
  CHECK_NOTHROW(Config::defaults({"train.nbs=1", "hyp.fliplr=1", "hyp.dist_fraction=-1", "model.d_max=0"}));
  CHECK_NOTHROW(Config::defaults({"model.nc=10000", "model.weights_nc=-1"}));
  // Through a file too, not only overrides.
  auto d = omnidist::test::temp_dir("cfg_range");
  omnidist::test::write_text(d / "exp.yaml", "train:\n  nbs: 0\n");
  CHECK_THROWS_WITH(Config::load((d / "exp.yaml").string()), Catch::Contains("'train.nbs'"));
}

TEST_CASE("conf and match_iou take 0 not 1, NMS iou takes 0 and 1, the message names key value and range",
          "[core][config][robust]") {
  // A score must be > conf to be kept, an IoU > match_iou to pair: 1 would keep or pair nothing.
  for (const char* k : {"eval.conf", "detect.conf", "eval.match_iou"}) {
    const std::string key = k;
    INFO(key);
    CHECK_NOTHROW(Config::defaults({key + "=0"}));
    CHECK_NOTHROW(Config::defaults({key + "=0.999"}));
    CHECK_THROWS_WITH(Config::defaults({key + "=1"}),
                      "config key '" + key + "': must be a number in [0, 1), got 1");
    CHECK_THROWS_WITH(Config::defaults({key + "=-0.5"}), Catch::Contains("'" + key + "'") &&
                                                             Catch::Contains("got -0.5") && Catch::Contains("[0, 1)"));
  }
  // NMS drops an IoU > iou: 1 suppresses nothing, 0 every overlap; both are settings.
  for (const char* k : {"eval.iou", "detect.iou"}) {
    const std::string key = k;
    INFO(key);
    CHECK_NOTHROW(Config::defaults({key + "=0"}));
    CHECK_NOTHROW(Config::defaults({key + "=1"}));
    CHECK_THROWS_WITH(Config::defaults({key + "=1.5"}),
                      "config key '" + key + "': must be a number in [0, 1], got 1.5");
  }
}

TEST_CASE("check_range applies the table to a value that does not come from a config", "[core][config][robust]") {
  using omnidist::check_range;
  // The same message as a config value, for each kind of range.
  for (const auto& [key, value, text] : std::vector<std::tuple<std::string, double, std::string>>{
           {"eval.conf", 1.0, "1"}, {"eval.match_iou", 1.0, "1"}, {"eval.iou", 1.5, "1.5"},
           {"distributed.nproc", 0.0, "0"}, {"train.epochs", 2.5, "2.5"}, {"hyp.lr0", 0.0, "0"}}) {
    INFO(key);
    std::string from_config;
    try {
      Config::defaults({key + "=" + text});
    } catch (const omnidist::ConfigError& e) {
      from_config = e.what();
    }
    REQUIRE_FALSE(from_config.empty());
    CHECK_THROWS_WITH(check_range(key, value), from_config);
    CHECK_THROWS_AS(check_range(key, value), omnidist::ConfigError);
  }
  CHECK_THROWS_WITH(check_range("hyp.lr0", INFINITY), Catch::Contains("'hyp.lr0'") && Catch::Contains("got inf"));
  CHECK_THROWS_WITH(check_range("eval.conf", NAN), Catch::Contains("'eval.conf'") && Catch::Contains("got nan"));
  CHECK_NOTHROW(check_range("eval.conf", 0));
  CHECK_NOTHROW(check_range("eval.match_iou", 0));
  CHECK_NOTHROW(check_range("eval.iou", 0));
  CHECK_NOTHROW(check_range("distributed.nproc", 1));
  // A key the table lacks is a programming error, not a config error.
  CHECK_THROWS_WITH(check_range("eval.no_such_key", 0), Catch::Contains("no range for config key 'eval.no_such_key'"));
  bool config_error = false;
  try {
    check_range("eval.no_such_key", 0);
  } catch (const omnidist::ConfigError&) {
    config_error = true;
  } catch (const omnidist::Error&) {
  }
  CHECK_FALSE(config_error);
}

TEST_CASE("every numeric option of default.yaml has a range, every range an option", "[core][config][robust]") {
  const Config def = Config::defaults();
  std::set<std::string> ranged;
  for (const auto& r : omnidist::config_ranges()) {
    ranged.insert(r.key);
    INFO(r.key);
    CHECK(def.has(r.key));
  }
  std::function<void(const YAML::Node&, const std::string&)> walk = [&](const YAML::Node& n, const std::string& p) {
    if (n.IsMap()) {
      for (auto it : n) walk(it.second, p.empty() ? it.first.as<std::string>() : p + "." + it.first.as<std::string>());
      return;
    }
    if (!n.IsScalar()) return;
    const std::string& s = n.Scalar();
    char* end = nullptr;
    std::strtod(s.c_str(), &end);
    const bool numeric = !s.empty() && *end == '\0';
    INFO(p << " = " << s);
    if (numeric) CHECK(ranged.count(p) == 1);
  };
  walk(def.root(), "");
}

TEST_CASE("a scalar where a section belongs is an error, not a silent replacement", "[core][config][robust]") {
  auto d = omnidist::test::temp_dir("cfg_shape");
  omnidist::test::write_text(d / "base.yaml", "train:\n  optimizer: adam\n");
  omnidist::test::write_text(d / "exp.yaml", "base: base.yaml\ntrain: 5\n");
  CHECK_THROWS_WITH(Config::load((d / "exp.yaml").string()),
                    Catch::Contains("'train'") && Catch::Contains("must be a mapping") && Catch::Contains("exp.yaml"));
  omnidist::test::write_text(d / "empty.yaml", "base: base.yaml\ntrain:\n");
  CHECK_THROWS_WITH(Config::load((d / "empty.yaml").string()), Catch::Contains("'train'"));
  CHECK_THROWS_WITH(Config::defaults({"hyp=3"}), Catch::Contains("'hyp'"));
  CHECK_THROWS_WITH(Config::defaults({"ablation=3"}), Catch::Contains("'ablation'"));  // free-form, still a mapping
  CHECK_THROWS_WITH(Config::defaults({"train.epochs={a: 1}"}), Catch::Contains("'train.epochs'"));
  // ... also when a command-line override sets a key inside that section
  // (it used to replace the scalar with a fresh section: the defaults ran).
  for (const char* bad : {"train: 5\n", "train:\n", "train: [1, 2]\n"}) {
    INFO(bad);
    omnidist::test::write_text(d / "ov.yaml", std::string("base: base.yaml\n") + bad);
    CHECK_THROWS_WITH(Config::load((d / "ov.yaml").string(), {"train.batch=8"}),
                      Catch::Contains("'train'") && Catch::Contains("is a section"));
  }
  omnidist::test::write_text(d / "hyp.yaml", "hyp: 5\n");
  CHECK_THROWS_WITH(Config::load((d / "hyp.yaml").string(), {"hyp.lr0=0.01"}), Catch::Contains("'hyp'"));
  // The inherited section survives a child that changes one key.
  omnidist::test::write_text(d / "ok.yaml", "base: base.yaml\ntrain: {epochs: 3}\n");
  auto c = Config::load((d / "ok.yaml").string());
  CHECK(c.get<std::string>("train.optimizer") == "adam");
  CHECK(c.get<int>("train.epochs") == 3);
}

TEST_CASE("a non-string YAML key or a base that is not a file is named, not a crash", "[core][config][robust]") {
  auto d = omnidist::test::temp_dir("cfg_odd");
  omnidist::test::write_text(d / "key.yaml", "? [a, b]\n: 1\n");
  CHECK_THROWS_AS(Config::load((d / "key.yaml").string()), omnidist::Error);
  omnidist::test::write_text(d / "base.yaml", "base: /dev/zero\n");
  CHECK_THROWS_WITH(Config::load((d / "base.yaml").string()), Catch::Contains("not a regular file"));
  omnidist::test::write_text(d / "basemap.yaml", "base: {x: 1}\n");
  CHECK_THROWS_AS(Config::load((d / "basemap.yaml").string()), omnidist::Error);
}

TEST_CASE("a UTF-8 BOM at the start of a text file is ignored", "[core][config][robust]") {
  auto d = omnidist::test::temp_dir("cfg_bom");
  omnidist::test::write_text(d / "exp.yaml", "\xEF\xBB\xBFtrain:\n  epochs: 7\n");
  CHECK(omnidist::read_file((d / "exp.yaml").string()) == "train:\n  epochs: 7\n");
  CHECK(Config::load((d / "exp.yaml").string()).get<int>("train.epochs") == 7);
  CHECK(omnidist::strip_utf8_bom("\xEF\xBB") == "\xEF\xBB");  // a prefix of a BOM stays
}

TEST_CASE("the run-folder lock refuses a second holder and dies with its process", "[core][lock][robust]") {
  auto d = omnidist::test::temp_dir("run_lock");
  {
    omnidist::RunLock a(d.string());
    CHECK_THROWS_WITH(omnidist::RunLock(d.string()),
                      Catch::Contains("in use by another training") &&
                          Catch::Contains("pid " + std::to_string(::getpid())));
  }
  CHECK_NOTHROW(omnidist::RunLock(d.string()));  // released by the destructor
  // A holder killed with SIGKILL leaves the file but not the lock.
  int ready[2];
  REQUIRE(::pipe(ready) == 0);
  pid_t pid = ::fork();
  REQUIRE(pid >= 0);
  if (pid == 0) {
    omnidist::RunLock held(d.string());
    (void)!::write(ready[1], "x", 1);
    ::pause();
    ::_exit(0);
  }
  char c;
  REQUIRE(::read(ready[0], &c, 1) == 1);
  CHECK_THROWS_WITH(omnidist::RunLock(d.string()), Catch::Contains("pid " + std::to_string(pid)));
  ::kill(pid, SIGKILL);
  int status = 0;
  ::waitpid(pid, &status, 0);
  CHECK_NOTHROW(omnidist::RunLock(d.string()));
}

TEST_CASE("first SIGINT is recorded, a second exits at once", "[core][signal][robust]") {
  pid_t pid = ::fork();
  REQUIRE(pid >= 0);
  if (pid == 0) {
    omnidist::InterruptGuard g;
    ::raise(SIGINT);
    if (omnidist::interrupt_signal() != SIGINT) ::_exit(3);
    ::raise(SIGTERM);  // does not return
    ::_exit(4);
  }
  int status = 0;
  ::waitpid(pid, &status, 0);
  REQUIRE(WIFEXITED(status));
  CHECK(WEXITSTATUS(status) == 128 + SIGTERM);
}
