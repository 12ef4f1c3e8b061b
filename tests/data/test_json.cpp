#include <catch2/catch.hpp>

#include "omnidist/core/error.hpp"
#include "omnidist/data/json.hpp"

using omnidist::data::Json;

TEST_CASE("json: parse and dump", "[data][json]") {
  auto j = Json::parse(R"({"a": [1, 2.5, -3e2, true, false, null], "b": {"s": "x\"y\\n\u00e9"}})");
  REQUIRE(j.is_object());
  const auto& a = j.at("a").as_array();
  REQUIRE(a.size() == 6);
  CHECK(a[1].as_number() == 2.5);
  CHECK(a[2].as_number() == -300);
  CHECK(a[3].as_bool());
  CHECK(a[5].is_null());
  CHECK(j.at("b").at("s").as_string() == "x\"y\\n\xc3\xa9");
  CHECK(j.find("zzz") == nullptr);
  auto again = Json::parse(j.dump());
  CHECK(again.dump() == j.dump());
  Json o;
  o["k"] = Json(Json::Array{Json(1), Json("two")});
  CHECK(o.dump() == R"({"k":[1,"two"]})");
}

TEST_CASE("json: errors name the line", "[data][json]") {
  try {
    Json::parse("{\n\"a\": 1,\n\"b\": ]\n}", "f.json");
    FAIL("expected InputError");
  } catch (const omnidist::InputError& e) {
    CHECK(e.line() == 3);
    CHECK(e.file() == "f.json");
  }
  CHECK_THROWS_AS(Json::parse("[1, 2"), omnidist::InputError);
  CHECK_THROWS_AS(Json::parse("{\"a\" 1}"), omnidist::InputError);
  CHECK_THROWS_AS(Json::parse("[1] x"), omnidist::InputError);
  CHECK_THROWS_AS(Json::parse("\"abc"), omnidist::InputError);
  CHECK_THROWS_AS(Json(1).as_string(), omnidist::Error);
}
