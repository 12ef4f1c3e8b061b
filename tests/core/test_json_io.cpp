// core/json_io: nlohmann-json plus our file:line errors and a stable number format.
#include <catch2/catch.hpp>

#include <cmath>
#include <cstdio>
#include <random>

#include "omnidist/core/error.hpp"
#include "omnidist/core/json_io.hpp"

using omnidist::Json;

TEST_CASE("json: parse and dump", "[core][json]") {
  auto j = omnidist::parse_json(R"({"a": [1, 2.5, -3e2, true, false, null], "b": {"s": "x\"y\\n\u00e9"}})");
  REQUIRE(j.is_object());
  const auto& a = j.at("a");
  REQUIRE(a.size() == 6);
  CHECK(a[1].get<double>() == 2.5);
  CHECK(a[2].get<double>() == -300);
  CHECK(a[3].get<bool>());
  CHECK(a[5].is_null());
  CHECK(j.at("b").at("s").get<std::string>() == "x\"y\\n\xc3\xa9");
  CHECK(omnidist::json_find(j, "zzz") == nullptr);
  CHECK(omnidist::json_find(a, "a") == nullptr);  // not an object
  auto again = omnidist::parse_json(omnidist::dump_json(j));
  CHECK(omnidist::dump_json(again) == omnidist::dump_json(j));
  Json o;
  o["k"] = {1, "two"};
  CHECK(omnidist::dump_json(o) == R"({"k":[1,"two"]})");
}

TEST_CASE("json: numbers print as they always have (integers bare, %.9g, null for NaN/inf)", "[core][json]") {
  Json j = {{"i", 3}, {"d_int", 3.0}, {"neg0", -0.0}, {"third", 1.0 / 3}, {"f", double(0.1f)},
            {"small", 1.5e-5}, {"big", 1e20}, {"nan", NAN}, {"inf", -INFINITY}};
  CHECK(omnidist::dump_json(j) ==
        R"({"big":1e+20,"d_int":3,"f":0.100000001,"i":3,"inf":null,"nan":null,"neg0":0,"small":1.5e-05,"third":0.333333333})");
  // Non-integral doubles: the same text as printf's %.9g.
  std::mt19937_64 rng(1);
  std::uniform_real_distribution<double> mant(-10, 10), ex(-12, 7);
  for (int k = 0; k < 2000; ++k) {
    const double v = mant(rng) * std::pow(10.0, ex(rng));
    if (v == std::floor(v)) continue;
    char buf[40];
    std::snprintf(buf, sizeof buf, "%.9g", v);
    CHECK(omnidist::dump_json(Json(v)) == buf);
  }
}

TEST_CASE("json: pretty text keeps arrays of scalars on one line", "[core][json]") {
  Json j = {{"edges", {0, 2.5, 5}}, {"rows", {{{"a", 1}}, {{"a", 2}}}}, {"empty", Json::object()}, {"none", Json::array()}};
  CHECK(omnidist::pretty_json(j) ==
        "{\n  \"edges\": [0,2.5,5],\n  \"empty\": {},\n  \"none\": [],\n  \"rows\": [\n    {\n      \"a\": 1\n    },\n"
        "    {\n      \"a\": 2\n    }\n  ]\n}\n");
}

TEST_CASE("json: errors name the file, line and column", "[core][json]") {
  try {
    omnidist::parse_json("{\n\"a\": 1,\n\"b\": ]\n}", "f.json");
    FAIL("expected InputError");
  } catch (const omnidist::InputError& e) {
    CHECK(e.line() == 3);
    CHECK(e.file() == "f.json");
    CHECK(std::string(e.what()).find("f.json:3: JSON: ") == 0);
    CHECK(std::string(e.what()).find("column 6") != std::string::npos);
  }
  CHECK_THROWS_AS(omnidist::parse_json("[1, 2"), omnidist::InputError);
  CHECK_THROWS_AS(omnidist::parse_json("{\"a\" 1}"), omnidist::InputError);
  CHECK_THROWS_AS(omnidist::parse_json("[1] x"), omnidist::InputError);
  CHECK_THROWS_AS(omnidist::parse_json("\"abc"), omnidist::InputError);
  CHECK_THROWS_AS(omnidist::parse_json("[1e999]"), omnidist::InputError);  // overflow: no position, still ours
}
