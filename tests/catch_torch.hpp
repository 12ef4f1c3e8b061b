#pragma once
// Include this FIRST in every test that uses torch: Debian's LibTorch pulls in
// glog, whose CHECK macro (abort on failure) would silently replace Catch's
// CHECK if catch.hpp came first. Torch first, then drop glog's CHECK, then Catch.
#include <torch/torch.h>
#undef CHECK
#include <catch2/catch.hpp>
