#include <catch2/catch.hpp>

#include <unistd.h>

#include <filesystem>
#include <fstream>

#include "omnidist/core/tb_events.hpp"
#include "tb_reader.hpp"

namespace fs = std::filesystem;
using namespace omnidist;

TEST_CASE("crc32c matches the published check value and the bitwise form", "[tb]") {
  const std::string s = "123456789";
  CHECK(crc32c(s.data(), s.size()) == 0xE3069283u);  // RFC 3720 / iSCSI check value
  for (const std::string& t : {std::string(), std::string("a"), std::string(1000, '\xff'), std::string("brain.Event:2")})
    CHECK(crc32c(t.data(), t.size()) == tbtest::crc32c_bitwise(t));
}

TEST_CASE("TbWriter: events read back with an independent reader", "[tb]") {
  const fs::path dir = fs::temp_directory_path() / ("od_tb_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  std::string path;
  using namespace std::string_literals;
  const std::string png = "\x89PNG\r\n\x1a\nfake-bytes-with-\x00-inside"s;
  {
    TbWriter tb(dir.string());
    path = tb.path();
    tb.scalar("metrics/map50", 0.25, 0);
    tb.scalar("train/box", -1.5e-3, 7);
    tb.scalar("lr0", 1e-2, 123456789012LL);
    tb.image("val_batch0_pred", png, 48, 64, 7);
  }
  REQUIRE(fs::path(path).filename().string().rfind("events.out.tfevents.", 0) == 0);
  const auto ev = tbtest::read_events(path);
  REQUIRE(ev.size() == 5);
  CHECK(ev[0].file_version == "brain.Event:2");
  CHECK(ev[0].wall_time > 1.5e9);
  REQUIRE(ev[1].values.size() == 1);
  CHECK(ev[1].values[0].tag == "metrics/map50");
  CHECK(ev[1].values[0].has_simple);
  CHECK(ev[1].values[0].simple == 0.25f);
  CHECK(ev[1].step == 0);
  CHECK(ev[2].values[0].simple == Approx(-1.5e-3f));
  CHECK(ev[2].step == 7);
  CHECK(ev[3].step == 123456789012LL);  // multi-byte varint
  CHECK(ev[3].values[0].tag == "lr0");
  const auto& im = ev[4].values.at(0);
  CHECK(im.tag == "val_batch0_pred");
  CHECK(im.has_image);
  CHECK(im.height == 48);
  CHECK(im.width == 64);
  CHECK(im.colorspace == 3);
  CHECK(im.encoded == png);
  CHECK(ev[4].wall_time >= ev[0].wall_time);
  fs::remove_all(dir);
}

TEST_CASE("tfrecord_frame: a flipped byte fails the reader's CRC", "[tb]") {
  const fs::path f = fs::temp_directory_path() / ("od_tb_bad_" + std::to_string(::getpid()));
  std::string rec = tfrecord_frame(tb_event_scalar(1.0, 1, "x", 1.0f));
  CHECK(rec.size() == 8 + 4 + tb_event_scalar(1.0, 1, "x", 1.0f).size() + 4);
  rec[14] ^= 1;
  {
    std::ofstream o(f, std::ios::binary);
    o << rec;
  }
  CHECK_THROWS_WITH(tbtest::read_events(f.string()), Catch::Contains("data CRC"));
  fs::remove(f);
}
